"""The true tripod lander, one tick at a time (the Python face of firmware_sim/csrc/lrt_tripod.c).

Three of the paper's legs around a rigid body, twelve degrees of freedom (docs/tripod.md):
the body's position (world, m; y up), attitude (a unit quaternion [w, x, y, z], body to world),
CoM velocity and angular velocity (body-frame components), and per leg the hip and knee angles
q1, q2 (rad) as the single leg has them, in the leg's plane. The ground is a plane with a normal
(a slope) and, under each foot, its own height offset and contact parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Annotated, Sequence

import numpy as np
from pydantic import Field, model_validator

from firmware_sim.plant import CONTACT_LAWS, DEFAULT_SUBSTEPS, ffi, lib
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.core import leg_struct_values
from lander_rt.loop import PERIOD_S

LEGS = 3
AZIMUTHS_DEG = (0.0, 120.0, 240.0)  # leg i's hip, counter-clockwise seen from above, leg 0 on the body's +x

Inertia = Annotated[float, Field(ge=0.0, le=1e6)]


class TripodBody(Schema):
    """The lumped body: a uniform cylinder about its axis unless its principal inertias are given."""

    mass_kg: float = quantity("kg", "body mass m_l (the paper's lumped 3 x 30 kg)", default=90.0, ge=1e-3, le=1e6)
    radius_m: float = quantity("m", "radius of the body's cylinder: its shape where it meets the ground, and the "
                               "uniform cylinder's default inertia tensor", default=0.5, ge=1e-3, le=100.0)
    height_m: float = quantity("m", "its height along the body axis, centred on the CoM", default=0.5, ge=1e-3, le=100.0)
    inertia_kgm2: list[Inertia] | None = Field(
        None, min_length=3, max_length=3,
        description="three principal inertias, kg m^2, about the body's x, y (its axis) and z through its CoM, "
                    "each at most the sum of the other two (none: the cylinder's)")

    @model_validator(mode="after")
    def _a_rigid_body(self) -> "TripodBody":
        if self.inertia_kgm2 is not None:
            a, b, c = sorted(self.inertia_kgm2)
            if c > a + b + 1e-12 * c:
                raise ValueError(f"inertia_kgm2 {list(self.inertia_kgm2)} kg m^2 breaks the triangle inequality "
                                 f"(each at most the sum of the other two): no rigid body has it")
        return self

    def principal_inertia(self) -> tuple[float, float, float]:
        """kg m^2 about the body's x, y (axis), z."""
        if self.inertia_kgm2 is not None:
            return tuple(self.inertia_kgm2)
        axial = 0.5 * self.mass_kg * self.radius_m ** 2
        transverse = self.mass_kg * (3.0 * self.radius_m ** 2 + self.height_m ** 2) / 12.0
        return (transverse, axial, transverse)


class TripodSegments(Schema):
    """The inertias of each leg segment that the single leg does not need (it has I_i only)."""

    axial_inertia_kgm2: float = quantity("kg m^2", "about each segment's long axis", default=0.1, ge=0.0, le=1e6)
    third_inertia_kgm2: float | None = quantity(
        "kg m^2", "about each segment's axis normal to its long axis and its joint axis (none: the segment's "
        "I_i); with the lander's I_i each segment's three must meet the triangle inequality, checked when the "
        "model is built", default=None, ge=0.0, le=1e6)


class JointStops(Schema):
    """The legs' mechanical stops, at the lander file's joint_limits: a one-sided spring-damper beyond them."""

    stiffness_nmprad: float = quantity("N m/rad", "a joint beyond a stop is pushed back by this spring ...",
                                       default=1e4, ge=0.0, le=1e8)
    damping_nmsprad: float = quantity("N m s/rad", "... and this damper (never pulling it in; 0 and 0: no stops)",
                                      default=1e3, ge=0.0, le=1e8)


