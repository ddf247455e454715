description: >-
  The gain schedule case_a_bands.yaml against Table 2's Case A and the optimised set over
  descent velocities from -1.5 to -0.1 m/s at the short drop's nominal ground, gravity and
  sensors, with the navigation estimate exact and off by +-10 % and +-20 %.
  Keys: `lander-rt schema compare-schedule`.
scenario: ../scenarios/short_drop_case_a.yaml
fixed:
  case_a: ../gains/case_a.yaml
  optimised: ../gains/optimised_case_a.yaml
schedule: case_a_bands.yaml
descent_velocities: {start_mps: -1.5, stop_mps: -0.1, step_mps: 0.05}
error_fractions: [0.0, -0.2, -0.1, 0.1, 0.2]
release_gap_m: 0.01
fall_height_m: 10.0
settle_hold_s: 2.0
