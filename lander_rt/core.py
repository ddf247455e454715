"""The Python face of the C core: the one place that imports the compiled module.

:class:`LegModel` exposes the dynamics of the Appendix and Eq. (6) and the foot
kinematics of Eqs. (10)-(12) as numpy arrays; :class:`Controller` evaluates the
impedance law of Eqs. (13)-(14) in one cffi call per tick; :class:`Supervisor` steps the
lifecycle (lrt_supervisor.h) after it, in one more. Units are SI; angles in rad;
q = [y_b, q1, q2] for the full model, [q1, q2] for the joints.
"""
from __future__ import annotations

import functools
import threading

import enum
from typing import NamedTuple, Sequence

import numpy as np

from lander_rt import _core
from lander_rt.cfields import GAIN_FIELDS, JOINT_FIELDS, LEG_FIELDS, SUPERVISOR_FIELDS, struct_values
from lander_rt.config import (SCHEDULE_MAX_BANDS, GainsConfig, LanderConfig, Leg, SupervisorSettings,
                              TripodLifecycleSettings)

ffi = _core.ffi
lib = _core.lib

__all__ = [
    "Status",
    "ConfigRejected",
    "GeneralizedDynamics",
    "FootKinematics",
    "TorqueResult",
    "LegModel",
    "Controller",
    "Lifecycle",
    "Fault",
    "Request",
    "Supervisor",
    "TripodLifecycle",
    "gains_crc32",
    "GainScheduler",
    "schedule_struct_values",
    "leg_struct_values",
    "supervisor_struct_values",
    "tripod_lifecycle_struct_values",
    "LEG_FAULT_POLICIES",
    "FORCE_CONVENTIONS",
]


def _check_struct_fields() -> None:
    """The compiled structs and the schema's field lists agree (lander_rt/cfields.py)."""
    for ctype, fields in (("lrt_impedance_gains", GAIN_FIELDS), ("lrt_leg_params", LEG_FIELDS),
                          ("lrt_supervisor_config", SUPERVISOR_FIELDS)):
        compiled = [name for name, _ in ffi.typeof(ctype).fields]
        declared = [f.c_name for f in fields]
        if compiled != declared:
            raise ImportError(f"{ctype} has fields {compiled} but the schema declares {declared}: "
                              "add the field to both (lander_rt/cfields.py states the rule)")


_check_struct_fields()
if lib.LRT_SCHEDULE_MAX_BANDS != SCHEDULE_MAX_BANDS:
    raise ImportError(f"lrt_gain_schedule.h allows {lib.LRT_SCHEDULE_MAX_BANDS} bands, the schema "
                      f"{SCHEDULE_MAX_BANDS}: make them agree")


class Status(enum.IntFlag):
    """Status bits of one evaluation of the law (lrt_impedance.h)."""

    OK = lib.LRT_STATUS_OK
    TORQUE_SATURATED = lib.LRT_STATUS_TORQUE_SATURATED
    NEAR_SINGULAR = lib.LRT_STATUS_NEAR_SINGULAR
    JOINT_LIMIT = lib.LRT_STATUS_JOINT_LIMIT
    NONFINITE_INPUT = lib.LRT_STATUS_NONFINITE_INPUT
    NONFINITE_OUTPUT = lib.LRT_STATUS_NONFINITE_OUTPUT


class Lifecycle(enum.IntEnum):
    """A leg's lifecycle (lrt_supervisor.h; the DBC's ControllerStatus.State), and DEGRADED, which
    only a tripod's lander takes (lrt_tripod_lifecycle.h)."""

    INACTIVE = lib.LRT_LIFECYCLE_INACTIVE
    ACTIVE = lib.LRT_LIFECYCLE_ACTIVE
    FAULT = lib.LRT_LIFECYCLE_FAULT
    DEGRADED = lib.LRT_LIFECYCLE_DEGRADED


