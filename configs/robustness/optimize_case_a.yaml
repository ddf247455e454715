description: >-
  Impedance gains that land softly across case_a.yaml's uncertainty: b and k of both axes
  searched over the Figure 2 map's ranges (log-uniform, 1 to 3000), m_fx = m_fy = 10 kg fixed
  as in the paper, starting from Table 2's Case A. The optimiser sees its own 200 draws
  (seed 1), never the study's 2000 (seed 20261216), which then judge the result.
  Keys: `lander-rt schema optimize`.
study: case_a.yaml
start: ../gains/case_a.yaml
samples: 200
seed: 1
parameters:
  b_fx_nspm: {min: 1.0, max: 3000.0}
  b_fy_nspm: {min: 1.0, max: 3000.0}
  k_fx_npm: {min: 1.0, max: 3000.0}
  k_fy_npm: {min: 1.0, max: 3000.0}
objective: {maximize: p_soft}
optimizer: {evaluations: 240, population: 24, seed: 0}
