description: >-
  The sideways slice of the tripod's envelope, Case A gains, body level: horizontal velocity
  along +X (toward leg 0) against the descent velocity at touchdown (the short drop; H = 10 m).
tripod_scenario: ../scenarios/tripod_sideways005.yaml
x:
  key: sideways_velocity_mps
  start: 0.0
  stop: 0.3
  step: 0.05
y:
  key: descent_velocity_mps
  start: -0.1
  stop: -1.5
  step: 0.1
after_touchdown_s: 60.0
