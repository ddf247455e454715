# Chosen by `lander-rt optimize configs/robustness/optimize_band_slow.yaml -o out/optimize/optimize_band_slow`:
# differential evolution over case_a.yaml's uncertainty (but descent_velocity_mps uniform [-0.4, -0.1]), 100 draws (seed 2),
# evaluation 96 of 120: P(soft) 1.0000 on those draws, knee peak torque p95 2768.9 N m.
# Judge it on a fresh sample: lander-rt robustness case_a.yaml --gains NAME=<this file>
m_fx_kg: 10.0
m_fy_kg: 10.0
b_fx_nspm: 28.305485747290383
b_fy_nspm: 114.49579107574311
k_fx_npm: 38.84145877396513
k_fy_npm: 1.1155306415686523
