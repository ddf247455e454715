description: >-
  Chosen to tip over: Case A, the short drop, the body tilted 50 degrees toward leg 0. Leg 0
  lands alone, far below the others; the lander pivots over its foot and turns over
  (docs/tripod.md, "Landings", shows the run).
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
  tilt_deg: 50
  tilt_toward: leg0
# The short drop stands for the 10 m fall (H = 10 m).
verdict:
  fall_height_m: 10.0