class TripodConfig(Schema):
    """configs/tripod.yaml: what three legs add to lander.yaml's one (docs/tripod.md)."""

    body: TripodBody = Field(default_factory=TripodBody, description="the lumped body")
    hip_radius_m: float = quantity("m", "the hips on a circle of this radius about the body axis, at the CoM's "
                                   "height", default=0.5, ge=0.0, le=100.0)
    segments: TripodSegments = Field(default_factory=TripodSegments, description="segment inertias")
    joint_stops: JointStops = Field(default_factory=JointStops, description="the legs' mechanical stops")


def load_tripod(path) -> TripodConfig:
    return config.load(TripodConfig, path)


@dataclass(frozen=True)
class FootGround:
    """The ground under one foot (SI): the ground file's, with this foot's own changes."""

    height_offset_m: float                 # along the normal: > 0 a rock (a plateau), < 0 a hole
    stiffness_npm: float                   # k_i
    damping_nspm: float                    # b_i
    friction_coefficient: float            # mu
    friction_stiffness_npm: float          # k_fr
    friction_damping_nspm: float           # b_fr

    @classmethod
    def from_ground(cls, ground: config.GroundConfig, **changes) -> "FootGround":
        base = cls(0.0, ground.contact.stiffness_npm, ground.contact.damping_nspm, ground.friction.coefficient,
                   ground.friction.stiffness_npm, ground.friction.damping_nspm)
        return replace(base, **changes)


def _foot_ground_values(f: FootGround) -> dict:
    """An lrt_tripod_foot_ground initializer."""
    return {"height_offset": f.height_offset_m, "contact_stiffness": f.stiffness_npm, "contact_damping": f.damping_nspm,
            "friction_coefficient": f.friction_coefficient, "friction_stiffness": f.friction_stiffness_npm,
            "friction_damping": f.friction_damping_nspm}


HALF_SQRT3 = 0.86602540378443864676  # sin 60 degrees, as lrt_tripod.c's hips use it
# cos and sin of the multiples of 30 degrees from the quarter-turn values, as the C hips are: a landing
# turned by 120 degrees meets the legs where they are, not a rounding away.
_EXACT = {0: (1.0, 0.0), 30: (HALF_SQRT3, 0.5), 60: (0.5, HALF_SQRT3), 90: (0.0, 1.0)}


def horizontal(azimuth_deg: float) -> tuple[float, float, float]:
    """The horizontal unit vector toward an azimuth as the hips' (AZIMUTHS_DEG: (cos, 0, -sin); 0 is +x,
    leg 0's side); a multiple of 30 degrees exactly as the hips are."""
    a = azimuth_deg % 360.0
    if a % 30.0 == 0.0:
        quadrant, rest = divmod(int(a), 90)
        c, s = _EXACT[rest]
        c, s = ((c, s), (-s, c), (-c, -s), (s, -c))[quadrant]  # turned by quadrant quarter turns
        return (c + 0.0, 0.0, -s + 0.0)  # (+ 0.0: no negative zero)
    r = math.radians(a)
    return (math.cos(r), 0.0, -math.sin(r))


def slope_normal(slope_deg: float, azimuth_deg: float = 0.0) -> tuple[float, float, float]:
    """The unit normal of ground descending toward azimuth_deg (0: along +x) at slope_deg (0: level)."""
    a = math.radians(slope_deg)
    d = horizontal(azimuth_deg)
    return (math.sin(a) * d[0], math.cos(a), math.sin(a) * d[2])


def _triangle(principal: Sequence[float], what: str) -> None:
    a, b, c = sorted(principal)
    if c > a + b + 1e-12 * c:
        raise config.ConfigError(what, [f"principal inertias {tuple(principal)} kg m^2 break the triangle "
                                        f"inequality (each at most the sum of the other two): no rigid body has them"])


