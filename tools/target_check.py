#!/usr/bin/env python3
"""The core on the emulated flight computer against the host, bit for bit (issue 24, the law first).

    .venv/bin/python tools/target_check.py [--random 100000] [--build DIR] [--json FILE]

Builds firmware/'s core_check image (make -C firmware: csrc/'s flight library, the flight build's
flags, an ARM MPS2 AN500 board: a Cortex-M7 with the double-precision FPU), writes the inputs, runs
the image under QEMU (``qemu-system-arm -M mps2-an500``, newlib's semihosting for the files) and
compares every output with the host's own lrt_impedance_torque (the flight module lander_rt._core):
tau, the demand before saturation, Eq. (13)'s accelerations, the status bits. Where they differ, the
host computes the law again on the target's sines and cosines (lrt_impedance_torque_at): that must
give the target's outputs to the bit, so that every difference left is newlib's libm against
glibc's, and none the arithmetic's. The inputs: states
recorded from a single-leg landing (Case A) and from each leg of a tilted tripod landing, and
random states across the DBC's ranges with the guards' edges (the knee near straight, in the air,
non-finite values, forces that saturate). Then the supervisor (lrt_supervisor_step) through 10^5
ticks of requests, stale and dead inputs, a silent peer, status bits and joints at their limits:
every tick's lifecycle, command and state compared byte for byte. Prints the counts and the largest differences in ulps;
exit status 0 when every difference is libm's, 1 otherwise, 2 when the target could not run (a
missing tool is named).
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import shutil
import struct
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
QEMU = "qemu-system-arm"
QEMU_TIMEOUT_S = 600
IN_MAGIC, OUT_MAGIC = b"LRTCHK1\n", b"LRTOUT1\n"
OUT_FIELDS = ("tau_hip", "tau_knee", "tau_demand_hip", "tau_demand_knee", "qdd_desired_hip", "qdd_desired_knee")
TRIG_FIELDS = ("s1", "c1", "s2", "c2", "s12", "c12")
RECORD = np.dtype([(f, "<f8") for f in OUT_FIELDS + TRIG_FIELDS] + [("status", "<u4"), ("systick", "<u4")])
# QEMU's MPS2 clocks SysTick at 25 MHz; under -icount shift=0 an instruction takes 1 ns: 40 per count.
INSTRUCTIONS_PER_COUNT = 40
# What the counts would take on a flight computer: the assumption, visible (an STM32F7-class M7).
ASSUMED_CLOCK_HZ, ASSUMED_CYCLES_PER_INSTRUCTION = 216e6, 1.0


class TargetUnavailable(RuntimeError):
    """The image could not be built or run here (a tool missing, QEMU failing)."""


def build(build_dir: pathlib.Path) -> pathlib.Path:
    for tool in ("make", "arm-none-eabi-gcc", QEMU):
        if shutil.which(tool) is None:
            raise TargetUnavailable(f"{tool} is not installed (tools/setup.sh --test installs it)")
    proc = subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), f"BUILD={build_dir}"], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise TargetUnavailable(f"make -C firmware failed:\n{proc.stdout}{proc.stderr}")
    return build_dir / "mps2_an500" / "core_check.elf"


def run_image(elf: pathlib.Path, *args: str, timeout_s: float = QEMU_TIMEOUT_S) -> subprocess.CompletedProcess:
    """The image on the emulated board, its argv the given args (semihosting), stdout and stderr the host's."""
    semihosting = ",".join(["enable=on", "target=native", f"arg={elf.name}", *(f"arg={a}" for a in args)])
    cmd = [QEMU, "-M", "mps2-an500", "-icount", "shift=0,sleep=off", "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", semihosting, "-kernel", str(elf)]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired as err:
        raise TargetUnavailable(f"QEMU did not finish within {timeout_s:.0f} s (a fault loops in lrt_target_fault)") \
            from err


# ---------------------------------------------------------------------- inputs
def recorded_states() -> dict[str, np.ndarray]:
    """(n, 6) q1, q2, dq1, dq2, f_imp, f_f of every tick of a Case A landing and of each leg of a
    10-degree tilted tripod landing, as the laws saw them (sensor-free: the true states)."""
    from firmware_sim.leg.scenario import load_scenario
    from firmware_sim.leg.simulate import simulate
    from firmware_sim.tripod.landing import simulate_tripod
    from firmware_sim.tripod.scenario import load_tripod_scenario

    scenarios = ROOT / "configs" / "scenarios"
    leg = simulate(load_scenario(scenarios / "short_drop_case_a.yaml")).series
    out = {"single leg, Case A short drop": np.column_stack(
        [leg[k] for k in ("q1_rad", "q2_rad", "dq1_radps", "dq2_radps", "f_normal_n", "f_friction_n")])}
    tripod = simulate_tripod(load_tripod_scenario(scenarios / "tripod_tilt10.yaml")).series
    out["tripod, 10 deg tilt, three legs"] = np.vstack([np.column_stack(
        [tripod[f"leg{i}_{k}"] for k in ("q1_rad", "q2_rad", "dq1_radps", "dq2_radps", "f_normal_n", "f_friction_n")])
        for i in range(3)])
    return out