class Fault(enum.IntEnum):
    """Why FAULT latched (lrt_supervisor.h; the DBC's ControllerStatus.Fault)."""

    NONE = lib.LRT_FAULT_NONE
    STALE_INPUT = lib.LRT_FAULT_STALE_INPUT
    PEER_TIMEOUT = lib.LRT_FAULT_PEER_TIMEOUT
    NONFINITE = lib.LRT_FAULT_NONFINITE
    JOINT_LIMIT = lib.LRT_FAULT_JOINT_LIMIT
    TORQUE_SATURATED = lib.LRT_FAULT_TORQUE_SATURATED
    NEAR_SINGULAR = lib.LRT_FAULT_NEAR_SINGULAR


class Request(enum.IntFlag):
    """Requests to the lifecycle, applied at the next step in the order reset, disarm, arm."""

    NONE = 0
    ARM = lib.LRT_REQUEST_ARM
    DISARM = lib.LRT_REQUEST_DISARM
    RESET = lib.LRT_REQUEST_RESET


FORCE_CONVENTIONS = {
    "compress_under_load": lib.LRT_FORCE_COMPRESS_UNDER_LOAD,
    "paper_literal": lib.LRT_FORCE_PAPER_LITERAL,
}

LEG_FAULT_POLICIES = {
    "isolate": lib.LRT_LEG_FAULT_ISOLATE,
    "all": lib.LRT_LEG_FAULT_ALL,
}

_CONFIG_ERRORS = {
    lib.LRT_CONFIG_BAD_LEG: "leg parameters",
    lib.LRT_CONFIG_BAD_GAINS: "impedance gains",
    lib.LRT_CONFIG_BAD_REFERENCE: "reference pose",
    lib.LRT_CONFIG_BAD_TORQUE_LIMIT: "torque limits",
    lib.LRT_CONFIG_BAD_JOINT_LIMIT: "joint limits",
    lib.LRT_CONFIG_BAD_SINGULAR_GUARD: "singularity guard",
    lib.LRT_CONFIG_BAD_FORCE_CONVENTION: "force convention",
    lib.LRT_CONFIG_BAD_SUPERVISOR: "supervisor settings",
}


class ConfigRejected(ValueError):
    """The C core's own configure-time check refused a controller."""


class GeneralizedDynamics(NamedTuple):
    """Eq. (6): M_g (2x2, kg m^2), J_g^T (2x2, m, f_ex -> torque), C_g (2, N m)."""

    mass: np.ndarray
    jacobian_t: np.ndarray
    bias: np.ndarray


class FootKinematics(NamedTuple):
    """Eqs. (10)-(12): x~, y~ (m), their rates (m/s), a (2x2, m/rad), n (2, m/s^2)."""

    x_rel: float
    y_rel: float
    dx_rel: float
    dy_rel: float
    a: np.ndarray
    n: np.ndarray


class TorqueResult(NamedTuple):
    """One evaluation of the law. Torques in N m: hip, knee."""

    tau_hip: float
    tau_knee: float
    status: int


class LegSample(NamedTuple):
    """One leg's inputs to the law at a tick, wherever they are handed over (the node's frames, a
    simulation's sensors): joint angles q1 (hip), q2 (knee) in rad, their rates dq1, dq2 in rad/s,
    the foot's normal force f_imp along +y and friction f_f along +x in N (docs/model.md §5).
    ``Controller.torque(*sample)`` takes them in this one order."""

    q1: float
    q2: float
    dq1: float
    dq2: float
    f_imp: float
    f_f: float


_impedance_torque = lib.lrt_impedance_torque
_new_tuple = tuple.__new__


def leg_sample(q1: float, q2: float, dq1: float, dq2: float, f_imp: float, f_f: float) -> LegSample:
    """A LegSample without NamedTuple's Python-level __new__ (about 0.7 us): the node makes one per leg a tick."""
    return _new_tuple(LegSample, (q1, q2, dq1, dq2, f_imp, f_f))


def leg_struct_values(leg: Leg) -> dict[str, float]:
    """The fields of lrt_leg_params for a leg config (an initializer for any cffi module)."""
    return struct_values(LEG_FIELDS, leg)


