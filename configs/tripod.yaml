# The tripod (docs/tripod.md): three of lander.yaml's legs around one lumped body.
# Keys, units, bounds and meanings: `lander-rt schema tripod`.
body:
  mass_kg: 90.0          # m_l: the paper's lumped mass, three 30 kg shares
  # A uniform cylinder 1 m across and 0.5 m tall gives the inertia tensor
  # (11.25 kg m^2 about the axis, 7.5 about x and z): Philae's body is about 1 m across.
  radius_m: 0.5
  height_m: 0.5
# Hips on the cylinder's rim. At the reference pose each foot is then 1.64 m from the axis,
# the support triangle's inscribed circle 0.82 m in radius, the body's CoM 0.84 m above the
# feet: tilted about 44 degrees it would be over the triangle's edge (the whole lander's CoM,
# lower with the legs, later).
hip_radius_m: 0.5
segments:
  axial_inertia_kgm2: 0.1     # about each segment's long axis; about the third axis: its I_i
# Each hip and knee stops mechanically at lander.yaml's joint_limits (the controller's limits
# are the hardware's): beyond a stop a one-sided spring-damper pushes the joint back, critically
# damped for a leg's ~25 kg m^2 about its hip. A limp leg (zero torque: a fault) folds onto its
# stops, not through them.
joint_stops:
  stiffness_nmprad: 10000.0
  damping_nmsprad: 1000.0
