"""The tripod in MuJoCo: an independent engine to check firmware_sim/csrc/lrt_tripod.c against.

MuJoCo integrates the same bodies (an MJCF generated from the TripodModel: a free body and three
chains of two hinged segments) with its own RK4. Its contacts are off; each foot's force comes
from an independent Python implementation of the contact law below (not the project's C),
applied as a generalized force in MuJoCo's passive-force callback, which every RK4 stage calls.
As lrt_tripod does, each foot's contact mode is fixed for a whole step, touchdown and liftoff
are located inside the step (the state saved with mj_copyData and the step re-taken at a
fraction of its length, Illinois regula falsi to |height| < 1e-12 m), and a slipping foot's
friction anchor is dragged at the end of each step. The joints are driven through qfrc_applied,
held for each 1 ms tick.

MuJoCo's traps, as they bit: disabling both spring and damper stops the passive callback (so
neither is disabled; both are zero); each body's principal inertias must satisfy the triangle
inequality; the callback is process-global (restored in a ``finally``); the free joint's RK4
turns orientation by an exponential map, so orientation agrees to about 1e-8, not 1e-15.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from firmware_sim.plant.tripod import AZIMUTHS_DEG, TripodModel

EVENT_TOLERANCE_M = 1e-12
EVENT_ITERATIONS = 20
MAX_EVENTS_PER_STEP = 12


def _leg_axes(i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leg i's hip direction e (outward), joint axis a, and leg-frame x (inward), body frame."""
    phi = math.radians(AZIMUTHS_DEG[i])
    e = np.array([math.cos(phi), 0.0, -math.sin(phi)])
    a = np.array([math.sin(phi), 0.0, math.cos(phi)])
    return e, a, -e


def _full_inertia(axial: float, third: float, joint: float, e: np.ndarray, a: np.ndarray) -> str:
    """A hanging segment's inertia about its CoM, body axes: long axis -y, third axis e, joint axis a."""
    d = np.array([0.0, -1.0, 0.0])
    i = axial * np.outer(d, d) + third * np.outer(e, e) + joint * np.outer(a, a)
    return " ".join(f"{v:.17g}" for v in (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]))


def mjcf(model: TripodModel, timestep_s: float) -> str:
    """The tripod as MJCF: y up, gravity along -y, the segments hanging straight at q = 0."""
    leg = model.leg
    seg = (leg.hip_segment, leg.knee_segment)
    third = model.segment_third_inertia_kgm2
    legs = []
    for i in range(3):
        e, a, _ = _leg_axes(i)
        hip = model.hip_radius_m * e
        axis = " ".join(f"{v:.17g}" for v in a)
        inertia = [_full_inertia(model.segment_axial_inertia_kgm2[k], third[k], seg[k].inertia_kgm2, e, a)
                   for k in range(2)]
        legs.append(f"""
      <body name="thigh{i}" pos="{hip[0]:.17g} {hip[1]:.17g} {hip[2]:.17g}">
        <joint name="hip{i}" type="hinge" axis="{axis}"/>
        <inertial pos="0 {-0.5 * seg[0].length_m:.17g} 0" mass="{seg[0].mass_kg:.17g}" fullinertia="{inertia[0]}"/>
        <body name="shank{i}" pos="0 {-seg[0].length_m:.17g} 0">
          <joint name="knee{i}" type="hinge" axis="{axis}"/>
          <inertial pos="0 {-0.5 * seg[1].length_m:.17g} 0" mass="{seg[1].mass_kg:.17g}" fullinertia="{inertia[1]}"/>
          <site name="foot{i}" pos="0 {-seg[1].length_m:.17g} 0"/>
        </body>
      </body>""")
    ib = " ".join(f"{v:.17g}" for v in model.body_inertia_kgm2)
    return f"""<mujoco model="lander_rt tripod">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{timestep_s:.17g}" integrator="RK4" gravity="0 {-leg.gravity_mps2:.17g} 0">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="lander">
      <freejoint name="free"/>
      <inertial pos="0 0 0" mass="{model.body_mass_kg:.17g}" diaginertia="{ib}"/>{"".join(legs)}
    </body>
  </worldbody>
</mujoco>"""


# ---------------------------------------------------------------------- the contact law, again
@dataclass
class FootContact:
    """One foot's contact state: its mode (fixed over a step) and its friction anchor (world)."""

    in_contact: bool = False
    anchor: np.ndarray = field(default_factory=lambda: np.zeros(3))