def _leg_params(leg: Leg):
    return ffi.new("lrt_leg_params *", leg_struct_values(leg))


def _impedance_gains(gains: GainsConfig):
    return ffi.new("lrt_impedance_gains *", struct_values(GAIN_FIELDS, gains))


def _vec(values: Sequence[float], n: int, name: str):
    values = [float(v) for v in values]
    if len(values) != n:
        raise ValueError(f"{name} needs {n} values, got {len(values)}")
    return ffi.new(f"double[{n}]", values)


def _joint_state(q: Sequence[float], dq: Sequence[float]):
    s = ffi.new("lrt_joint_state *")
    s.q[0], s.q[1] = float(q[0]), float(q[1])
    s.dq[0], s.dq[1] = float(dq[0]), float(dq[1])
    return s


def _array(buf, shape: tuple[int, ...]) -> np.ndarray:
    return np.frombuffer(ffi.buffer(buf), dtype=np.float64).reshape(shape).copy()


class LegModel:
    """The leg dynamics of the Appendix, Eq. (6) and Eqs. (10)-(12), evaluated by the C core."""

    def __init__(self, leg: Leg):
        self.leg = leg
        self._p = _leg_params(leg)

    def foot_position(self, q: Sequence[float], x_b: float = 0.0) -> np.ndarray:
        """[x_f, y_f] in m, Eq. (11), for q = [y_b, q1, q2] and the body's x_b."""
        out = ffi.new("double[2]")
        lib.lrt_foot_position(self._p, _vec(q, 3, "q"), float(x_b), out)
        return _array(out, (2,))

    def mass_matrix(self, q: Sequence[float]) -> np.ndarray:
        """M(q), 3x3 (kg, kg m, kg m^2), of Eq. (1)."""
        out = ffi.new("double[9]")
        lib.lrt_mass_matrix(self._p, _vec(q, 3, "q"), out)
        return _array(out, (3, 3))

    def bias_vector(self, q: Sequence[float], dq: Sequence[float]) -> np.ndarray:
        """C(q, dq), 3 (N, N m, N m): gravity, centrifugal and Coriolis terms of Eq. (1)."""
        out = ffi.new("double[3]")
        lib.lrt_bias_vector(self._p, _vec(q, 3, "q"), _vec(dq, 3, "dq"), out)
        return _array(out, (3,))

    def contact_jacobian_t(self, q: Sequence[float]) -> np.ndarray:
        """J^T(q), 3x2: columns act on f_ex = [f_imp (y), f_f (x)]."""
        out = ffi.new("double[6]")
        lib.lrt_contact_jacobian_t(self._p, _vec(q, 3, "q"), out)
        return _array(out, (3, 2))

    def generalized_dynamics(self, q: Sequence[float], dq: Sequence[float]) -> GeneralizedDynamics:
        """M_g, J_g^T, C_g of Eq. (6) at joint angles q = [q1, q2] and rates dq."""
        out = ffi.new("lrt_generalized_dynamics *")
        lib.lrt_generalized_dynamics_eval(self._p, _joint_state(q, dq), out)
        return GeneralizedDynamics(_array(out.mass, (2, 2)), _array(out.jacobian_t, (2, 2)), _array(out.bias, (2,)))

    def foot_kinematics(
        self, q_ref: Sequence[float], q: Sequence[float], dq: Sequence[float]
    ) -> FootKinematics:
        """x~, y~, rates, a_ij, n_i of Eqs. (10)-(12) against the reference [q10, q20]."""
        out = ffi.new("lrt_foot_kinematics *")
        lib.lrt_foot_kinematics_eval(self._p, _vec(q_ref, 2, "q_ref"), _joint_state(q, dq), out)
        return FootKinematics(
            out.x_rel, out.y_rel, out.dx_rel, out.dy_rel, _array(out.a, (2, 2)), _array(out.n, (2,))
        )


