"""The ground side's one door to its C, and the true lander one tick at a time.

This is the only module that imports the compiled ``firmware_sim._plant`` (the plant, the
sensors, the lockstep loop and the tripod of ``firmware_sim/csrc/``, built with the core's
sources); the ground side's other wrappers of C structs (``sensors``, ``landing``, ``simulate``,
``tripod``) take
``ffi`` and ``lib`` from here, and everything else uses those wrappers.

:class:`Plant` is for callers that step the plant themselves (the plant-emulator process,
tests); whole scenarios run in C (``firmware_sim.leg.simulate``). State: q = [y_b, q1, q2]
(m, rad, rad), dq; x_b = 0; ground at y = 0.
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from firmware_sim import _plant
from lander_rt import config
from lander_rt.core import leg_struct_values
from lander_rt.loop import PERIOD_S

ffi = _plant.ffi
lib = _plant.lib

# Chosen by the convergence study (docs/convergence.md, tools/convergence_study.py).
DEFAULT_SUBSTEPS = 2

CONTACT_LAWS = {
    "kelvin_voigt": lib.LRT_CONTACT_KELVIN_VOIGT,
    "kelvin_voigt_clipped": lib.LRT_CONTACT_KELVIN_VOIGT_CLIPPED,
}


def plant_struct_values(leg: config.Leg, ground: config.GroundConfig, contact_law: str,
                        substeps: int = DEFAULT_SUBSTEPS, tick_s: float = PERIOD_S) -> dict:
    """An lrt_plant_params initializer for the true leg on the given ground."""
    return {
        "leg": leg_struct_values(leg),
        "contact_stiffness": ground.contact.stiffness_npm,
        "contact_damping": ground.contact.damping_nspm,
        "friction_coefficient": ground.friction.coefficient,
        "friction_stiffness": ground.friction.stiffness_npm,
        "friction_damping": ground.friction.damping_nspm,
        "contact_law": CONTACT_LAWS[contact_law],
        "tick_s": tick_s,
        "substeps": substeps,
    }


class ContactForce(NamedTuple):
    f_imp: float        # N, the normal force along +y
    f_f: float          # N, friction along +x
    penetration: float  # m, > 0 with the foot in the ground


class Plant:
    """The true lander, advanced one control tick at a time with the torques held."""

    def __init__(self, leg: config.Leg, ground: config.GroundConfig, contact_law: str = "kelvin_voigt",
                 substeps: int = DEFAULT_SUBSTEPS, tick_s: float = PERIOD_S):
        self._params = ffi.new("lrt_plant_params *", plant_struct_values(leg, ground, contact_law, substeps, tick_s))
        self._state = ffi.new("lrt_plant_state *")
        self._tau = ffi.new("double[2]")
        self._force = ffi.new("lrt_foot_force *")
        self._pen = ffi.new("double *")
        self._force_tick = -1
        self._truth = ffi.new("double[6]")
        self.tick_s = tick_s
        self.ticks = 0

    def reset(self, y_b: float, dy_b: float, q_joint: Sequence[float], dq_joint: Sequence[float] = (0.0, 0.0)) -> None:
        lib.lrt_plant_init(self._state, y_b, dy_b, ffi.new("double[2]", list(q_joint)))
        self._state.dq[1], self._state.dq[2] = dq_joint
        self.ticks = 0
        self._force_tick = -1

    def advance(self, tau_hip: float, tau_knee: float) -> None:
        """One tick (tick_s) with the joint torques (N m) held."""
        self._tau[0] = tau_hip
        self._tau[1] = tau_knee
        lib.lrt_plant_advance(self._params, self._state, self._tau)
        self.ticks += 1

    @property
    def time_s(self) -> float:
        return self.ticks * self.tick_s

    @property
    def q(self) -> np.ndarray:
        return np.array([self._state.q[0], self._state.q[1], self._state.q[2]])

    @property
    def dq(self) -> np.ndarray:
        return np.array([self._state.dq[0], self._state.dq[1], self._state.dq[2]])

    @property
    def in_contact(self) -> bool:
        """The foot was in the ground at the last substep boundary."""
        return bool(self._state.in_contact)

    @property
    def anchor_x(self) -> float:
        """m: the rest point of the friction spring while in contact."""
        return self._state.anchor_x

    def _contact(self):
        """The C force at this tick's state, computed once per tick (sensors and log both need it)."""
        if self._force_tick != self.ticks:
            lib.lrt_plant_contact_force(self._params, self._state, self._force, self._pen)
            self._force_tick = self.ticks
        return self._force

    def contact_force(self) -> ContactForce:
        f = self._contact()
        return ContactForce(f.f_imp, f.f_f, self._pen[0])

    def sensor_truth(self):
        """What the sensors sense at this tick: [q1, q2, dq1, dq2, f_imp, f_f] (a C double[6])."""
        f, st, t = self._contact(), self._state, self._truth
        t[0], t[1], t[2], t[3], t[4], t[5] = st.q[1], st.q[2], st.dq[1], st.dq[2], f.f_imp, f.f_f
        return t

    def log_row(self, tau_hip: float, tau_knee: float, row: np.ndarray) -> None:
        """Write this tick's log row (firmware_sim.leg.landing.COLUMNS) with the torques held over it;
        the plant does not see the controller's status and lifecycle (0, -1, -1)."""
        self._tau[0] = tau_hip
        self._tau[1] = tau_knee
        lib.lrt_sim_log_row(self._params, self._state, self._contact(), self._tau, 0, -1, -1, self.time_s,
                            ffi.cast("double *", ffi.from_buffer(row)))

    def state_valid(self) -> bool:
        """False once the state is non-finite or beyond the physical bounds of lrt_plant.h: diverged."""
        return bool(lib.lrt_plant_state_valid(self._state))

    def energy(self) -> float:
        """T + V (J), without the contact springs."""
        return lib.lrt_plant_energy(self._params, self._state)

    def com_velocity(self) -> float:
        """Vertical velocity of the whole system's centre of mass (m/s)."""
        return lib.lrt_plant_com_velocity(self._params, self._state)
