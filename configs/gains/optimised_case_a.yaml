# Chosen by `lander-rt optimize configs/robustness/optimize_case_a.yaml -o out/optimize/optimize_case_a`:
# differential evolution over case_a.yaml's uncertainty, 200 draws (seed 1),
# evaluation 107 of 240: P(soft) 0.9400 on those draws, knee peak torque p95 3889.5 N m.
# Judge it on a fresh sample: lander-rt robustness case_a.yaml --gains NAME=<this file>
m_fx_kg: 10.0
m_fy_kg: 10.0
b_fx_nspm: 2046.302564773115
b_fy_nspm: 197.89059130541932
k_fx_npm: 18.322037099899678
k_fy_npm: 1.0616439586167576