class Controller:
    """The impedance law of Eqs. (9)-(14) for one leg, configured once.

    ``torque()`` is the per-tick call: it fills preallocated C structs, makes one
    call into the core and returns hip and knee torques (N m) with status bits.
    """

    def __init__(self, lander: LanderConfig, gains: GainsConfig):
        self.lander = lander
        self.gains = gains
        c = ffi.new("lrt_controller *", {
            "leg": leg_struct_values(lander.leg),
            "gains": struct_values(GAIN_FIELDS, gains),
            **struct_values(JOINT_FIELDS, lander),
            "force_convention": FORCE_CONVENTIONS[lander.controller.force_convention],
        })
        code = lib.lrt_controller_check(c)
        if code != lib.LRT_CONFIG_OK:
            raise ConfigRejected(f"the C core rejected the controller's {_CONFIG_ERRORS.get(code, code)}")
        self._c = c
        # The per-tick inputs live in one flat buffer [q1, q2, dq1, dq2, f_imp, f_f], viewed
        # as the core's two input structs, so a tick fills them with one slice assignment.
        if (ffi.sizeof("lrt_joint_state"), ffi.offsetof("lrt_joint_state", "dq"),
                ffi.sizeof("lrt_foot_force"), ffi.offsetof("lrt_impedance_output", "tau")) != (32, 16, 16, 0):
            raise RuntimeError("unexpected layout of the core's structs")
        self._inputs = ffi.new("double[6]")
        self._state = ffi.cast("lrt_joint_state *", self._inputs)
        self._force = ffi.cast("lrt_foot_force *", self._inputs + 4)
        self._out = ffi.new("lrt_impedance_output *")
        self._tau = ffi.cast("double *", self._out)

    def struct_bytes(self) -> bytes:
        """The configured lrt_controller as bytes, for another cffi module built from the same
        header (the ground-side plant loop copies it rather than rebuilding it)."""
        return bytes(ffi.buffer(self._c))

    @property
    def reference_pose(self) -> tuple[float, float]:
        """[q10, q20] in rad."""
        return (self._c.q_ref[0], self._c.q_ref[1])

    def torque(self, q1: float, q2: float, dq1: float, dq2: float, f_imp: float, f_f: float) -> TorqueResult:
        """Eq. (14) torques (N m) from joint angles (rad), rates (rad/s) and the foot force (N), in a
        LegSample's order (``torque(*sample)``): positional, the 1 kHz path.

        ``f_imp`` is the normal ground reaction on the foot along +y, ``f_f`` the friction along +x.
        """
        self._inputs[0:6] = (q1, q2, dq1, dq2, f_imp, f_f)
        status = _impedance_torque(self._c, self._state, self._force, self._out)
        tau = self._tau
        # tuple.__new__ skips NamedTuple's Python-level __new__ (about 0.7 us a tick).
        return _new_tuple(TorqueResult, (tau[0], tau[1], status))

    def evaluate(
        self, q: Sequence[float], dq: Sequence[float], foot_force: Sequence[float]
    ) -> dict[str, np.ndarray | Status]:
        """The whole output of one evaluation: tau, tau_demand, qdd_desired (arrays) and status."""
        r = self.torque(q[0], q[1], dq[0], dq[1], foot_force[0], foot_force[1])
        out = self._out
        return {
            "tau": np.array([r.tau_hip, r.tau_knee]),
            "tau_demand": _array(out.tau_demand, (2,)),
            "qdd_desired": _array(out.qdd_desired, (2,)),
            "status": Status(r.status),
        }


def gains_crc32(gains: GainsConfig) -> int:
    """The core's CRC-32 over the gain table (lrt_gains_crc32)."""
    return int(lib.lrt_gains_crc32(_impedance_gains(gains)))


_SCHEDULE_ERRORS = {lib.LRT_SCHEDULE_BAD_BANDS: "number of bands", lib.LRT_SCHEDULE_BAD_EDGES: "band edges",
                    lib.LRT_SCHEDULE_BAD_GAINS: "gains of a band", lib.LRT_SCHEDULE_BAD_DEFAULT: "default band",
                    lib.LRT_SCHEDULE_BAD_LATCH: "touchdown latch settings"}


