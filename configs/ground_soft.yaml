# ground.yaml ten times softer in every spring and damper (the friction coefficient kept):
# the soft patch under leg 0's foot in scenarios/tripod_soft_ground_leg0.yaml.
contact:
  stiffness_npm: 1000.0        # k_i / 10
  damping_nspm: 100.0          # b_i / 10
friction:
  coefficient: 0.5
  stiffness_npm: 1000.0        # k_fr / 10
  damping_nspm: 100.0          # b_fr / 10
