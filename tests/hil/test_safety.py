"""The supervisor reacts alike in-process and over CAN; lockstep that no delay can change.

The lockstep simulation (``simulate``) runs the core's supervisor step in C exactly as the
controller node does over CAN, fed the same inputs: a scenario that drives the knee through its
limit latches FAULT JOINT_LIMIT at the same tick both ways, and so does a silent sensor
(FAULT STALE_INPUT). In lockstep a tick is closed by its frames (the tick key), never by a timeout, so
delaying frames by half a second changes nothing that is computed.
"""
from __future__ import annotations

import pathlib
import random
import time

import numpy as np
import pytest

from firmware_sim.leg.landing import COLUMNS
from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import simulate
from dbc_reference import dbc_quantized

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
PHYSICAL = [name for name, _ in COLUMNS if name not in ("status", "lifecycle", "fault")]


def first_fault(series) -> tuple[int, int]:
    """(tick, fault) of the first FAULT in a simulated series."""
    k = int(np.flatnonzero(series["lifecycle"] == 2)[0])
    return k, int(series["fault"][k])


def node_fault(node: dict) -> tuple[int, str]:
    faults = [(tick, fault) for tick, state, fault in node["transitions"] if state == "FAULT"]
    assert faults, node["transitions"]
    return faults[0]


def test_joint_limit_latches_at_the_same_tick_in_simulate_and_over_can(transport, tmp_path):
    sc = load_scenario(SCENARIOS / "joint_limit_fault.yaml")
    log, node = transport.run_lockstep_landing(sc, tmp_path)
    ref = simulate(dbc_quantized(sc)).series
    tick, fault = first_fault(ref)
    assert fault == 4 and node_fault(node) == (tick, "JOINT_LIMIT")
    # Beyond the limit by the margin for the 10-tick hold, then zero torque, both ways.
    margin = sc.lander.supervisor.joint_limit_margin_rad
    assert np.all(ref["q2_rad"][tick - 9:tick + 1] > sc.lander.joint_limits.knee_max_rad + margin)
    assert np.all(ref["tau_knee_nm"][tick:] == 0.0) and np.all(log[tick:, COLUMNS[12][1]] == 0.0)
    for name, col in COLUMNS:
        if name in PHYSICAL:
            np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)


def test_a_silent_sensor_latches_stale_input_at_the_same_tick_in_simulate_and_over_the_virtual_bus(tmp_path):
    from harness import VirtualTransport

    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(
        duration_s=0.3, sensors={"foot_force": {"silent_from_s": 0.1}})
    transport = VirtualTransport()
    try:
        log, node = transport.run_lockstep_landing(sc, tmp_path)
    finally:
        transport.close()
    ref = simulate(dbc_quantized(sc)).series
    budget = sc.lander.supervisor.stale_budget_ticks
    assert first_fault(ref) == (100 + budget, 1)  # the last valid sample at tick 99: 4 > 3 ticks old
    assert node_fault(node) == (100 + budget, "STALE_INPUT")
    assert node["rejected"] == {"FootForce:not_valid": 200}  # in lockstep the silent frames come with Valid = 0
    for name, col in COLUMNS:
        if name in PHYSICAL:
            np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)


class Delayed:
    """A plant transport that holds back some of its frames for a while, in wall-clock time only."""

    def __init__(self, io, delays: set[int], delay_s: float):
        self.io, self.delays, self.delay_s, self.sent = io, delays, delay_s, 0

    def send_on(self, bus, frame_id, data):
        if self.sent in self.delays:
            time.sleep(self.delay_s)
        self.sent += 1
        self.io.send_on(bus, frame_id, data)

    def recv_any(self, timeout):
        return self.io.recv_any(timeout)