@dataclass(frozen=True)
class TripodModel:
    """The tripod's mechanics (SI), as lrt_tripod_params holds them."""

    leg: config.Leg                                   # segments and gravity (leg.body_mass_kg unused)
    body_mass_kg: float
    body_inertia_kgm2: tuple[float, float, float]     # about body x, y (axis), z
    hip_radius_m: float
    segment_axial_inertia_kgm2: tuple[float, float]
    segment_third_inertia_kgm2: tuple[float, float]
    ground_normal: tuple[float, float, float]
    feet: tuple[FootGround, FootGround, FootGround]
    contact_law: str = "kelvin_voigt"
    joint_limits: tuple[tuple[float, float], tuple[float, float]] | None = None  # rad, (min, max) hip, knee: stops
    stop_stiffness_nmprad: float = 0.0
    stop_damping_nmsprad: float = 0.0
    body_radius_m: float = 0.0          # the body's cylinder, for its contact with the ground (0: never touches)
    body_height_m: float = 0.0
    body_ground: FootGround | None = None  # the ground the body meets (default: the ground file's)

    @classmethod
    def build(cls, leg: config.Leg, tripod: TripodConfig, ground: config.GroundConfig,
              contact_law: str = "kelvin_voigt", slope_deg: float = 0.0,
              feet: Sequence[dict] = ({}, {}, {}), source: str = "tripod",
              joint_limits: config.JointLimits | None = None, slope_azimuth_deg: float = 0.0) -> "TripodModel":
        """The model of a tripod config on a ground: the ground file's contact under every foot
        with each foot's own changes (FootGround fields), the plane sloped by slope_deg, downhill toward
        slope_azimuth_deg; with
        joint_limits (the lander file's), the legs have mechanical stops there (none: no stops)."""
        seg = (leg.hip_segment, leg.knee_segment)
        third = tuple(tripod.segments.third_inertia_kgm2 if tripod.segments.third_inertia_kgm2 is not None
                      else s.inertia_kgm2 for s in seg)
        body = tripod.body.principal_inertia()
        _triangle(body, f"{source}: body")
        for k, s in enumerate(seg):
            _triangle((tripod.segments.axial_inertia_kgm2, s.inertia_kgm2, third[k]),
                      f"{source}: segment {k + 1} (segments.axial_inertia_kgm2, the lander's inertia_kgm2, "
                      f"segments.third_inertia_kgm2)")
        stops = {} if joint_limits is None else {
            "joint_limits": ((joint_limits.hip_min_rad, joint_limits.hip_max_rad),
                             (joint_limits.knee_min_rad, joint_limits.knee_max_rad)),
            "stop_stiffness_nmprad": tripod.joint_stops.stiffness_nmprad,
            "stop_damping_nmsprad": tripod.joint_stops.damping_nmsprad}
        return cls(leg, tripod.body.mass_kg, body, tripod.hip_radius_m, (tripod.segments.axial_inertia_kgm2,) * 2,
                   third, slope_normal(slope_deg, slope_azimuth_deg), tuple(FootGround.from_ground(ground, **f) for f in feet),
                   contact_law, **stops, body_radius_m=tripod.body.radius_m, body_height_m=tripod.body.height_m,
                   body_ground=FootGround.from_ground(ground))

    def struct_values(self, substeps: int = DEFAULT_SUBSTEPS, tick_s: float = PERIOD_S) -> dict:
        """An lrt_tripod_params initializer."""
        n = np.asarray(self.ground_normal, dtype=float)
        n = n / np.linalg.norm(n)
        return {
            "leg": leg_struct_values(self.leg),
            "body_mass": self.body_mass_kg,
            "body_inertia": list(self.body_inertia_kgm2),
            "segment_axial_inertia": list(self.segment_axial_inertia_kgm2),
            "segment_third_inertia": list(self.segment_third_inertia_kgm2),
            "hip_radius": self.hip_radius_m,
            "ground_normal": [float(v) for v in n],
            "foot": [_foot_ground_values(f) for f in self.feet],
            "contact_law": CONTACT_LAWS[self.contact_law],
            "joint_min": [-math.inf, -math.inf] if self.joint_limits is None else [lim[0] for lim in self.joint_limits],
            "joint_max": [math.inf, math.inf] if self.joint_limits is None else [lim[1] for lim in self.joint_limits],
            "stop_stiffness": self.stop_stiffness_nmprad,
            "stop_damping": self.stop_damping_nmsprad,
            "body_radius": self.body_radius_m,
            "body_height": self.body_height_m,
            "body_ground": _foot_ground_values(self.body_ground or self.feet[0]),
            "tick_s": tick_s,
            "substeps": substeps,
        }

    @property
    def total_mass_kg(self) -> float:
        return self.body_mass_kg + LEGS * (self.leg.hip_segment.mass_kg + self.leg.knee_segment.mass_kg)


