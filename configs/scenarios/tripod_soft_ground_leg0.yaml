description: >-
  Case A, the short drop, body level, leg 0's foot on ground ten times softer (k_i, b_i, k_fr, b_fr / 10: ground_soft.yaml).
lander: ../lander.yaml
gains: ../gains/case_a.yaml
ground: ../ground.yaml
tripod: ../tripod.yaml
gravity_mps2: 0.001
contact_law: kelvin_voigt
duration_s: 60.0
feet:
  - ground: ../ground_soft.yaml
  - {}
  - {}
initial:
  first_foot_clearance_m: 0.01
  descent_velocity_mps: -0.4243
# The short drop: the first foot 0.01 m above its contact at -0.4243 m/s, the velocity the
# 10.85 m fall reaches; it stands for the 10 m fall (H = 10 m).
verdict:
  fall_height_m: 10.0
