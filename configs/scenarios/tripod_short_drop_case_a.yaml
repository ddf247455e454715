description: >-
  Case A on three legs, the short drop, the body level: the first foot 0.01 m above its contact at
  -0.4243 m/s, the velocity the 10.85 m fall reaches; it stands for the 10 m fall (H = 10 m). The
  base of the tripod's robustness study (configs/robustness/tripod_case_a.yaml), which draws the
  tilt, the sideways velocity and the slope around it.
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
  tilt_toward: leg0
verdict:
  fall_height_m: 10.0
