description: >-
  Section 4 with Table 2's Case A gains: which descent velocities land softly? Set beside
  the paper's [-1.25, -0.55] U {-0.45} U {-0.4} m/s in docs/paper-comparison.md.
scenario: ../scenarios/short_drop_case_a.yaml
gains:
  m_fx_kg: 10.0
  m_fy_kg: 10.0
  b_fx_nspm: 1000.0
  b_fy_nspm: 1000.0
  k_fx_npm: 8.0
  k_fy_npm: 8.0
descent_velocities:
  start_mps: -0.30
  stop_mps: -1.40
  step_mps: 0.05
# Each landing: released 0.01 m above contact (the paper's Gazebo drop), standing for a
# 10 m fall (the escape velocity sqrt(2 g H)), 30 s after touchdown at most.
release_gap_m: 0.01
fall_height_m: 10.0
after_touchdown_s: 30.0
# Criteria (docs/model.md §11: the paper's tau < 100 N m and y_b < 0.8 m do not fit its own
# Case A): the soft verdict's 50 mm bounds, settled within 30 s, torques within the limits.
criteria:
  max_tau_hip_nm: 10000.0
  max_tau_knee_nm: 10000.0
  max_body_rise_m: 0.05
  max_foot_lift_m: 0.05
  max_settle_time_s: 30.0
