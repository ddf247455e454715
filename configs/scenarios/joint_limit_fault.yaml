description: >-
  A hard landing on a lander whose knee stop sits just past the reference pose
  (configs/lander_tight_knee.yaml): released 0.01 m above contact at -1.0 m/s, the knee
  passes its limit by more than the supervisor's 5 degree margin and stays there, so the
  supervisor latches FAULT JOINT_LIMIT after its 10-tick hold and commands zero torque.
  The same tick in-process and over CAN (tests/sim/test_safety.py).
lander: ../lander_tight_knee.yaml
gains: ../gains/case_a.yaml
ground: ../ground.yaml
gravity_mps2: 0.001
initial:
  body_height_m: 0.8486
  descent_velocity_mps: -1.0
  hip_rad: 0.7068583470577035
  knee_rad: 0.7068583470577035
duration_s: 0.5
contact_law: kelvin_voigt
verdict:
  fall_height_m: 10.0
