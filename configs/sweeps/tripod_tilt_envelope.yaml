description: >-
  The tripod's landing envelope, Case A gains on every leg: release tilt toward leg 0 against
  the descent velocity at touchdown (the short drop: the first foot 0.01 m above its contact;
  H = 10 m). The tripod's counterpart of the paper's Figure 3 (docs/tripod.md, "Envelope").
tripod_scenario: ../scenarios/tripod_tilt10.yaml
x:
  key: tilt_deg
  start: 0.0
  stop: 60.0
  step: 5.0
y:
  key: descent_velocity_mps
  start: -0.1
  stop: -1.5
  step: 0.1
after_touchdown_s: 60.0
