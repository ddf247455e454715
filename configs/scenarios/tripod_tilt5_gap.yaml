description: >-
  Case A, the short drop, the body tilted 5 degrees toward the gap between legs 1 and 2 (their feet lowest, first down together).
lander: ../lander.yaml
gains: ../gains/case_a.yaml
ground: ../ground.yaml
tripod: ../tripod.yaml
gravity_mps2: 0.001
contact_law: kelvin_voigt
duration_s: 60.0
initial:
  first_foot_clearance_m: 0.01
  descent_velocity_mps: -0.4243
  tilt_deg: 5
  tilt_toward: gap12
# The short drop: the first foot 0.01 m above its contact at -0.4243 m/s, the velocity the
# 10.85 m fall reaches; it stands for the 10 m fall (H = 10 m).
verdict:
  fall_height_m: 10.0
