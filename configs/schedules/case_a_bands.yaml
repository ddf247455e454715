description: >-
  Three descent-velocity bands over -1.5 to -0.1 m/s, each with the gains that maximise P(soft)
  in that band under case_a.yaml's other uncertainties (`lander-rt optimize
  configs/robustness/optimize_band_NAME.yaml`, copied to configs/gains/schedule_NAME.yaml).
  At most four bands: ControllerStatus carries the band in two bits. Keys: `lander-rt schema schedule`.
bands:
  - {from_mps: -1.5, to_mps: -0.8, gains: ../gains/schedule_fast.yaml}
  - {from_mps: -0.8, to_mps: -0.4, gains: ../gains/schedule_medium.yaml}
  - {from_mps: -0.4, to_mps: -0.1, gains: ../gains/schedule_slow.yaml}
# With no valid estimate (none yet, or older than 200 ms): the middle band.
default_band: 1
# The sensed normal force that means contact: above the force sensor's bias and noise in
# case_a.yaml (|bias| <= 0.015 N, noise <= 0.01 N), far below a touchdown's (hundreds of N).
touchdown_force_n: 0.05
touchdown_ticks: 3
reselect_airborne_s: 2.0