def schedule_struct_values(schedule) -> dict:
    """An lrt_gain_schedule initializer from a lander_rt.schedule.LoadedSchedule."""
    edges = schedule.edges
    c = schedule.config
    return {"n_bands": len(schedule.gains), "edge": edges + [0.0] * (SCHEDULE_MAX_BANDS + 1 - len(edges)),
            "gains": [struct_values(GAIN_FIELDS, g) for g in schedule.gains],
            "default_band": c.default_band, "touchdown_force": c.touchdown_force_n,
            "touchdown_ticks": c.touchdown_ticks, "reselect_airborne_ticks": schedule.reselect_airborne_ticks}


class GainScheduler:
    """The gain schedule's selector and touchdown latch (lrt_schedule_step), stepped once per tick
    before the law; ``controller`` is the law with the selected band's gains."""

    def __init__(self, lander: LanderConfig, schedule):
        self.schedule = schedule
        self.controllers = [Controller(lander, g) for g in schedule.gains]  # each band's law, checked
        self._s = ffi.new("lrt_gain_schedule *", schedule_struct_values(schedule))
        code = lib.lrt_schedule_check(self._s, self.controllers[0]._c)
        if code != lib.LRT_SCHEDULE_OK:
            raise ConfigRejected(f"the C core rejected the schedule's {_SCHEDULE_ERRORS.get(code, code)}")
        self._state = ffi.new("lrt_schedule_state *")
        lib.lrt_schedule_init(self._s, self._state)
        self._nav = ffi.new("lrt_nav_estimate *")

    def struct_bytes(self) -> bytes:
        """The configured lrt_gain_schedule as bytes (for the ground-side loop's own copy)."""
        return bytes(ffi.buffer(self._s))

    def crc32(self) -> int:
        return int(lib.lrt_schedule_crc32(self._s))

    def band_of(self, v: float) -> tuple[int, bool]:
        """(band, outside the table) of a descent velocity (m/s)."""
        out = ffi.new("int32_t *")
        band = lib.lrt_schedule_band(self._s, v, out)
        return int(band), bool(out[0])

    def step(self, f_normal: float, valid: bool, fresh: bool, descent_velocity: float) -> int:
        """One tick: the band whose gains the law uses now."""
        nav = self._nav
        nav.valid, nav.fresh, nav.descent_velocity = int(valid), int(fresh), descent_velocity
        return lib.lrt_schedule_step(self._s, self._state, f_normal, nav)

    @property
    def controller(self) -> "Controller":
        return self.controllers[self._state.band]

    @property
    def band(self) -> int:
        return int(self._state.band)

    @property
    def latched(self) -> bool:
        return bool(self._state.latched)

    @property
    def flags(self) -> int:
        return int(self._state.flags)

    @property
    def counts(self) -> dict[str, int]:
        """Requests refused, band changes, estimates outside the table."""
        st = self._state
        return {"refused": int(st.refused), "switches": int(st.switches), "out_of_table": int(st.out_of_table)}


