description: >-
  Case A, the short drop, body level; leg 0's foot force sensor falls silent 20 ms after
  touchdown (touchdown at 0.024 s: the first tick with a foot in the ground). Its leg faults
  STALE_INPUT supervisor.stale_budget_ticks later; what the other two legs do is the lander
  file's tripod_lifecycle.leg_fault_policy (docs/supervisor.md, "Three legs", compares both).
lander: ../lander.yaml
gains: ../gains/case_a.yaml
ground: ../ground.yaml
tripod: ../tripod.yaml
gravity_mps2: 0.001
contact_law: kelvin_voigt
duration_s: 60.0
initial:
  first_foot_clearance_m: 0.01
  descent_velocity_mps: -0.4243
legs:
  - sensors:
      foot_force:
        silent_from_s: 0.044
  - {}
  - {}
# The short drop stands for the 10 m fall (H = 10 m).
verdict:
  fall_height_m: 10.0
