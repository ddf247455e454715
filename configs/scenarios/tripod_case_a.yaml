description: >-
  Table 2 Case A on three legs: released level at 10.85 m with -0.4 m/s under 1 mm/s^2, as
  scenarios/case_a.yaml releases the single leg. Each leg carries a third of the body, so the
  body's height equals the single leg's y_b (tests/sim/test_tripod_landings.py checks it).
lander: ../lander.yaml
gains: ../gains/case_a.yaml
ground: ../ground.yaml
tripod: ../tripod.yaml
gravity_mps2: 0.001
contact_law: kelvin_voigt
duration_s: 90.0
initial:
  body_height_m: 10.85
  descent_velocity_mps: -0.4
