description: >-
  P(soft) of the tripod, Case A, Case B, the single leg's optimised gains on every leg and the
  gain schedule (one lander-wide selection), under
  the single leg's study's unknowns (configs/robustness/case_a.yaml: descent, gravity, ground,
  sensors, actuators) and the tripod's own: the release tilt, a sideways drift and the ground's
  slope. 800 landings here (--samples asks for more: the command says what they will cost before
  they fly); a settle window of at most 60 s (docs/robustness.md, "Three legs").
tripod_scenario: ../scenarios/tripod_short_drop_case_a.yaml
candidates:
  case_a: ../gains/case_a.yaml
  case_b: ../gains/case_b.yaml
  optimised: ../gains/optimised_case_a.yaml
  schedule: ../schedules/case_a_bands.yaml
samples: 200
seed: 20261216
uncertainty:
  # As configs/robustness/case_a.yaml.
  descent_velocity_mps: {family: uniform, low: -1.0, high: -0.2}
  gravity_mps2: {family: log_uniform, low: 2.0e-4, high: 2.0e-3}
  ground_stiffness_npm: {family: log_uniform, low: 1.0e3, high: 1.0e5}
  ground_damping_nspm: {family: log_uniform, low: 1.0e2, high: 1.0e4}
  friction_stiffness_npm: {family: log_uniform, low: 1.0e3, high: 1.0e5}
  friction_damping_nspm: {family: log_uniform, low: 1.0e2, high: 1.0e4}
  friction_coefficient: {family: uniform, low: 0.2, high: 0.9}
  angle_resolution_rad: {family: uniform, low: 1.0e-4, high: 4.0e-4}
  rate_resolution_radps: {family: uniform, low: 1.0e-4, high: 1.0e-3}
  force_resolution_n: {family: uniform, low: 0.0, high: 0.01}
  normal_bias_n: {family: normal, mean: 0.0, std: 0.005, low: -0.015, high: 0.015}
  friction_bias_n: {family: normal, mean: 0.0, std: 0.005, low: -0.015, high: 0.015}
  normal_noise_std_n: {family: uniform, low: 0.0, high: 0.01}
  friction_noise_std_n: {family: uniform, low: 0.0, high: 0.01}
  delay_ticks: {family: integer_uniform, low: 0, high: 3}
  hip_torque_limit_nm: {family: uniform, low: 1000.0, high: 3000.0}
  knee_torque_limit_nm: {family: uniform, low: 1500.0, high: 5000.0}
  # The navigation estimate's relative error (a gain schedule reads it; fixed gains ignore it).
  navigation_error_fraction: {family: normal, mean: 0.0, std: 0.1, low: -0.3, high: 0.3}
  # The tripod's own: the attitude at touchdown (toward leg 0, its foot first), a sideways drift
  # the guidance left, the ground's slope under the lander.
  tilt_deg: {family: uniform, low: 0.0, high: 20.0}
  sideways_velocity_mps: {family: normal, mean: 0.0, std: 0.03, low: -0.1, high: 0.1}
  slope_deg: {family: uniform, low: 0.0, high: 15.0}
# Soft: the tripod's verdict within 30 s x 1e-3 / g after touchdown, bounded to [2 s, 60 s].
settle_window: {reference_s: 30.0, reference_gravity_mps2: 1.0e-3, min_s: 2.0, max_s: 60.0}
fall_height_m: 10.0
settle_hold_s: 2.0
worst_cases: 5
