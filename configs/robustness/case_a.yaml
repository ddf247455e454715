description: >-
  P(soft) of Table 2's gain sets under what a comet mission does not know: the descent
  velocity, the gravity, the ground, the lander's true masses, the sensors, the actuators'
  capability and the navigation estimate. Each landing is the Section 4 drop (released
  0.01 m above contact at the velocity that reaches the drawn touchdown velocity); every
  candidate flies the same 2000 draws. Keys: `lander-rt schema robustness`.
scenario: ../scenarios/short_drop_case_a.yaml
candidates:
  case_a: ../gains/case_a.yaml
  case_b: ../gains/case_b.yaml
samples: 2000
seed: 20261216
uncertainty:
  # The descent: the guidance's dispersion around the paper's -0.4 m/s, up to 2.5 times it.
  descent_velocity_mps: {family: uniform, low: -1.0, high: -0.2}
  # A comet's surface gravity is known to a factor of a few before arrival (67P: 2e-4 to 1e-3).
  gravity_mps2: {family: log_uniform, low: 2.0e-4, high: 2.0e-3}
  # The ground: k_i, b_i, k_fr, b_fr over a decade each side of configs/ground.yaml's.
  ground_stiffness_npm: {family: log_uniform, low: 1.0e3, high: 1.0e5}
  ground_damping_nspm: {family: log_uniform, low: 1.0e2, high: 1.0e4}
  friction_stiffness_npm: {family: log_uniform, low: 1.0e3, high: 1.0e5}
  friction_damping_nspm: {family: log_uniform, low: 1.0e2, high: 1.0e4}
  friction_coefficient: {family: uniform, low: 0.2, high: 0.9}
  # The true lander against the controller's model (propellant left, a heavier instrument).
  body_mass_scale: {family: normal, mean: 1.0, std: 0.05, low: 0.85, high: 1.15}
  segment_mass_scale: {family: normal, mean: 1.0, std: 0.05, low: 0.85, high: 1.15}
  inertia_scale: {family: normal, mean: 1.0, std: 0.1, low: 0.7, high: 1.3}
  # Sensors: a 14 to 16 bit encoder, a force sensor with a small offset and noise (the lander's
  # weight is 0.045 N here: a bias of that order moves the impedance filter's rest point).
  angle_resolution_rad: {family: uniform, low: 1.0e-4, high: 4.0e-4}
  rate_resolution_radps: {family: uniform, low: 1.0e-4, high: 1.0e-3}
  force_resolution_n: {family: uniform, low: 0.0, high: 0.01}
  normal_bias_n: {family: normal, mean: 0.0, std: 0.005, low: -0.015, high: 0.015}
  friction_bias_n: {family: normal, mean: 0.0, std: 0.005, low: -0.015, high: 0.015}
  normal_noise_std_n: {family: uniform, low: 0.0, high: 0.01}
  friction_noise_std_n: {family: uniform, low: 0.0, high: 0.01}
  delay_ticks: {family: integer_uniform, low: 0, high: 3}
  # The actuators' capability (the controller saturates its command there).
  hip_torque_limit_nm: {family: uniform, low: 1000.0, high: 3000.0}
  knee_torque_limit_nm: {family: uniform, low: 1500.0, high: 5000.0}
  # The navigation estimate's relative error (a gain schedule reads it; fixed gains ignore it).
  navigation_error_fraction: {family: normal, mean: 0.0, std: 0.1, low: -0.3, high: 0.3}
# Soft: the scenario's verdict within 30 s x 1e-3 / g after touchdown, bounded to [2 s, 120 s].
settle_window: {reference_s: 30.0, reference_gravity_mps2: 1.0e-3, min_s: 2.0, max_s: 120.0}
release_gap_m: 0.01
fall_height_m: 10.0
settle_hold_s: 2.0
worst_cases: 5