class Supervisor:
    """The lifecycle of one leg (lrt_supervisor_step), stepped once per tick after the law.

    ``step()`` takes this tick's law result (None when an input has had no valid sample yet),
    the age of each input in ticks (0: fresh this tick, -1: none yet), whether the peer is alive
    and the requests received, and returns the command (N m): the law's torque when ACTIVE,
    else zero.
    """

    def __init__(self, settings: SupervisorSettings, controller: Controller, armed: bool = False):
        self.settings = settings
        self._cfg = ffi.new("lrt_supervisor_config *", supervisor_struct_values(settings))
        code = lib.lrt_supervisor_check(self._cfg)
        if code != lib.LRT_CONFIG_OK:
            raise ConfigRejected(f"the C core rejected the {_CONFIG_ERRORS.get(code, code)}")
        self._ctl = controller._c
        self._state = ffi.new("lrt_supervisor_state *")
        lib.lrt_supervisor_init(self._state, int(armed))
        self._in = ffi.new("lrt_supervisor_input *")
        self._tau_law = ffi.new("double[2]")
        self._tau = ffi.new("double[2]")

    @property
    def lifecycle(self) -> Lifecycle:
        return Lifecycle(self._state.lifecycle)

    @property
    def fault(self) -> Fault:
        return Fault(self._state.fault)

    def step(self, law: TorqueResult | None, q1: float, q2: float, ages: Sequence[int], peer_alive: bool,
             requests: int = 0) -> tuple[float, float]:
        i = self._in
        if law is None:
            i.law_evaluated, i.status = 0, 0
            self._tau_law[0] = self._tau_law[1] = 0.0
        else:
            i.law_evaluated, i.status = 1, law.status
            self._tau_law[0], self._tau_law[1] = law.tau_hip, law.tau_knee
        i.q[0], i.q[1] = q1, q2
        i.input_age[0], i.input_age[1], i.input_age[2] = ages
        i.peer_alive = 1 if peer_alive else 0
        i.requests = requests
        lib.lrt_supervisor_step(self._cfg, self._ctl, self._state, i, self._tau_law, self._tau)
        return self._tau[0], self._tau[1]

    # The node's interface over its legs, as TripodLifecycle has it: here one leg, the lander's own.
    legs = 1

    def leg_lifecycle(self, leg: int) -> Lifecycle:
        return self.lifecycle

    def leg_fault(self, leg: int) -> Fault:
        return self.fault

    def commanding(self, leg: int) -> bool:
        """Whether the law's torque is commanded: ACTIVE."""
        return self._state.lifecycle == lib.LRT_LIFECYCLE_ACTIVE

    def state_key(self) -> tuple[int, int]:
        """The lifecycle and fault as plain ints: a cheap per-tick test of whether they changed."""
        s = self._state
        return s.lifecycle, s.fault

    def step_legs(self, laws: Sequence[TorqueResult | None], qs: Sequence[tuple[float, float]],
                  ages: Sequence[Sequence[int]], peer_alive: Sequence[bool], requests: int = 0) -> tuple[float, ...]:
        """``step`` in the legs' form (one-element sequences)."""
        return self.step(laws[0], qs[0][0], qs[0][1], ages[0], peer_alive[0], requests)