def random_states(n: int, seed: int = 20261220) -> np.ndarray:
    """(n, 6) across the DBC's ranges (angles +-3.2 rad, rates +-80 rad/s, forces +-8000 N), a tenth
    each near the knee's singularity guard, in the air, saturating, and non-finite."""
    rng = np.random.default_rng(seed)
    x = np.column_stack([rng.uniform(-3.2, 3.2, (n, 2)), rng.uniform(-80.0, 80.0, (n, 2)),
                         rng.uniform(-8000.0, 8000.0, (n, 2))])
    tenth = n // 10
    x[:tenth, 1] = rng.uniform(-1e-3, 1e-3, tenth)                   # the knee near straight
    x[tenth:2 * tenth, 4:] = 0.0                                      # in the air
    x[2 * tenth:3 * tenth, 4] = rng.uniform(-1e6, 1e6, tenth)         # forces that saturate
    bad = np.array([math.nan, math.inf, -math.inf])
    rows = np.arange(3 * tenth, 3 * tenth + tenth // 10)
    x[rows, rng.integers(0, 6, rows.size)] = bad[rng.integers(0, 3, rows.size)]  # a non-finite input
    return x


# ---------------------------------------------------------------------- the comparison
def host_outputs(controller, x: np.ndarray, trig: np.ndarray | None = None) -> np.ndarray:
    """The host's law on every input (the flight module's lrt_impedance_torque), or, given ``trig``
    (another machine's sines and cosines of the same inputs), its lrt_impedance_torque_at on those."""
    from lander_rt.core import ffi, lib

    out = np.zeros(len(x), RECORD)
    state, force, result = ffi.new("lrt_joint_state *"), ffi.new("lrt_foot_force *"), ffi.new("lrt_impedance_output *")
    t, q = ffi.new("lrt_leg_trig *"), ffi.new("double[3]")
    for k, (q1, q2, dq1, dq2, f_imp, f_f) in enumerate(x.tolist()):
        state.q[0], state.q[1], state.dq[0], state.dq[1] = q1, q2, dq1, dq2
        force.f_imp, force.f_f = f_imp, f_f
        if trig is None:
            q[1], q[2] = q1, q2
            lib.lrt_leg_trig_eval(q, t)
        else:
            t.s1, t.c1, t.s2, t.c2, t.s12, t.c12 = (float(trig[f][k]) for f in TRIG_FIELDS)
        status = lib.lrt_impedance_torque_at(controller._c, t, state, force, result)
        out[k] = (result.tau[0], result.tau[1], result.tau_demand[0], result.tau_demand[1],
                  result.qdd_desired[0], result.qdd_desired[1], t.s1, t.c1, t.s2, t.c2, t.s12, t.c12, status, 0)
    return out


def run_check(elf: pathlib.Path, magic: bytes, controller, n: int, payload: bytes, workdir: pathlib.Path) -> bytes:
    """One of the image's checks: its input file (the magic, the controller's bytes, n, the payload)
    run on the target; what it wrote after its output header."""
    ctl = controller.struct_bytes()
    name = magic[:7].decode().lower()
    inputs, outputs = workdir / f"{name}.in", workdir / f"{name}.out"
    inputs.write_bytes(magic + struct.pack("<I", len(ctl)) + ctl + struct.pack("<I", n) + payload)
    proc = run_image(elf, str(inputs), str(outputs))
    if proc.returncode != 0:
        raise TargetUnavailable(f"the image exited {proc.returncode}: {proc.stderr.strip() or proc.stdout.strip()}")
    data = outputs.read_bytes()
    if data[:8] != OUT_MAGIC or struct.unpack("<I", data[8:12])[0] != n:
        raise TargetUnavailable(f"the image's output is not its answer to {inputs.name}")
    return data[12:]


def target_outputs(elf: pathlib.Path, controller, x: np.ndarray, workdir: pathlib.Path) -> tuple[np.ndarray, int]:
    """The target's outputs, and the deepest stack a call of the law took there (bytes, by painting)."""
    data = run_check(elf, IN_MAGIC, controller, len(x), np.ascontiguousarray(x, "<f8").tobytes(), workdir)
    records = np.frombuffer(data, RECORD, count=len(x))
    return records, struct.unpack("<I", data[RECORD.itemsize * len(x):RECORD.itemsize * len(x) + 4])[0]


# ---------------------------------------------------------------------- the supervisor
SUP_MAGIC = b"LRTSUP1\n"
RESTART, RESTART_ARMED = 8, 16   # request bits of this check's own: start the lifecycle again (armed)


def supervisor_sequences(controller, n: int, seed: int = 20261221) -> bytes:
    """n ticks of supervisor inputs as the core's structs' bytes (each an lrt_supervisor_input and
    the law's two torques): runs of a few hundred ticks, each started afresh (armed or not), with
    requests, stale and dead inputs, a silent peer, the law's status bits and joints near their limits."""
    from lander_rt.core import ffi

    rng = np.random.default_rng(seed)
    ctl = ffi.new("lrt_controller *")
    ffi.buffer(ctl)[:] = controller.struct_bytes()
    lo, hi = np.array([ctl.joint_min[0], ctl.joint_min[1]]), np.array([ctl.joint_max[0], ctl.joint_max[1]])
    record, tau = ffi.new("lrt_supervisor_input *"), ffi.new("double[2]")
    out = bytearray()
    ages = np.zeros(3, int)
    beyond = 0   # ticks left of a stretch held beyond the hip's upper limit (JOINT_LIMIT's hold)
    for k in range(n):
        ffi.buffer(record)[:] = bytes(ffi.sizeof(record[0]))
        start = k % 300 == 0
        record.requests = (RESTART | (RESTART_ARMED if rng.random() < 0.5 else 0)) if start else 0
        if rng.random() < 0.02:
            record.requests |= int(rng.choice([1, 2, 4, 1 | 4, 2 | 1]))
        record.law_evaluated = int(rng.random() < 0.97)
        record.status = int(rng.choice([0, 0, 0, 0, 0, 0, 1, 2, 4, 8, 3, 16])) if rng.random() < 0.2 else 0
        edge = rng.random() < 0.3
        for j in range(2):
            record.q[j] = float(rng.choice([lo[j], hi[j]]) + rng.normal(0.0, 0.05)) if edge else \
                float(rng.uniform(lo[j], hi[j]))
        beyond = beyond - 1 if beyond > 0 else (40 if rng.random() < 0.005 else 0)
        if beyond:
            record.q[0] = float(hi[0] + 0.3)
        for j in range(3):
            ages[j] = -1 if start and rng.random() < 0.3 else (ages[j] + 1 if rng.random() < 0.05 or ages[j] > 0
                                                              and rng.random() < 0.8 else 0)
            ages[j] = min(ages[j], 50)
            record.input_age[j] = int(ages[j])
        record.peer_alive = int(rng.random() < 0.995)
        tau[0], tau[1] = float(rng.uniform(-900.0, 900.0)), float(rng.uniform(-900.0, 900.0))
        out += bytes(ffi.buffer(record)) + bytes(ffi.buffer(tau))
    return bytes(out)


def supervisor_host(controller, cfg_bytes: bytes, sequence: bytes, n: int) -> bytes:
    from lander_rt.core import ffi, lib

    cfg, st = ffi.new("lrt_supervisor_config *"), ffi.new("lrt_supervisor_state *")
    ffi.buffer(cfg)[:] = cfg_bytes
    lib.lrt_supervisor_init(st, 0)
    record, tau_law, tau_out = ffi.new("lrt_supervisor_input *"), ffi.new("double[2]"), ffi.new("double[2]")
    size = ffi.sizeof("lrt_supervisor_input")
    out = bytearray()
    for k in range(n):
        chunk = sequence[k * (size + 16):(k + 1) * (size + 16)]
        ffi.buffer(record)[:] = chunk[:size]
        ffi.buffer(tau_law)[:] = chunk[size:]
        if record.requests & RESTART:
            ffi.buffer(st)[:] = bytes(ffi.sizeof(st[0]))
            lib.lrt_supervisor_init(st, int(bool(record.requests & RESTART_ARMED)))
        record.requests &= 7
        lifecycle = lib.lrt_supervisor_step(cfg, controller._c, st, record, tau_law, tau_out)
        out += struct.pack("<ii", lifecycle, 0) + bytes(ffi.buffer(tau_out)) + bytes(ffi.buffer(st))
    return bytes(out)


def supervisor_check(elf: pathlib.Path, controller, settings, n: int, workdir: pathlib.Path) -> dict:
    """The supervisor stepped through n ticks on the target and on the host: every tick's lifecycle,
    command and state compared byte for byte."""
    from lander_rt.core import ffi, supervisor_struct_values

    cfg = ffi.new("lrt_supervisor_config *", supervisor_struct_values(settings))
    cfg_bytes = bytes(ffi.buffer(cfg))
    sequence = supervisor_sequences(controller, n)
    target = run_check(elf, SUP_MAGIC, controller, n, cfg_bytes + sequence, workdir)
    host = supervisor_host(controller, cfg_bytes, sequence, n)
    step = len(host) // n
    differing = [k for k in range(n) if host[k * step:(k + 1) * step] != target[k * step:(k + 1) * step]]
    lifecycles = {struct.unpack("<i", host[k * step:k * step + 4])[0] for k in range(n)}
    faults = {struct.unpack("<i", host[k * step + 28:k * step + 32])[0] for k in range(n)}
    return {"ticks": n, "ticks_differing": len(differing), "first_differing": differing[:5],
            "lifecycles_seen": sorted(lifecycles), "faults_seen": sorted(faults)}


# ---------------------------------------------------------------------- the tripod's lifecycle
TRI_MAGIC = b"LRTTRI1\n"


def tripod_lifecycle_check(elf: pathlib.Path, lander, controller, n: int, workdir: pathlib.Path) -> dict:
    """The tripod's lifecycle (lrt_tripod_lifecycle_step) under both leg-fault policies, n ticks each,
    each leg's inputs as the supervisor's check draws them: byte for byte."""
    from lander_rt.core import ffi, lib, supervisor_struct_values

    leg_cfg = ffi.new("lrt_supervisor_config *", supervisor_struct_values(lander.supervisor))
    size = ffi.sizeof("lrt_supervisor_input")
    record, tau_law, tau_out = ffi.new("lrt_supervisor_input[3]"), ffi.new("double[6]"), ffi.new("double[6]")
    out = {"ticks": 0, "ticks_differing": 0, "lifecycles_seen": set(), "policies": []}
    for policy in (lib.LRT_LEG_FAULT_ISOLATE, lib.LRT_LEG_FAULT_ALL):
        cfg, st = ffi.new("lrt_tripod_lifecycle_config *"), ffi.new("lrt_tripod_lifecycle_state *")
        cfg.leg_fault_policy = policy
        sequence = supervisor_sequences(controller, 3 * n, seed=20261223 + policy)
        host = bytearray()
        lib.lrt_tripod_lifecycle_init(st, 0)
        for k in range(n):
            for i in range(3):
                chunk = sequence[(3 * k + i) * (size + 16):(3 * k + i + 1) * (size + 16)]
                ffi.buffer(record)[i * size:(i + 1) * size] = chunk[:size]
                ffi.buffer(tau_law)[16 * i:16 * (i + 1)] = chunk[size:]
            requests = record[0].requests
            if requests & RESTART:
                ffi.buffer(st)[:] = bytes(ffi.sizeof(st[0]))
                lib.lrt_tripod_lifecycle_init(st, int(bool(requests & RESTART_ARMED)))
            lifecycle = lib.lrt_tripod_lifecycle_step(cfg, leg_cfg, controller._c, st, record, requests & 7, tau_law,
                                                      tau_out)
            host += struct.pack("<ii", lifecycle, 0) + bytes(ffi.buffer(tau_out)) + bytes(ffi.buffer(st))
            out["lifecycles_seen"].add(lifecycle)
        target = run_check(elf, TRI_MAGIC, controller, n, bytes(ffi.buffer(cfg)) + bytes(ffi.buffer(leg_cfg))
                           + sequence, workdir)
        step = len(host) // n
        differing = sum(host[k * step:(k + 1) * step] != target[k * step:(k + 1) * step] for k in range(n))
        out["ticks"] += n
        out["ticks_differing"] += differing
        out["policies"].append({"policy": int(policy), "ticks": n, "ticks_differing": differing})
    out["lifecycles_seen"] = sorted(out["lifecycles_seen"])
    return out


# ---------------------------------------------------------------------- the gain schedule
SCH_MAGIC = b"LRTSCH1\n"


def schedule_check(elf: pathlib.Path, lander, controller, n: int, workdir: pathlib.Path,
                   seed: int = 20261222) -> dict:
    """configs/schedules/case_a_bands.yaml's selector and latch through n ticks on the target and on the
    host (flights and touchdowns, estimates fresh, stale, invalid, outside the table, non-finite), and
    the CRC-32s a flight build checks on board: byte for byte."""
    from lander_rt import c_headers
    from lander_rt.core import (GainScheduler, ffi, gains_crc32, lib, supervisor_struct_values,
                                tripod_lifecycle_struct_values)
    from lander_rt.schedule import load_schedule

    scheduler = GainScheduler(lander, load_schedule(ROOT / "configs" / "schedules" / "case_a_bands.yaml"))
    sched_bytes = scheduler.struct_bytes()
    rng = np.random.default_rng(seed)
    nav = ffi.new("lrt_nav_estimate *")
    records, host = bytearray(), bytearray()
    sched, st = ffi.new("lrt_gain_schedule *"), ffi.new("lrt_schedule_state *")
    ffi.buffer(sched)[:] = sched_bytes
    lib.lrt_schedule_init(sched, st)
    contact = False
    for k in range(n):
        if rng.random() < 0.01:
            contact = not contact   # touchdowns and liftoffs
        f = float(rng.uniform(200.0, 900.0) if contact else rng.uniform(-5.0, 5.0))
        if rng.random() < 0.002:
            f = float(rng.choice([math.nan, math.inf, -math.inf]))
        nav.valid, nav.fresh = int(rng.random() < 0.9), int(rng.random() < 0.1)
        nav.descent_velocity = float(rng.uniform(-3.0, 0.5)) if rng.random() < 0.99 else math.nan
        records += struct.pack("<d", f) + bytes(ffi.buffer(nav))
        band = lib.lrt_schedule_step(sched, st, f, nav)
        host += struct.pack("<ii", band, 0) + bytes(ffi.buffer(st))
    sup = ffi.new("lrt_supervisor_config *", supervisor_struct_values(lander.supervisor))
    life = ffi.new("lrt_tripod_lifecycle_config *", tripod_lifecycle_struct_values(lander.tripod_lifecycle))
    data = run_check(elf, SCH_MAGIC, controller, n, sched_bytes + bytes(ffi.buffer(sup)) + bytes(ffi.buffer(life))
                     + bytes(records), workdir)
    gains_crc, schedule_crc, controller_crc, supervisor_crc, lifecycle_crc = struct.unpack("<5I", data[:20])
    target = data[20:]
    step = len(host) // n
    differing = [k for k in range(n) if host[k * step:(k + 1) * step] != target[k * step:(k + 1) * step]]
    flags = set()
    for k in range(n):
        flags |= {b for b in range(5) if struct.unpack("<I", host[k * step + 28:k * step + 32])[0] >> b & 1}
    return {"ticks": n, "ticks_differing": len(differing), "first_differing": differing[:5],
            "bands_seen": sorted({struct.unpack("<i", host[k * step:k * step + 4])[0] for k in range(n)}),
            "flags_seen": sorted(flags),
            "gains_crc32": {"target": gains_crc, "host": gains_crc32(controller.gains)},
            "schedule_crc32": {"target": schedule_crc, "host": scheduler.crc32()},
            # export-lander's, computed by the host's Python (zlib), not its C
            "controller_crc32": {"target": controller_crc, "host": c_headers.controller_crc32(lander)},
            "supervisor_crc32": {"target": supervisor_crc, "host": c_headers.supervisor_crc32(lander)},
            "tripod_lifecycle_crc32": {"target": lifecycle_crc, "host": c_headers.tripod_lifecycle_crc32(lander)}}


# ---------------------------------------------------------------------- E2E Profile 1
E2E_MAGIC = b"LRTE2E1\n"
E2E_RECORD = np.dtype([("data_id", "<u2"), ("epoch", "<u2"), ("length", "u1"), ("restart", "u1"), ("max_delta", "u1"),
                       ("pad", "u1"), ("frame", "u1", 8), ("counter", "<i4")])
E2E_OUT = np.dtype([("crc", "u1"), ("pad", "u1", 3), ("verdict", "<i4"), ("last", "<i4"), ("lost", "<u4"),
                    ("resyncs", "<u4")])


def e2e_check(elf: pathlib.Path, controller, n: int, workdir: pathlib.Path, seed: int = 20261223) -> dict:
    """lrt_e2e's Profile 1 CRC and alive-counter check on n frames, on the target and on the host: the
    DBC's IDs and random ones, lockstep epochs, lengths 1 to 8, random bytes; counters mostly in
    sequence, with repeats, jumps, 15 and ints outside, the check restarted now and then with another
    max_delta: every CRC, verdict, reference and count compared."""
    from lander_rt.core import ffi, lib
    from lander_rt.protocol.codec import default_protocol

    rng = np.random.default_rng(seed)
    ids = sorted(default_protocol().by_id)
    x = np.zeros(n, E2E_RECORD)
    x["data_id"] = [int(rng.choice(ids)) if rng.random() < 0.8 else int(rng.integers(0, 1 << 16)) for _ in range(n)]
    x["epoch"] = rng.integers(0, 1 << 16, n)
    x["length"] = np.where(rng.random(n) < 0.8, 8, rng.integers(1, 9, n))
    x["restart"] = rng.random(n) < 0.01
    x["max_delta"] = rng.integers(1, 15, n)
    x["frame"] = rng.integers(0, 256, (n, 8))
    steps = rng.choice([1, 1, 1, 1, 0, 2, 5, 9], n)
    counter = np.cumsum(steps) % 15
    odd = rng.random(n)
    x["counter"] = np.where(odd < 0.97, counter, np.where(odd < 0.985, 15, rng.choice([-1, 16, 1 << 30], n)))
    data = run_check(elf, E2E_MAGIC, controller, n, x.tobytes(), workdir)
    target = np.frombuffer(data, E2E_OUT, count=n)
    host = np.zeros(n, E2E_OUT)
    check = ffi.new("lrt_e2e_counter_check *")
    lib.lrt_e2e_counter_init(check, 4)
    for k, r in enumerate(x):
        if r["restart"]:
            lib.lrt_e2e_counter_init(check, int(r["max_delta"]))
        frame = bytes(r["frame"])
        start = lib.lrt_e2e_epoch_start(lib.lrt_e2e_data_id_start(int(r["data_id"])), int(r["epoch"]))
        verdict = lib.lrt_e2e_counter_accept(check, int(r["counter"]))
        host[k] = (lib.lrt_e2e_p01_crc(frame, int(r["length"]), start), (0, 0, 0), verdict, check.last, check.lost,
                   check.resyncs)
    differing = sum(host[k].tobytes() != target[k].tobytes() for k in range(n))
    return {"frames": n, "frames_differing": differing,
            "verdicts_seen": sorted({int(v) for v in host["verdict"]}), "resyncs": int(host["resyncs"].max())}


# ---------------------------------------------------------------------- the frame codec
COD_MAGIC = b"LRTCOD1\n"
COD_RECORD = np.dtype([("message", "u1"), ("decode", "u1"), ("length", "u1"), ("pad", "u1"), ("counter", "<i4"),
                       ("start", "u1"), ("pad2", "u1", 3), ("frame", "u1", 8), ("values", "<f8", 8)])
COD_OUT = np.dtype([("result", "<i4"), ("word", "<i4"), ("frame", "u1", 8), ("values", "<f8", 8)])


def codec_check(elf: pathlib.Path, controller, n: int, workdir: pathlib.Path, seed: int = 20261224) -> dict:
    """lrt_codec on n records, every message of the DBC, on the target and on the host (the node's own
    codec, lander_rt.protocol.codec, which calls the same C): encodes of values inside the range, at
    its ends, on rounding ties, just outside and NaN; decodes of random frames, most with a valid CRC,
    some of another length. Every result, index, counter, frame byte and value bit compared."""
    from lander_rt.core import ffi, lib
    from lander_rt.protocol.codec import default_protocol

    codecs = list(default_protocol().messages.values())
    rng = np.random.default_rng(seed)
    x = np.zeros(n, COD_RECORD)
    for k in range(n):
        i = int(rng.integers(0, len(codecs)))
        m = codecs[i]
        x["message"][k], x["decode"][k], x["counter"][k] = i, int(rng.random() < 0.5), int(rng.integers(-20, 100))
        x["start"][k] = m._start(None if rng.random() < 0.5 else int(rng.integers(0, 1 << 16)))
        x["length"][k] = m.length if rng.random() < 0.95 else int(rng.integers(1, 9))
        frame = rng.integers(0, 256, 8).astype("u1")
        if rng.random() < 0.8:
            frame[0] = lib.lrt_e2e_p01_crc(bytes(frame[:m.length]), m.length, int(x["start"][k]))
        x["frame"][k] = frame
        for j, s in enumerate(m.signals):
            r = rng.random()
            v = float(rng.uniform(s.minimum, s.maximum)) if r < 0.6 else \
                float(rng.choice([s.minimum, s.maximum])) if r < 0.75 else \
                min(max((int(rng.integers(int(s.minimum / s.scale), int(s.maximum / s.scale))) + 0.5) * s.scale,
                        s.minimum), s.maximum) if r < 0.9 else \
                float(rng.choice([s.minimum - s.scale, s.maximum + s.scale])) if r < 0.97 else math.nan
            x["values"][k, j] = v
    table = b"".join(bytes(ffi.buffer(m._core._m)) for m in codecs)
    payload = struct.pack("<II", ffi.sizeof("lrt_message"), len(codecs)) + table + x.tobytes()
    target = np.frombuffer(run_check(elf, COD_MAGIC, controller, n, payload, workdir), COD_OUT, count=n)
    host = np.zeros(n, COD_OUT)
    values, decoded, frame, word = ffi.new("double[8]"), ffi.new("double[8]"), ffi.new("uint8_t[8]"), ffi.new("int32_t[2]")
    for k, r in enumerate(x):
        m = codecs[int(r["message"])]._core._m
        ffi.memmove(frame, bytes(8), 8)
        ffi.memmove(decoded, bytes(64), 64)
        if r["decode"]:
            result = lib.lrt_codec_decode(m, bytes(r["frame"]), int(r["length"]), int(r["start"]), decoded, word + 1, word)
            w = word[1] if result == lib.LRT_CODEC_OK else word[0]
        else:
            values[0:8] = [float(v) for v in r["values"]]
            result = lib.lrt_codec_encode(m, values, int(r["counter"]), int(r["start"]), frame, word)
            w = word[0]
        host[k] = (result, w, list(frame), list(decoded))
    differing = sum(host[k].tobytes() != target[k].tobytes() for k in range(n))
    return {"records": n, "records_differing": differing, "messages": len(codecs),
            "results_seen": sorted({int(v) for v in host["result"]})}


# ---------------------------------------------------------------------- the flight loop and its overruns
LOOP_MAGIC = b"LRTLOP1\n"
LOOP_RECORD = np.dtype([("tau_hip", "<f8"), ("tau_knee", "<f8"), ("lifecycle", "<i4"), ("status", "<u4"),
                        ("work", "<u4"), ("overrun", "<u4")])
TICK_COUNTS = 25_000        # 1 ms of QEMU's 25 MHz SysTick: the control period, as the image counts it


def loop_check(elf: pathlib.Path, controller, settings, x: np.ndarray, period: int, stalls: dict[int, int],
               workdir: pathlib.Path) -> dict:
    """The image's flight loop (core_check.c flight_loop) over the inputs x, one a tick of `period`
    SysTick counts, with `stalls` busy-loop iterations added to chosen ticks: each tick's overrun
    flag and work as the loop measured them, and its lifecycle and commands against the host's law
    and supervisor stepped alike (the commands differ by libm's differences only, as the law's)."""
    from lander_rt.core import ffi, lib, supervisor_struct_values

    cfg = ffi.new("lrt_supervisor_config *", supervisor_struct_values(settings))
    extra = np.zeros((len(x), 2), "<u4")
    for tick, iterations in stalls.items():
        extra[tick, 0] = iterations
    records = np.zeros(len(x), np.dtype([("x", "<f8", 6), ("stall", "<u4", 2)]))
    records["x"], records["stall"] = x, extra
    data = run_check(elf, LOOP_MAGIC, controller, len(x), bytes(ffi.buffer(cfg)) + struct.pack("<I", period)
                     + records.tobytes(), workdir)
    ticks = np.frombuffer(data, LOOP_RECORD, count=len(x))
    overruns, first, worst = struct.unpack("<III", data[LOOP_RECORD.itemsize * len(x):][:12])
    st = ffi.new("lrt_supervisor_state *")
    lib.lrt_supervisor_init(st, 1)
    state, force, result = ffi.new("lrt_joint_state *"), ffi.new("lrt_foot_force *"), ffi.new("lrt_impedance_output *")
    sin_, tau_out = ffi.new("lrt_supervisor_input *"), ffi.new("double[2]")
    lifecycles_differing, largest = 0, 0.0
    for k, (q1, q2, dq1, dq2, f_imp, f_f) in enumerate(x.tolist()):
        state.q[0], state.q[1], state.dq[0], state.dq[1] = q1, q2, dq1, dq2
        force.f_imp, force.f_f = f_imp, f_f
        lib.lrt_impedance_torque(controller._c, state, force, result)
        ffi.buffer(sin_)[:] = bytes(ffi.sizeof(sin_[0]))
        sin_.q[0], sin_.q[1], sin_.status, sin_.law_evaluated, sin_.peer_alive = q1, q2, result.status, 1, 1
        sin_.requests = 1 if k == 0 else 0
        lifecycle = lib.lrt_supervisor_step(cfg, controller._c, st, sin_, result.tau, tau_out)
        lifecycles_differing += int(lifecycle != ticks["lifecycle"][k] or result.status != ticks["status"][k])
        largest = max(largest, abs(tau_out[0] - ticks["tau_hip"][k]), abs(tau_out[1] - ticks["tau_knee"][k]))
    unstalled = np.ones(len(x), bool)
    unstalled[list(stalls)] = False
    return {"ticks": len(x), "period_counts": period, "period_instructions": period * INSTRUCTIONS_PER_COUNT,
            "overruns": overruns, "first_overrun": first if overruns else None,
            "overrun_ticks": [int(k) for k in np.flatnonzero(ticks["overrun"])],
            "worst_work_counts": worst, "median_work_counts": float(np.median(ticks["work"][unstalled])),
            "max_unstalled_work_counts": int(ticks["work"][unstalled].max()),
            "lifecycles_seen": sorted({int(v) for v in ticks["lifecycle"]}),
            "lifecycle_or_status_differing": lifecycles_differing, "largest_command_difference_nm": largest}


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| in units in the last place of the doubles' ordering (0 where both are NaN)."""
    def ordered(v):  # the doubles' bit patterns as integers in their numeric order (exact: Python ints)
        i = np.ascontiguousarray(v, np.float64).view(np.int64).astype(object)
        return np.where(i < 0, -(2**63) - i, i)
    both_nan = np.isnan(a) & np.isnan(b)
    d = np.abs(ordered(a) - ordered(b)).astype(np.float64)
    return np.where(both_nan, 0.0, d)


def compare(host: np.ndarray, target: np.ndarray, attributed: np.ndarray) -> dict:
    """The host's and the target's outputs; ``attributed``: the host's law on the target's sines and
    cosines, which must be the target's to the bit (else a difference is not libm's)."""
    def differing(a, b, fields):
        mask, worst = np.zeros(len(a), bool), {}
        for f in fields:
            u = ulps(a[f], b[f])
            mask |= u > 0
            worst[f] = float(u.max()) if len(u) else 0.0
        return mask, worst

    outputs, worst = differing(host, target, OUT_FIELDS)
    largest = {f: float(np.nanmax(np.abs(host[f] - target[f]), initial=0.0)) for f in OUT_FIELDS}
    trig, trig_worst = differing(host, target, TRIG_FIELDS)
    left, _ = differing(attributed, target, OUT_FIELDS)
    left |= attributed["status"] != target["status"]
    status = host["status"] != target["status"]
    instructions = target["systick"].astype(np.float64) * INSTRUCTIONS_PER_COUNT
    return {"inputs": len(host), "instructions_per_call": {"median": float(np.median(instructions)),
                                                           "max": float(instructions.max())},
            "outputs_differing": int(outputs.sum()), "status_differing": int(status.sum()),
            "largest_ulps": worst, "largest_differences": largest, "libm_differing": int(trig.sum()), "libm_largest_ulps": trig_worst,
            "differing_without_a_libm_difference": int((outputs & ~trig).sum()),
            "left_with_the_targets_libm": int(left.sum()),
            "statuses_seen": sorted({int(s) for s in host["status"]})}


MAX_COUNT = 10**6  # the files the target reads and writes stay under 100 MB


def _count(least: int, most: int = MAX_COUNT):
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if not least <= n <= most:
            raise argparse.ArgumentTypeError(f"{n} is outside [{least}, {most}]")
        return n
    return parse


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random", type=_count(100), default=100_000, help="random states (default 100000)")
    ap.add_argument("--supervisor-ticks", type=_count(10), default=100_000,
                    help="ticks of the supervisor, the schedule and the tripod's lifecycle (default 100000)")
    ap.add_argument("--loop-ticks", type=_count(100, 60_000), default=2000,
                    help="ticks of the flight loop, 1 ms each (default 2000; at most the Case A drop's 60000)")
    ap.add_argument("--build", type=pathlib.Path, default=None, help="build folder (default: a temporary one)")
    ap.add_argument("--json", type=pathlib.Path, default=None, help="write the figures here too")
    args = ap.parse_args(argv)
    from lander_rt import config
    from lander_rt.core import Controller
    from lander_rt.errors import CommandError
    from lander_rt.outputs import check_output_file, write_atomically

    try:
        if args.json is not None:
            check_output_file(args.json, "--json")
        if args.build is not None and args.build.exists() and not args.build.is_dir():
            raise CommandError(f"--build {args.build}: not a folder")
    except CommandError as err:
        print(f"target_check: {err}", file=sys.stderr)
        return 2

    lander = config.load_lander(ROOT / "configs" / "lander.yaml")
    controller = Controller(lander, config.load_gains(ROOT / "configs" / "gains" / "case_a.yaml"))
    sets = {**recorded_states(), "random, across the ranges and guards": random_states(args.random)}
    with tempfile.TemporaryDirectory() as tmp:
        build_dir = args.build.resolve() if args.build else pathlib.Path(tmp) / "build"
        try:
            elf = build(build_dir)
            report = {}
            for name, x in sets.items():
                target, stack_bytes = target_outputs(elf, controller, x, pathlib.Path(tmp))
                report[name] = compare(host_outputs(controller, x), target, host_outputs(controller, x, target))
                report[name]["stack_bytes_painted"] = stack_bytes
            supervisor = supervisor_check(elf, controller, lander.supervisor, args.supervisor_ticks, pathlib.Path(tmp))
            schedule = schedule_check(elf, lander, controller, args.supervisor_ticks, pathlib.Path(tmp))
            tripod = tripod_lifecycle_check(elf, lander, controller, args.supervisor_ticks // 2, pathlib.Path(tmp))
            e2e = e2e_check(elf, controller, args.supervisor_ticks, pathlib.Path(tmp))
            codec = codec_check(elf, controller, args.supervisor_ticks, pathlib.Path(tmp))
            drop = sets["single leg, Case A short drop"][:args.loop_ticks]
            loop = loop_check(elf, controller, lander.supervisor, drop, TICK_COUNTS, {}, pathlib.Path(tmp))
            # 0.1 ms ticks (100 000 instructions), a stall on every 37th: 30 000 iterations of the busy loop
            # (5 instructions each: 150 000, beyond the period and within two) or 10 000 (50 000: within it).
            short = sets["single leg, Case A short drop"][:1000]
            planted = {k: (30_000 if (k // 37) % 2 else 10_000) for k in range(37, len(short), 37)}
            overrun = loop_check(elf, controller, lander.supervisor, short, TICK_COUNTS // 10, planted, pathlib.Path(tmp))
            overrun["planted_beyond_the_period"] = sorted(k for k, v in planted.items() if v == 30_000)
            overrun["planted_within_the_period"] = sorted(k for k, v in planted.items() if v == 10_000)
        except TargetUnavailable as err:
            print(f"target_check: the target could not run: {err}", file=sys.stderr)
            return 2
    total = sum(r["inputs"] for r in report.values())
    unexplained = sum(r["left_with_the_targets_libm"] for r in report.values())
    for name, r in report.items():
        print(f"{name}: {r['inputs']} inputs; {r['outputs_differing']} differ from the host "
              f"(largest {max(r['largest_ulps'].values()):g} ulp; {max(r['largest_differences'][f] for f in OUT_FIELDS[:4]):.2g} "
              f"N m in a torque), {r['status_differing']} in their status; "
              f"newlib's sin/cos differ from glibc's on {r['libm_differing']} (largest "
              f"{max(r['libm_largest_ulps'].values()):g} ulp); with the target's sin/cos the host gives the target's "
              f"outputs on all but {r['left_with_the_targets_libm']}; statuses seen {r['statuses_seen']}")
    print(f"the law on the Cortex-M7 (QEMU mps2-an500) against the host: {total} inputs, "
          + ("every difference is libm's" if unexplained == 0 else f"{unexplained} differ beyond libm"))
    for name, r in report.items():
        i = r["instructions_per_call"]
        print(f"  {name}: {i['median']:.0f} instructions per call of the law (median; at most {i['max']:.0f}), "
              f"{i['median'] * ASSUMED_CYCLES_PER_INSTRUCTION / ASSUMED_CLOCK_HZ * 1e6:.1f} us at "
              f"{ASSUMED_CLOCK_HZ / 1e6:.0f} MHz and {ASSUMED_CYCLES_PER_INSTRUCTION:g} cycle per instruction "
              f"(+-{INSTRUCTIONS_PER_COUNT} instructions: one SysTick count); the deepest stack of a call "
              f"{r['stack_bytes_painted']} bytes (painted, over its first 2000 calls)")
    print(f"the supervisor: {supervisor['ticks']} ticks, {supervisor['ticks_differing']} differ in a byte of the "
          f"lifecycle, the command or the state; lifecycles seen {supervisor['lifecycles_seen']}, faults "
          f"{supervisor['faults_seen']}")
    crc_names = ("gains_crc32", "schedule_crc32", "controller_crc32", "supervisor_crc32", "tripod_lifecycle_crc32")
    crcs_agree = all(schedule[k]["target"] == schedule[k]["host"] for k in crc_names)
    print(f"the gain schedule: {schedule['ticks']} ticks, {schedule['ticks_differing']} differ in a byte of the band "
          f"or the state; bands seen {schedule['bands_seen']}, flags {schedule['flags_seen']}; the gains' and the "
          f"schedule's, the controller's, the supervisor's and the tripod lifecycle's CRC-32 on board "
          + ("equal the host's" if crcs_agree else "DIFFER from the host's")
          + " (" + ", ".join(f"0x{schedule[k]['target']:08X}" for k in crc_names) + ")")
    print(f"the tripod's lifecycle: {tripod['ticks']} ticks under both leg-fault policies, "
          f"{tripod['ticks_differing']} differ in a byte of the lifecycle, the commands or the state; "
          f"lifecycles seen {tripod['lifecycles_seen']}")
    print(f"E2E Profile 1: {e2e['frames']} frames, {e2e['frames_differing']} differ in the CRC, the counter's "
          f"verdict, its reference or its counts; verdicts seen {e2e['verdicts_seen']}")
    print(f"the frame codec: {codec['records']} encodes and decodes over the DBC's {codec['messages']} messages, "
          f"{codec['records_differing']} differ in the result, the index or counter, a frame byte or a value's bits; "
          f"results seen {codec['results_seen']}")
    work = loop["max_unstalled_work_counts"] * INSTRUCTIONS_PER_COUNT
    print(f"the flight loop: {loop['ticks']} ticks of {loop['period_instructions']} instructions (1 ms of SysTick), "
          f"the law and the supervisor each tick: {loop['overruns']} overruns; a tick's work at most "
          f"{loop['max_unstalled_work_counts']} counts ({work} instructions, {work / loop['period_instructions']:.2%} of "
          f"the tick); {loop['lifecycle_or_status_differing']} ticks differ from the host in lifecycle or status, "
          f"commands within {loop['largest_command_difference_nm']:.2g} N m (libm's); lifecycles {loop['lifecycles_seen']}")
    caught = overrun["overrun_ticks"] == overrun["planted_beyond_the_period"]
    print(f"  overruns planted in {overrun['ticks']} ticks of {overrun['period_instructions']} instructions: "
          f"{len(overrun['planted_beyond_the_period'])} ticks stalled beyond their period, "
          f"{len(overrun['planted_within_the_period'])} stalled within it; the loop reported {overrun['overruns']} "
          f"overruns, " + ("exactly the ticks stalled beyond" if caught else f"at ticks {overrun['overrun_ticks'][:10]}")
          + f" (first {overrun['first_overrun']})")
    loop_ok = loop["overruns"] == 0 and loop["lifecycle_or_status_differing"] == 0 and caught \
        and overrun["lifecycle_or_status_differing"] == 0
    if args.json:
        write_atomically(args.json, json.dumps({"law": report, "supervisor": supervisor, "schedule": schedule,
                                                "tripod_lifecycle": tripod, "e2e": e2e, "codec": codec, "flight_loop": loop,
                                                "planted_overruns": overrun}, indent=2) + "\n")
    return 0 if unexplained == 0 and supervisor["ticks_differing"] == 0 and schedule["ticks_differing"] == 0 \
        and tripod["ticks_differing"] == 0 and crcs_agree and loop_ok and e2e["frames_differing"] == 0 \
        and codec["records_differing"] == 0 else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:  # Ctrl-C: QEMU is stopped with it, the temporary files go
        print("target_check: interrupted", file=sys.stderr)
        sys.exit(130)
