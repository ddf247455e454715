description: >-
  The slow band of configs/schedules/case_a_bands.yaml: gains that maximise P(soft) when the
  descent velocity lies in [-0.4, -0.1) m/s, under the rest of case_a.yaml's uncertainty; b and
  k of both axes over the Figure 2 map's ranges, m_fx = m_fy = 10 kg, starting from the set optimised over
  all of case_a.yaml (so that no band does worse than it on its draws).
study: case_a.yaml
start: ../gains/optimised_case_a.yaml
samples: 100
seed: 2
parameters:
  b_fx_nspm: {min: 1.0, max: 3000.0}
  b_fy_nspm: {min: 1.0, max: 3000.0}
  k_fx_npm: {min: 1.0, max: 3000.0}
  k_fy_npm: {min: 1.0, max: 3000.0}
uncertainty:
  descent_velocity_mps: {family: uniform, low: -0.4, high: -0.1}
objective: {maximize: p_soft}
optimizer: {evaluations: 120, population: 24, seed: 0}
