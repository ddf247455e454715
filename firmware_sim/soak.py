"""The fault soak: node and plant in lockstep for a long run with faults drawn at random, and the
invariants checked at every tick.

Node and plant run as two threads on python-can's virtual bus, each behind a seeded
:class:`~firmware_sim.fault_injection.FaultInjectingBus`: the plant's state frames and the node's
commands suffer faults of every class lockstep allows (no frozen peer; nothing added after, or held back from, a tick's
last frame: on the commands, one per tick, no duplicate, babble or reorder; and command silences
within the stale budget, which the plant rides through). Faults are
isolated (``min_gap`` quiet frames after each), so every one is accounted for exactly. A ground
station resets and re-arms the node after every latched fault, so that most ticks are ACTIVE.

Checked, every tick (the plant's log) and at the end: no command is non-finite or beyond the
torque limits; every injected fault but delays is counted under its reason, exactly as the
injectors' logs say (delays are checked by bit-identity in tests/hil/test_faults.py); the node's
lifecycle makes only legal transitions; the log is complete. Reported: ticks, ticks ACTIVE,
faults injected and detected by class, ticks to the safe state (zero torque) after a silence
longer than the stale budget, p50/p99/max.

    .venv/bin/python tools/soak.py --ticks 1000000       # the full soak (docs/supervisor.md)
"""
from __future__ import annotations

import pathlib
import threading
import time
from collections import Counter

import numpy as np

from firmware_sim.emulator import PlantEmulator, PlantSettings
from firmware_sim.fault_injection import FaultClass, FaultInjectingBus, FaultPlan, expected_counts
from firmware_sim.landing import COLUMNS
from firmware_sim.scenario import load_scenario
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings, run_lockstep
from lander_rt.protocol.codec import STATE_FRAMES, default_protocol

LEGAL = {("INACTIVE", "ACTIVE"), ("ACTIVE", "FAULT"), ("INACTIVE", "FAULT"), ("FAULT", "INACTIVE"),
         ("ACTIVE", "INACTIVE")}
STATE_FAULTS = (FaultClass.DROP, FaultClass.DELAY, FaultClass.DUPLICATE, FaultClass.REORDER, FaultClass.FLIP1,
                FaultClass.FLIP2, FaultClass.WRONG_LENGTH, FaultClass.STUCK_COUNTER, FaultClass.BABBLE,
                FaultClass.SILENCE)
COMMAND_FAULTS = (FaultClass.DROP, FaultClass.DELAY, FaultClass.FLIP1, FaultClass.FLIP2, FaultClass.WRONG_LENGTH,
                  FaultClass.STUCK_COUNTER, FaultClass.SILENCE)
TAU = slice(dict(COLUMNS)["tau_hip_nm"], dict(COLUMNS)["tau_knee_nm"] + 1)


def soak(scenario: pathlib.Path, ticks: int, seed: int = 1, rate: float = 0.01, channel: str | None = None) -> dict:
    """Run the soak on a scenario (its lander at rest after the landing for the rest of the run);
    return its figures and the invariants' verdicts (``ok``)."""
    sc = load_scenario(scenario).with_overrides(duration_s=ticks * 1e-3)
    budget = sc.lander.supervisor.stale_budget_ticks
    p = default_protocol()
    channel = channel or f"soak-{seed}-{time.monotonic_ns()}"
    plant_plan = FaultPlan(targets=STATE_FRAMES, rate=rate, classes=STATE_FAULTS, delay_s=0.002,
                           silence_frames=(1, 2, budget, 40, 60), burst_last=("FootForce",), min_gap=90)
    node_plan = FaultPlan(targets=("TorqueCommand",), rate=rate / 3, classes=COMMAND_FAULTS, delay_s=0.002,
                          silence_frames=(1, 2, budget), burst_last=("TorqueCommand",), min_gap=30)
    plant_bus = FaultInjectingBus(canbus.open_bus("virtual", channel), p, plant_plan, seed=seed)
    node_bus = FaultInjectingBus(canbus.open_bus("virtual", channel), p, node_plan, seed=seed + 1)
    node = ControllerNode(Controller(sc.lander, sc.gains), p, NodeSettings(peer_limit_s=60.0), armed=True)
    plant = PlantEmulator(sc, canbus.frame_io(plant_bus), p, PlantSettings(peer_limit_s=60.0))
    ground = _Ground(node, plant, p)
    t0 = time.perf_counter()
    try:
        th = threading.Thread(target=run_lockstep, args=(node, canbus.frame_io(node_bus), plant.n_ticks + 1),
                              daemon=True)
        th.start()
        plant.run_lockstep(stop=ground.watch)
        th.join(60)
    finally:
        plant_bus.shutdown()
        node_bus.shutdown()
    wall = time.perf_counter() - t0
    return _figures(sc, node, plant, plant_bus.log, node_bus.log, ground.resets, budget, wall)