def contact_force(ground, normal: np.ndarray, clipped: bool, foot: FootContact, pos: np.ndarray,
                  vel: np.ndarray) -> tuple[np.ndarray, bool]:
    """The ground's force on a foot (world, N) and whether it slips: Kelvin-Voigt along the normal,
    a tangential spring-damper from the anchor bounded by mu |f_n|."""
    if not foot.in_contact:
        return np.zeros(3), False
    penetration = ground.height_offset_m - normal @ pos
    v_n = normal @ vel
    f_n = ground.stiffness_npm * penetration - ground.damping_nspm * v_n
    if clipped:
        f_n = max(f_n, 0.0)
    stretch = pos - foot.anchor
    stretch_t = stretch - (normal @ stretch) * normal
    vel_t = vel - v_n * normal
    f_t = -ground.friction_stiffness_npm * stretch_t - ground.friction_damping_nspm * vel_t
    bound = ground.friction_coefficient * abs(f_n)
    size = float(np.linalg.norm(f_t))
    slipping = size > bound
    if slipping:
        f_t = f_t * (bound / size)
    return f_n * normal + f_t, slipping


class MujocoTripod:
    """The tripod in MuJoCo, stepped per control tick like TripodPlant (substeps RK4 steps a tick)."""

    def __init__(self, model: TripodModel, substeps: int = 2, tick_s: float = 1e-3):
        self.model = model
        self.h = tick_s / substeps
        self.substeps = substeps
        self.tick_s = tick_s
        self.m = mujoco.MjModel.from_xml_string(mjcf(model, self.h))
        self.d = mujoco.MjData(self.m)
        self._save = mujoco.MjData(self.m)
        self._probe = mujoco.MjData(self.m)
        self.normal = np.asarray(model.ground_normal, dtype=float) / np.linalg.norm(model.ground_normal)
        self.clipped = model.contact_law == "kelvin_voigt_clipped"
        self.sites = [mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, f"foot{i}") for i in range(3)]
        self.body = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_BODY, "lander")
        self.feet = [FootContact() for _ in range(3)]
        self._jac = np.zeros((3, self.m.nv))
        self.ticks = 0

    # ------------------------------------------------------------------ state
    def reset(self, position, attitude, world_velocity, rate, q, dq=(0.0,) * 6) -> None:
        self.d.qpos[:] = [*position, *attitude, *q]
        self.d.qvel[:] = [*world_velocity, *rate, *dq]
        mujoco.mj_forward(self.m, self.d)
        self.feet = [FootContact() for _ in range(3)]
        self.ticks = 0

    def _foot(self, d, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Foot i's world position and velocity in d (kinematics of d's qpos computed)."""
        mujoco.mj_jacSite(self.m, d, self._jac, None, self.sites[i])
        return d.site_xpos[self.sites[i]].copy(), self._jac @ d.qvel

    def heights(self, d) -> np.ndarray:
        mujoco.mj_kinematics(self.m, d)
        return np.array([self.normal @ d.site_xpos[s] - self.model.feet[i].height_offset_m
                         for i, s in enumerate(self.sites)])

    def foot_forces(self, d=None) -> list[tuple[np.ndarray, bool, np.ndarray, np.ndarray]]:
        """Each foot's (force, slipping, position, velocity), world, at d's state."""
        d = self.d if d is None else d
        mujoco.mj_kinematics(self.m, d)
        mujoco.mj_comPos(self.m, d)
        out = []
        for i in range(3):
            pos, vel = self._foot(d, i)
            force, slipping = contact_force(self.model.feet[i], self.normal, self.clipped, self.feet[i], pos, vel)
            out.append((force, slipping, pos, vel))
        return out

    def leg_frame_forces(self) -> np.ndarray:
        """Per leg [f_f (+x inward), f_imp (+y body axis), out of plane (+z)] at the current state."""
        rot = self.d.xmat[self.body].reshape(3, 3)
        out = []
        for i, (force, *_rest) in enumerate(self.foot_forces()):
            e, a, x = _leg_axes(i)
            f_b = rot.T @ force
            out.append([f_b @ x, f_b[1], f_b @ np.cross(x, [0.0, 1.0, 0.0])])
        return np.array(out)

    # ------------------------------------------------------------------ stepping
    def _passive(self, m, d) -> None:
        for i in range(3):
            pos, vel = self._foot(d, i)
            force, _ = contact_force(self.model.feet[i], self.normal, self.clipped, self.feet[i], pos, vel)
            if self.feet[i].in_contact:
                d.qfrc_passive[:] += self._jac.T @ force

    def _step(self, length_s: float) -> None:
        self.m.opt.timestep = length_s
        mujoco.mj_step(self.m, self.d)

    def _beyond(self, heights: np.ndarray, which) -> float:
        values = [heights[i] if self.feet[i].in_contact else -heights[i] for i in range(3) if which[i]]
        return max(values)

    def _substep(self) -> None:
        remaining, events = self.h, 0
        for i, y in enumerate(self.heights(self.d)):
            if (y > 0.0) if self.feet[i].in_contact else (y < 0.0):
                self._switch(i)
        while remaining > 0.0:
            mujoco.mj_copyData(self._save, self.m, self.d)
            h0 = self.heights(self._save)
            self._step(remaining)
            h1 = self.heights(self.d)
            which = [(h1[i] > 0.0) if self.feet[i].in_contact else (h1[i] < 0.0) for i in range(3)]
            if events < MAX_EVENTS_PER_STEP and any(which):
                lo, flo, hi, fhi, theta, side = 0.0, self._beyond(h0, which), 1.0, self._beyond(h1, which), 1.0, 0
                for _ in range(EVENT_ITERATIONS):
                    theta = lo + (hi - lo) * flo / (flo - fhi)
                    mujoco.mj_copyData(self.d, self.m, self._save)
                    self._step(theta * remaining)
                    fm = self._beyond(self.heights(self.d), which)
                    if abs(fm) < EVENT_TOLERANCE_M:
                        break
                    if fm > 0.0:
                        hi, fhi = theta, fm
                        if side == 1:
                            flo *= 0.5
                        side = 1
                    else:
                        lo, flo = theta, fm
                        if side == -1:
                            fhi *= 0.5
                        side = -1
                hm = self.heights(self.d)
                beyond = [hm[i] if self.feet[i].in_contact else -hm[i] for i in range(3)]
                located = max((i for i in range(3) if which[i]), key=lambda i: beyond[i])
                forces = self.foot_forces()
                remaining -= theta * remaining
                for i in range(3):
                    v_n = self.normal @ forces[i][3]
                    rate_out = v_n if self.feet[i].in_contact else -v_n
                    if i == located or (beyond[i] > -EVENT_TOLERANCE_M and rate_out > 0.0):
                        self._switch(i)
                events += 1
            else:
                remaining = 0.0
        self._drag_anchors()

    def _switch(self, i: int) -> None:
        foot = self.feet[i]
        foot.in_contact = not foot.in_contact
        if foot.in_contact:
            mujoco.mj_kinematics(self.m, self.d)
            foot.anchor = self.d.site_xpos[self.sites[i]].copy()

    def _drag_anchors(self) -> None:
        for i, (force, slipping, pos, vel) in enumerate(self.foot_forces()):
            g = self.model.feet[i]
            if not (self.feet[i].in_contact and slipping and g.friction_stiffness_npm > 0.0):
                continue
            f_t = force - (self.normal @ force) * self.normal
            v_t = vel - (self.normal @ vel) * self.normal
            self.feet[i].anchor = pos + (f_t + g.friction_damping_nspm * v_t) / g.friction_stiffness_npm

    def advance(self, tau) -> None:
        """One control tick with the six joint torques held (qfrc_applied)."""
        self.d.qfrc_applied[:] = 0.0
        self.d.qfrc_applied[6:12] = tau
        previous = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(self._passive)
        try:
            for _ in range(self.substeps):
                self._substep()
        finally:
            mujoco.set_mjcb_passive(previous)
        mujoco.mj_kinematics(self.m, self.d)
        self.ticks += 1

    # ------------------------------------------------------------------ what tests compare
    @property
    def position(self) -> np.ndarray:
        return self.d.qpos[0:3].copy()

    @property
    def attitude(self) -> np.ndarray:
        return self.d.qpos[3:7].copy()

    @property
    def q(self) -> np.ndarray:
        return self.d.qpos[7:13].copy()

    @property
    def dq(self) -> np.ndarray:
        return self.d.qvel[6:12].copy()