@dataclass(frozen=True)
class Foot:
    """One foot at a state: where it is and what the ground does to it."""

    position_m: np.ndarray          # world
    velocity_mps: np.ndarray        # world
    penetration_m: float            # along the normal, > 0 in the ground
    force_n: np.ndarray             # world
    f_f: float                      # N, leg frame +x (radially inward): the law's friction input
    f_imp: float                    # N, leg frame +y (the body axis): the law's normal input
    f_out_of_plane: float           # N, leg frame +z: measured and logged, not used by the law
    in_contact: bool
    slipping: bool
    anchor_m: np.ndarray            # world: the friction spring's rest point (zero in the air)


def quaternion_about(axis: Sequence[float], angle_rad: float) -> tuple[float, float, float, float]:
    """The unit quaternion [w, x, y, z] of a rotation by angle_rad about axis."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    s = math.sin(0.5 * angle_rad)
    return (math.cos(0.5 * angle_rad), s * a[0], s * a[1], s * a[2])


def rotation_matrix(q: Sequence[float]) -> np.ndarray:
    """Body-to-world rotation of a quaternion [w, x, y, z]."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class TripodPlant:
    """The true tripod, advanced one control tick at a time with the six joint torques held."""

    def __init__(self, model: TripodModel, substeps: int = DEFAULT_SUBSTEPS, tick_s: float = PERIOD_S):
        self.model = model
        self._params = ffi.new("lrt_tripod_params *", model.struct_values(substeps, tick_s))
        self._state = ffi.new("lrt_tripod_state *")
        self._tau = ffi.new("double[6]")
        self._feet = ffi.new("lrt_tripod_foot[3]")
        self._scalars = ffi.new("double[3]")
        self.tick_s = tick_s
        self.ticks = 0

    def reset(self, position_m: Sequence[float], attitude: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
              velocity_mps: Sequence[float] = (0.0, 0.0, 0.0), rate_radps: Sequence[float] = (0.0, 0.0, 0.0),
              q: Sequence[float] = (0.0,) * 6, dq: Sequence[float] = (0.0,) * 6) -> None:
        """The body at position (world) with attitude, world velocity, body-frame angular rate;
        joints at q (rad) [hip 0, knee 0, hip 1, ...] and rates dq; every foot in the air."""
        lib.lrt_tripod_init(self._state, list(map(float, position_m)), list(map(float, attitude)),
                            list(map(float, velocity_mps)), list(map(float, rate_radps)), list(map(float, q)))
        for i, v in enumerate(dq):
            self._state.dq[i] = float(v)
        self.ticks = 0

    def advance(self, tau_nm: Sequence[float]) -> None:
        """One tick (tick_s) with the joint torques [hip 0, knee 0, hip 1, ...] (N m) held."""
        for i in range(6):
            self._tau[i] = tau_nm[i]
        lib.lrt_tripod_advance(self._params, self._state, self._tau)
        self.ticks += 1

    @property
    def time_s(self) -> float:
        return self.ticks * self.tick_s

    # ------------------------------------------------------------------ the state
    @property
    def position(self) -> np.ndarray:
        return np.array(list(self._state.position))

    @property
    def attitude(self) -> np.ndarray:
        return np.array(list(self._state.attitude))

    @property
    def velocity_body(self) -> np.ndarray:
        """The body CoM's velocity, body-frame components (m/s)."""
        return np.array(list(self._state.velocity))

    @property
    def velocity(self) -> np.ndarray:
        """The body CoM's velocity, world (m/s)."""
        return rotation_matrix(self.attitude) @ self.velocity_body

    @property
    def rate(self) -> np.ndarray:
        """The body's angular velocity, body-frame components (rad/s): what an IMU gives."""
        return np.array(list(self._state.rate))

    @property
    def q(self) -> np.ndarray:
        return np.array(list(self._state.q))

    @property
    def dq(self) -> np.ndarray:
        return np.array(list(self._state.dq))

    @property
    def in_contact(self) -> tuple[bool, bool, bool]:
        return tuple(bool(v) for v in self._state.in_contact)

    @property
    def anchors(self) -> np.ndarray:
        """Each foot's friction anchor, world (m; zero for a foot in the air)."""
        return np.array([f.anchor_m for f in self.feet()])

    def tilt_rad(self) -> float:
        """Angle between the body axis and the world's up (rad)."""
        return math.acos(max(-1.0, min(1.0, rotation_matrix(self.attitude)[1, 1])))

    def feet(self) -> list[Foot]:
        lib.lrt_tripod_feet(self._params, self._state, self._feet)
        out = []
        for f in self._feet:
            out.append(Foot(np.array(list(f.position)), np.array(list(f.velocity)), f.penetration,
                            np.array(list(f.force)), f.leg_frame_force[0], f.leg_frame_force[1],
                            f.leg_frame_force[2], bool(f.in_contact), bool(f.slipping), np.array(list(f.anchor))))
        return out

    def body_contact(self) -> tuple[np.ndarray, float, float]:
        """The ground's force on the body (world, N), its normal part's sum (N) and the body's lowest
        point above the ground plane (m, < 0: in it)."""
        force, normal, lowest = ffi.new("double[3]"), ffi.new("double *"), ffi.new("double *")
        lib.lrt_tripod_body_contact(self._params, self._state, force, normal, lowest)
        return np.array(list(force)), normal[0], lowest[0]

    def points(self) -> np.ndarray:
        """World positions [leg][hip, knee, foot][xyz] (m)."""
        out = ffi.new("double[3][3][3]")
        lib.lrt_tripod_points(self._params, self._state, out)
        return np.array([[list(p) for p in leg] for leg in out])

    def energy(self) -> tuple[float, float, float]:
        """Kinetic, gravitational and contact-spring energy (J)."""
        k, v, c = ffi.new("double *"), ffi.new("double *"), ffi.new("double *")
        lib.lrt_tripod_energy(self._params, self._state, k, v, c)
        return k[0], v[0], c[0]

    def com(self) -> tuple[np.ndarray, np.ndarray]:
        """The whole system's CoM position (m) and velocity (m/s), world."""
        p, v = ffi.new("double[3]"), ffi.new("double[3]")
        lib.lrt_tripod_com(self._params, self._state, p, v)
        return np.array(list(p)), np.array(list(v))

    def accelerations(self, tau_nm: Sequence[float] = (0.0,) * 6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """dv/dt (body components), domega/dt (body), joint accelerations at this state."""
        dv, dw, ddq = ffi.new("double[3]"), ffi.new("double[3]"), ffi.new("double[6]")
        lib.lrt_tripod_accelerations(self._params, self._state, list(map(float, tau_nm)), dv, dw, ddq)
        return np.array(list(dv)), np.array(list(dw)), np.array(list(ddq))

    def state_valid(self) -> bool:
        return bool(lib.lrt_tripod_state_valid(self._state))