class _Ground:
    """The ground station: after a latched fault, a reset then an arm request (NodeCommand)."""

    def __init__(self, node: ControllerNode, plant: PlantEmulator, protocol):
        self.node, self.plant, self.codec = node, plant, protocol["NodeCommand"]
        self.resets = 0
        self._counter = 0
        self._seen = 1  # transitions looked at (the first is the start)

    def watch(self) -> bool:
        transitions = self.node.report.transitions
        while self._seen < len(transitions):
            state = transitions[self._seen][1]
            self._seen += 1
            if state == "FAULT":
                for request in (3, 1):  # reset, arm
                    self.plant.io.send(self.codec.frame_id, self.codec.encode((request,), self._counter))
                    self._counter += 1
                self.resets += 1
        return False


def _figures(sc, node, plant, plant_log, node_log, resets, budget, wall) -> dict:
    log = plant.log[: plant.report.ticks]
    tau = log[:, TAU]
    limit = max(sc.lander.torque_limits.hip_nm, sc.lander.torque_limits.knee_nm)
    transitions = node.report.transitions
    pairs = [(a[1], b[1]) for a, b in zip(transitions, transitions[1:])]
    active = 0
    for (tick, state, _), nxt in zip(transitions, transitions[1:] + [(node.report.ticks, None, None)]):
        if state == "ACTIVE":
            active += nxt[0] - tick
    node_counts, plant_counts = node.report.rejected.by_frame(), plant.report.rejected.by_frame()
    safe_plant = _ticks_to_safe_state(plant_log, log, budget)
    node_faults = [tick for tick, state, _ in transitions if state == "FAULT"]
    safe = [f - s for s, f in zip(_long_silences(plant_log, budget), node_faults)]
    events = [e for e in plant_log + node_log if e.length]  # a silence is one fault however long
    injected = Counter(e.fault.value for e in events)
    detected = Counter(e.fault.value for e in events if e.counted_as is not None and e.on_bus)
    invariants = {
        "commands_finite_and_limited": bool(np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limit)),
        "every_fault_counted_as_logged": node_counts == expected_counts(plant_log)
        and plant_counts == expected_counts(node_log),
        "legal_transitions_only": all(pair in LEGAL for pair in pairs),
        "log_complete": plant.report.ticks == plant.n_ticks == len(log)
        and bool(np.all(np.diff(log[:, 0]) > 0)),
        "half_the_ticks_active": active >= node.report.ticks / 2,
        # A silence: the inputs 4 ticks old, FAULT and a zero-torque command on the budget's tick; the
        # plant applies it then, or holds the previous command for up to the budget if that zero
        # command itself was corrupted on the way.
        "safe_state_within_the_budget": bool(safe) and len(safe) == len(node_faults) and max(safe) <= budget
        and max(safe_plant) <= 2 * budget,
    }
    return {
        "ticks": int(plant.report.ticks), "node_ticks": int(node.report.ticks), "ticks_active": int(active),
        "wall_s": wall, "resets": resets, "faults_injected": dict(sorted(injected.items())),
        "faults_detected": dict(sorted(detected.items())), "node_rejected": node_counts,
        "plant_rejected": plant_counts, "lost": {**node.report.lost, **plant.report.lost},
        "latched": dict(Counter(f for _, s, f in transitions if s == "FAULT")),
        "ticks_to_safe_state": _percentiles(safe),            # the node: FAULT, zero-torque command
        "ticks_to_zero_torque_at_the_plant": _percentiles(safe_plant),
        "invariants": invariants, "ok": all(invariants.values()),
    }


def _percentiles(ticks: list[int]) -> dict:
    if not ticks:
        return {"n": 0}
    return {"n": len(ticks), "p50": float(np.percentile(ticks, 50)), "p99": float(np.percentile(ticks, 99)),
            "max": int(max(ticks))}


def _long_silences(plant_log, budget) -> list[int]:
    """The start tick of each silence of the state frames longer than the budget (each latches a fault)."""
    return [e.index // len(STATE_FRAMES) for e in plant_log if e.fault == FaultClass.SILENCE and e.length > budget]


def _ticks_to_safe_state(plant_log, log, budget) -> list[int]:
    """For each silence of the state frames longer than the budget: the ticks from its start to
    the first tick the plant applied zero torque."""
    out = []
    for e in plant_log:
        start = e.index // len(STATE_FRAMES)
        if e.fault == FaultClass.SILENCE and e.length > budget and start > 0 and np.any(log[start - 1, TAU] != 0.0):
            zero = np.flatnonzero(np.all(log[start:start + e.length, TAU] == 0.0, axis=1))
            out.append(int(zero[0]) if zero.size else e.length)  # never zero: longer than the silence
    return out
