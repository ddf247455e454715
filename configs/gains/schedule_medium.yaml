# Chosen by `lander-rt optimize configs/robustness/optimize_band_medium.yaml -o out/optimize/optimize_band_medium`:
# differential evolution over case_a.yaml's uncertainty (but descent_velocity_mps uniform [-0.8, -0.4]), 100 draws (seed 2),
# evaluation 0 of 120: P(soft) 1.0000 on those draws, knee peak torque p95 4004.5 N m.
# Judge it on a fresh sample: lander-rt robustness case_a.yaml --gains NAME=<this file>
m_fx_kg: 10.0
m_fy_kg: 10.0
b_fx_nspm: 2046.302564773115
b_fy_nspm: 197.89059130541952
k_fx_npm: 18.322037099899678
k_fy_npm: 1.0616439586167576