def test_lockstep_delays_change_nothing_that_is_computed(tmp_path):
    """Half-second delays of the plant's frames in a lockstep run (ten times the former 50 ms wait
    for a frame set): the trajectory and the node's lifecycle are bit-identical to the undelayed run."""
    from harness import VirtualTransport

    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=0.1)
    runs, walls = [], []
    for delays in (set(), set(random.Random(7).sample(range(300), 4))):
        transport = VirtualTransport()
        t0 = time.perf_counter()
        try:
            runs.append(transport.run_lockstep_landing(sc, tmp_path, lambda io: Delayed(io, delays, 0.5)))
        finally:
            transport.close()
        walls.append(time.perf_counter() - t0)
    (log0, node0), (log1, node1) = runs
    np.testing.assert_array_equal(log0, log1)
    assert node0["transitions"] == node1["transitions"] and node0["ended_by"] == node1["ended_by"] == "end_of_run"
    assert walls[1] > walls[0] + 1.9  # the four delays did happen


@pytest.mark.parametrize("ticks_bad", [2, 3, 6])
def test_the_plant_holds_a_rejected_command_for_at_most_the_stale_budget(ticks_bad):
    """After valid commands, a run of rejected ones: the last valid torque is held for the stale
    budget (3 ticks), then zero torque; a valid command brings the torque back."""
    from firmware_sim.emulator.bus_plant import PlantEmulator
    from lander_rt.protocol.codec import default_protocol

    class Scripted:
        def __init__(self):
            self.sent = []

        def send(self, frame_id, data):
            self.sent.append(frame_id)

        def recv(self, timeout):
            return None

    p = default_protocol()
    cmd = p["TorqueCommand"]
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=1.0)
    plant = PlantEmulator(sc, Scripted(), p)
    from lander_rt.bus import Frame

    applied = []
    counter = 0
    for k in range(5 + ticks_bad + 2):
        good = k < 5 or k >= 5 + ticks_bad
        data = cmd.encode((100.0 + k, -50.0, 0, 0, 0, 0), counter)  # real time's rule (take_command)
        if good:
            counter += 1
        else:
            data = bytes((data[0] ^ 0x55,)) + data[1:]  # a broken CRC
        assert plant.take_command(Frame(cmd.frame_id, data, 0.0))
        plant.step()
        applied.append(plant.tau)
    budget = sc.lander.supervisor.stale_budget_ticks
    for k in range(5, 5 + ticks_bad):
        expected = applied[4] if k - 4 <= budget else (0.0, 0.0)
        assert applied[k] == expected, k
    assert applied[5 + ticks_bad][0] == pytest.approx(100.0 + 5 + ticks_bad, abs=0.002)
    assert plant.report.command_timeouts == (1 if ticks_bad > budget else 0)
    assert plant.report.rejected.by_frame() == {"TorqueCommand:crc": ticks_bad}


def test_a_plant_whose_state_diverges_ends_the_run_and_says_so(tmp_path):
    """Over the virtual bus on the stiffest ground: the plant ends its run with Diverged and
    EndOfRun, the node stops there; no traceback, no NaN on the bus."""
    import yaml

    from harness import VirtualTransport

    (tmp_path / "ground.yaml").write_text(yaml.safe_dump({
        "contact": {"stiffness_npm": 1e9, "damping_nspm": 1e8},
        "friction": {"coefficient": 0.5, "stiffness_npm": 1e9, "damping_nspm": 1e8}}))
    base = load_scenario(SCENARIOS / "short_drop_case_a.yaml")
    data = yaml.safe_load((SCENARIOS / "short_drop_case_a.yaml").read_text())
    data.update(lander=str(base.path.parent / data["lander"]), gains=str(base.path.parent / data["gains"]),
                ground=str(tmp_path / "ground.yaml"), duration_s=0.5)
    (tmp_path / "stiff.yaml").write_text(yaml.safe_dump(data))
    sc = load_scenario(tmp_path / "stiff.yaml")
    transport = VirtualTransport()
    try:
        log, node = transport.run_lockstep_landing(sc, tmp_path)
    finally:
        transport.close()
    assert node["ended_by"] == "end_of_run" and 20 < len(log) < 40
    assert np.all(np.isfinite(log))
    assert simulate(sc).summary["verdict"] == "diverged"