class TripodLifecycle:
    """The lander's lifecycle over a tripod's three legs (lrt_tripod_lifecycle_step), stepped once per
    tick after the three laws: the legs arm together, and one leg's fault does to the others what
    ``policy.leg_fault_policy`` says (isolate or all). The three legs share one controller
    configuration (they are alike)."""

    legs = 3

    def __init__(self, settings: SupervisorSettings, policy: TripodLifecycleSettings, controller: Controller,
                 armed: bool = False):
        self.settings = settings
        self.policy = policy
        self._leg_cfg = ffi.new("lrt_supervisor_config *", supervisor_struct_values(settings))
        self._cfg = ffi.new("lrt_tripod_lifecycle_config *", tripod_lifecycle_struct_values(policy))
        for code in (lib.lrt_supervisor_check(self._leg_cfg), lib.lrt_tripod_lifecycle_check(self._cfg)):
            if code != lib.LRT_CONFIG_OK:
                raise ConfigRejected(f"the C core rejected the {_CONFIG_ERRORS.get(code, code)}")
        self._ctl = controller._c
        self._state = ffi.new("lrt_tripod_lifecycle_state *")
        lib.lrt_tripod_lifecycle_init(self._state, int(armed))
        self._in = ffi.new(f"lrt_supervisor_input[{self.legs}]")
        self._tau_law = ffi.new(f"double[{2 * self.legs}]")
        self._tau = ffi.new(f"double[{2 * self.legs}]")

    @property
    def lifecycle(self) -> Lifecycle:
        """The lander's: INACTIVE, ACTIVE, DEGRADED or FAULT."""
        return Lifecycle(self._state.lifecycle)

    def leg_lifecycle(self, leg: int) -> Lifecycle:
        return Lifecycle(self._state.leg[leg].lifecycle)

    def leg_fault(self, leg: int) -> Fault:
        return Fault(self._state.leg[leg].fault)

    @property
    def fault(self) -> Fault:
        """The fault of the lowest-numbered leg in FAULT (NONE if none is)."""
        return next((f for f in map(self.leg_fault, range(self.legs)) if f != Fault.NONE), Fault.NONE)

    def commanding(self, leg: int) -> bool:
        """Whether the leg's law torque is commanded (its own lifecycle ACTIVE, and no ALL latch)."""
        return self._state.leg[leg].lifecycle == lib.LRT_LIFECYCLE_ACTIVE and not self._state.all_latched

    def state_key(self) -> tuple[int, ...]:
        """The lander's lifecycle and each leg's lifecycle and fault as plain ints: a cheap per-tick
        test of whether any changed."""
        s = self._state
        return (s.lifecycle, *(v for leg in s.leg[0:self.legs] for v in (leg.lifecycle, leg.fault)))

    def step_legs(self, laws: Sequence[TorqueResult | None], qs: Sequence[tuple[float, float]],
                  ages: Sequence[Sequence[int]], peer_alive: Sequence[bool], requests: int = 0) -> tuple[float, ...]:
        """One tick: each leg's law (None: an input has had no valid sample yet), joint angles (rad),
        input ages (ticks) and peer liveness, and the lander's requests. Returns the six commands
        [hip 0, knee 0, hip 1, knee 1, hip 2, knee 2] (N m)."""
        for n, (law, q, age, alive) in enumerate(zip(laws, qs, ages, peer_alive)):
            i = self._in[n]
            if law is None:
                i.law_evaluated, i.status = 0, 0
                self._tau_law[2 * n] = self._tau_law[2 * n + 1] = 0.0
            else:
                i.law_evaluated, i.status = 1, law.status
                self._tau_law[2 * n], self._tau_law[2 * n + 1] = law.tau_hip, law.tau_knee
            i.q[0], i.q[1] = q
            i.input_age[0], i.input_age[1], i.input_age[2] = age
            i.peer_alive = 1 if alive else 0
        lib.lrt_tripod_lifecycle_step(self._cfg, self._leg_cfg, self._ctl, self._state, self._in, requests,
                                      self._tau_law, self._tau)
        return tuple(self._tau[0:2 * self.legs])


def tripod_lifecycle_struct_values(settings: TripodLifecycleSettings) -> dict:
    """An lrt_tripod_lifecycle_config initializer (for any cffi module built from the core's headers)."""
    return {"leg_fault_policy": LEG_FAULT_POLICIES[settings.leg_fault_policy]}


def supervisor_struct_values(settings: SupervisorSettings) -> dict:
    """An lrt_supervisor_config initializer (for any cffi module built from the core's headers)."""
    return struct_values(SUPERVISOR_FIELDS, settings)


# ---------------------------------------------------------------------- E2E Profile 1 (lrt_e2e.h)
def e2e_crc8(data: bytes, start: int = 0xFF, first_call: bool = True) -> int:
    """AUTOSAR Crc_CalculateCRC8 (SAE J1850) of data, chained from start unless first_call (lrt_e2e_crc8)."""
    return lib.lrt_e2e_crc8(bytes(data), len(data), start & 0xFF, 1 if first_call else 0)


def e2e_data_id_start(data_id: int) -> int:
    """The CRC register after a data ID's two bytes (lrt_e2e_data_id_start)."""
    return lib.lrt_e2e_data_id_start(data_id & 0xFFFF)  # both bytes of the ID (E2E_P01_DATAID_BOTH)


def e2e_epoch_start(start: int, epoch: int) -> int:
    """The register after a data ID's start and a lockstep tick's epoch (lrt_e2e_epoch_start)."""
    return lib.lrt_e2e_epoch_start(start & 0xFF, epoch & 0xFFFF)


def e2e_p01_crc(frame: bytes, start: int) -> int:
    """The Profile 1 CRC of a frame (its byte 0 excluded) from a start (lrt_e2e_p01_crc); a frame
    being built (a bytearray, a memoryview) is read as its bytes."""
    if type(frame) is not bytes:
        frame = bytes(frame)
    return lib.lrt_e2e_p01_crc(frame, len(frame), start)


