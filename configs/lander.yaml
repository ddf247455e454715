# The paper's lander (Section 5): one leg and the third of the lander it carries.
# Keys, units, bounds and meanings: `lander-rt schema lander`.
leg:
  body_mass_kg: 30.0
  hip_segment:
    mass_kg: 10.0
    length_m: 1.0
    inertia_kgm2: 10.0
  knee_segment:
    mass_kg: 5.0
    length_m: 0.5
    inertia_kgm2: 10.0
  gravity_mps2: 0.001          # the paper's comet-like 1 mm/s^2

controller:
  # q10 = q20 = 40.5 deg: the foot 0.8386 m below the body CoM, which with
  # y_b0 = 10.85 m and -0.4 m/s gives the paper's 24.29 s touchdown (docs/model.md §8).
  reference_pose:
    hip_rad: 0.7068583470577035
    knee_rad: 0.7068583470577035
  # docs/model.md §5: the filter is driven by +f_ex,y (the leg compresses under
  # load). This is what reproduces the paper's Case A and Case B; the paper's
  # printed sign is available as `paper_literal`.
  force_convention: compress_under_load
  # |sin q2| below 0.05 (knee within about 2.9 deg of straight or folded):
  # the determinant of Eq. (13) is held at this value with its sign.
  singular_sin_min: 0.05

# Saturation of the command. Chosen not to bind in the paper's scenarios: its
# Case A peaks are 486 N m (hip) and 875.5 N m (knee), and knee peaks reach
# several kN m at the highest descent speeds of the Section 4 search.
torque_limits:
  hip_nm: 10000.0
  knee_nm: 10000.0

# Hip: +-90 deg from the downward vertical. Knee: bent one way, 0 to 150 deg.
joint_limits:
  hip_min_rad: -1.5707963267948966
  hip_max_rad: 1.5707963267948966
  knee_min_rad: 0.0
  knee_max_rad: 2.6179938779914944

# What the core's status, stale inputs and a silent peer do to the command
# (docs/supervisor.md). Non-finite input or output latches FAULT at once;
# saturation and the knee guard are reported (TorqueCommand's status bits) and
# latch only where set true: the Section 4 search saturates legitimately.
supervisor:
  stale_budget_ticks: 3          # an input older than this: FAULT STALE_INPUT
  arm_fresh_ticks: 10            # every input fresh this long before arming takes effect
  joint_limit_margin_rad: 0.08726646259971647   # 5 deg beyond a joint limit ...
  joint_limit_hold_ticks: 10     # ... for 10 consecutive ticks: FAULT JOINT_LIMIT
  latch_torque_saturated: false
  latch_near_singular: false

# A tripod's three legs as one lander (docs/supervisor.md, "Three legs"). all: one leg's fault
# sends every leg to zero torque; isolate: only that leg. tripod_leg_fault.yaml under both:
# isolate lets the two working legs lever the body over the limp one (it turns over), all lets
# the lander settle onto its body upright (a harder belly strike, a lower rebound).
tripod_lifecycle:
  leg_fault_policy: all
