"""One build of the core: the flight module (lander_rt._core, the node's law) and the ground module
(firmware_sim._plant, whose lockstep loop runs the same law in C) compile the core's sources with the
same flags (lander_rt/_build_core.py COMPILE_ARGS), so that a landing flown in simulation and over CAN
computes the same doubles. Checked on 10^5 random inputs across the schema's ranges, guards and
saturations included: the two modules' lrt_impedance_torque agree to the bit."""
from __future__ import annotations

import importlib.util
import pathlib

import numpy as np

from firmware_sim.plant import ffi as ground_ffi, lib as ground_lib
from lander_rt.core import Controller

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _builders():
    def load(name, path):
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    return load("_core_builder", ROOT / "lander_rt" / "_build_core.py"), load("_plant_builder",
                                                                              ROOT / "firmware_sim" / "_build_plant.py")


def test_both_modules_compile_the_cores_sources_with_one_set_of_flags():
    core, plant = _builders()
    core_args = core.ffibuilder._assigned_source[3]["extra_compile_args"]
    plant_args = plant.ffibuilder._assigned_source[3]["extra_compile_args"]
    assert core_args == plant_args == list(core.COMPILE_ARGS)
    plant_sources = plant.ffibuilder._assigned_source[3]["sources"]
    assert [s for s in plant_sources if s.startswith("csrc/")] == [f"csrc/{n}" for n in core.SOURCES]
    makefile = (ROOT / "csrc" / "Makefile").read_text()
    for line in ("HOST_CFLAGS :=", "CROSS_CFLAGS :="):
        flags = next(l for l in makefile.splitlines() if l.startswith(line))
        assert all(flag in flags for flag in core.COMPILE_ARGS if flag != "-std=c99")  # (STRICT has -std=c99)


def test_the_node_and_the_lockstep_loop_compute_the_same_torques_to_the_bit(lander, case_a):
    controller = Controller(lander, case_a)
    ctl = ground_ffi.new("lrt_controller *")
    ground_ffi.buffer(ctl)[:] = controller.struct_bytes()
    state, force = ground_ffi.new("lrt_joint_state *"), ground_ffi.new("lrt_foot_force *")
    out = ground_ffi.new("lrt_impedance_output *")
    rng = np.random.default_rng(20261220)
    n = 100_000
    q = rng.uniform(-3.2, 3.2, (n, 2))
    q[: n // 10, 1] = rng.uniform(-1e-3, 1e-3, n // 10)            # near the knee's singularity guard
    dq = rng.uniform(-80.0, 80.0, (n, 2))
    f = rng.uniform(-8000.0, 8000.0, (n, 2))
    f[n // 10: n // 5] = 0.0                                         # in the air
    differ, statuses = 0, set()
    for k in range(n):
        a = controller.torque(q[k, 0], q[k, 1], dq[k, 0], dq[k, 1], f[k, 0], f[k, 1])
        state.q[0], state.q[1], state.dq[0], state.dq[1] = q[k, 0], q[k, 1], dq[k, 0], dq[k, 1]
        force.f_imp, force.f_f = f[k, 0], f[k, 1]
        status = ground_lib.lrt_impedance_torque(ctl, state, force, out)
        statuses.add(status)
        if (a.tau_hip, a.tau_knee, a.status) != (out.tau[0], out.tau[1], status) and not (
                np.isnan([a.tau_hip, a.tau_knee]).all() and np.isnan([out.tau[0], out.tau[1]]).all()):
            differ += 1
    assert differ == 0
    assert len(statuses) >= 3  # saturations and guards were reached, not only the plain law
