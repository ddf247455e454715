# Chosen by `lander-rt optimize configs/robustness/optimize_band_fast.yaml -o out/optimize/optimize_band_fast`:
# differential evolution over case_a.yaml's uncertainty (but descent_velocity_mps uniform [-1.5, -0.8]), 100 draws (seed 2),
# evaluation 50 of 120: P(soft) 0.8800 on those draws, knee peak torque p95 4618.4 N m.
# Judge it on a fresh sample: lander-rt robustness case_a.yaml --gains NAME=<this file>
m_fx_kg: 10.0
m_fy_kg: 10.0
b_fx_nspm: 50.1518715469815
b_fy_nspm: 299.83590032967317
k_fx_npm: 1.0434725759120473
k_fy_npm: 1.6210384121894976