class E2ECounterCheck:
    """One frame kind's alive-counter check (lrt_e2e_counter_check): accept() gives the core's
    verdict (lander_rt.protocol.rejection.Rejection's value)."""

    def __init__(self, max_delta: int):
        self._c = ffi.new("lrt_e2e_counter_check *")
        if not (isinstance(max_delta, int) and 1 <= max_delta < lib.LRT_E2E_COUNTER_MODULO) \
                or lib.lrt_e2e_counter_init(self._c, max_delta) != 0:
            raise ValueError(f"max_delta must be in [1, {lib.LRT_E2E_COUNTER_MODULO - 1}], got {max_delta}")
        self.accept_counter = functools.partial(lib.lrt_e2e_counter_accept, self._c)

    @property
    def max_delta(self) -> int:
        return self._c.max_delta

    @property
    def last(self) -> int | None:
        return None if self._c.last < 0 else self._c.last

    @property
    def lost(self) -> int:
        return self._c.lost

    @property
    def resyncs(self) -> int:
        return self._c.resyncs

    def reset(self) -> None:
        """Forget the last accepted counter (after a reset: the next frame is the reference)."""
        lib.lrt_e2e_counter_reset(self._c)


# ---------------------------------------------------------------------- frames (lrt_codec.h)
CODEC_OK, CODEC_CRC, CODEC_RANGE = lib.LRT_CODEC_OK, lib.LRT_CODEC_CRC, lib.LRT_CODEC_RANGE


class FrameCodec:
    """One DBC message's frames <-> physical values in the C core (lrt_codec_encode / _decode).

    ``signals``: (start bit, length, signed, scale, offset, minimum, maximum) of each signal after
    the E2E header, in the DBC's order. encode() gives (LRT_CODEC_OK, frame bytes) or
    (LRT_CODEC_RANGE, index of the first value outside its range); decode() gives (result, index or
    counter, values). The scratch buffers are per thread (a node and a plant may share a codec)."""

    def __init__(self, frame_id: int, length: int, signals: Sequence[tuple]):
        if not 2 <= length <= 8 or len(signals) > lib.LRT_CODEC_MAX_SIGNALS:
            raise ValueError(f"frame 0x{frame_id:X}: {length} bytes and {len(signals)} signals: the core codes "
                             f"2..8 bytes and at most {lib.LRT_CODEC_MAX_SIGNALS} signals")
        self._m = ffi.new("lrt_message *", {
            "frame_id": frame_id, "length": length, "n_signals": len(signals),
            "signal": [{"start": s[0], "length": s[1], "is_signed": int(bool(s[2])), "scale": s[3], "offset": s[4],
                        "minimum": s[5], "maximum": s[6]} for s in signals]})
        self.length, self.n = length, len(signals)
        self._local = threading.local()

    def _scratch(self):
        s = getattr(self._local, "s", None)
        if s is None:
            s = self._local.s = (ffi.new("double[]", max(self.n, 1)), ffi.new("uint8_t[8]"), ffi.new("int32_t[2]"))
        return s

    def encode(self, values: Sequence[float], counter: int, crc_start: int) -> tuple[int, bytes | int]:
        v, frame, out = self._scratch()
        v[0:self.n] = values
        result = lib.lrt_codec_encode(self._m, v, counter % 15, crc_start, frame, out)
        return (result, bytes(ffi.buffer(frame, self.length))) if result == lib.LRT_CODEC_OK else (result, out[0])

    def decode(self, data: bytes, crc_start: int) -> tuple[int, int, list[float]]:
        v, _, out = self._scratch()
        if type(data) is not bytes:
            data = bytes(data)
        result = lib.lrt_codec_decode(self._m, data, len(data), crc_start, v, out + 1, out)
        return result, (out[1] if result == lib.LRT_CODEC_OK else out[0]), v[0:self.n]
