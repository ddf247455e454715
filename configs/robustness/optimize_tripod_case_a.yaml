description: >-
  Impedance gains for every leg of the tripod that land softly across tripod_case_a.yaml's
  uncertainty (the single leg's unknowns and the tripod's own: release tilt, sideways drift, slope):
  b and k of both axes searched over the Figure 2 map's ranges (log-uniform, 1 to 3000), m_fx = m_fy
  = 10 kg fixed as in the paper, starting from Table 2's Case A; the size of optimize_case_a.yaml's
  (240 evaluations of 200 draws: 48 000 tripod landings; the command says what they will cost before
  they fly). The optimiser sees its own 200 draws (seed 1), never the study's (seed 20261216),
  which then judge the result. Keys: `lander-rt schema optimize`.
study: tripod_case_a.yaml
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
