"""Every fault class of the injector, each with what must happen, on the virtual bus; one smoke
test on udp_multicast here and one on vcan0 in the VM.

Lockstep (node and plant as threads, the injector between the plant and the bus, or between the
node and the bus): every fault is counted under its reason, exactly as the injector's log says
(``expected_counts``), and the frames lost in sequence per kind; the node holds the last valid input
for at most the stale budget (3 ticks), so a short fault leaves it ACTIVE and a longer silence
latches FAULT STALE_INPUT on the budget's tick, with zero torque from then on; the plant holds the
last valid command for the budget, then zero torque. Delays and the reorder of two frames of
different kinds change nothing (bit-identical). Nothing is added after, or held back from, a
tick's last frame in lockstep (FaultPlan.burst_last). Real time: a withheld frame is only lost in
sequence, a silence past the budget latches STALE_INPUT, a frozen plant PEER_TIMEOUT.
"""
from __future__ import annotations

import itertools
import pathlib
import threading

import numpy as np
import pytest

from firmware_sim.emulator import PlantEmulator, PlantSettings
from firmware_sim.fault_injection import FaultClass, FaultInjectingBus, FaultPlan, expected_counts
from firmware_sim.scenario import load_scenario
from harness import PEER_LIMIT_S, WAIT_S, run_realtime_pair
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings, run_lockstep
from lander_rt.protocol.codec import STATE_FRAMES, default_protocol

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
_channels = itertools.count()
TICK = 100                  # the faults hit this tick's frames
BUDGET = 3                  # the lander's supervisor.stale_budget_ticks
HIP, KNEE = 3 * TICK, 3 * TICK + 1  # their indices among the plant's state frames (FootForce last)


def scenario(duration_s: float = 0.3):
    return load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=duration_s)


def lockstep(sc, plant_plan: FaultPlan | None = None, node_plan: FaultPlan | None = None, interface="virtual",
             channel=None):
    """A lockstep run, node and plant as threads; the injectors wrap the plant's or the node's bus."""
    channel = channel or f"faults-{next(_channels)}"
    p = default_protocol()
    plant_bus, node_bus = canbus.open_bus(interface, channel), canbus.open_bus(interface, channel)
    injectors = {}
    if plant_plan is not None:
        plant_bus = injectors["plant"] = FaultInjectingBus(plant_bus, p, plant_plan, seed=1)
    if node_plan is not None:
        node_bus = injectors["node"] = FaultInjectingBus(node_bus, p, node_plan, seed=2)
    try:
        node = ControllerNode(Controller(sc.lander, sc.gains), p, NodeSettings(peer_limit_s=PEER_LIMIT_S), armed=True)
        plant = PlantEmulator(sc, canbus.frame_io(plant_bus), p, PlantSettings(peer_limit_s=PEER_LIMIT_S))
        th = threading.Thread(target=run_lockstep, args=(node, canbus.frame_io(node_bus), plant.n_ticks + 1), daemon=True)
        th.start()
        plant.run_lockstep()
        th.join(WAIT_S)
        assert not th.is_alive()
    finally:
        plant_bus.shutdown()
        node_bus.shutdown()
    return node, plant, injectors


def states(plan_schedule: dict[int, FaultClass], **kw) -> FaultPlan:
    return FaultPlan(targets=STATE_FRAMES, schedule=plan_schedule, burst_last=("FootForce",), **kw)


@pytest.fixture(scope="module")
def clean():
    node, plant, _ = lockstep(scenario())
    assert node.report.rejected.total == 0 and node.report.transitions[-1][1] == "ACTIVE"
    return node, plant


@pytest.mark.parametrize("fault, lost", [(FaultClass.DROP, 1), (FaultClass.FLIP1, 1), (FaultClass.FLIP2, 1),
                                         (FaultClass.WRONG_LENGTH, 1), (FaultClass.STUCK_COUNTER, 1),
                                         (FaultClass.DUPLICATE, 0), (FaultClass.BABBLE, 0)])
def test_a_corrupt_or_extra_state_frame_is_counted_and_the_node_rides_through(fault, lost):
    node, plant, inj = lockstep(scenario(), states({KNEE: fault}))
    log = inj["plant"].log
    assert [(e.index, e.fault) for e in log] == [(KNEE, fault)]
    assert node.report.rejected.by_frame() == expected_counts(log)
    assert node.report.rejected.total == (10 if fault == FaultClass.BABBLE else 1)
    assert node.report.lost == ({"KneeState": lost} if lost else {})
    assert [t[1:] for t in node.report.transitions] == [("INACTIVE", "NONE"), ("ACTIVE", "NONE")]
    assert np.all(np.isfinite(plant.log[:, 11:13]))


@pytest.mark.parametrize("fault", [FaultClass.DELAY, FaultClass.REORDER])
def test_a_delay_or_a_reorder_of_two_kinds_changes_nothing(clean, fault):
    index = HIP  # a reorder swaps HipState with the KneeState after it
    node, plant, inj = lockstep(scenario(), states({index: fault}, delay_s=0.5))
    assert [(e.index, e.fault) for e in inj["plant"].log] == [(index, fault)]
    assert node.report.rejected.total == 0 and node.report.lost == {}
    np.testing.assert_array_equal(plant.log, clean[1].log)
    assert node.report.transitions == clean[0].report.transitions


def test_a_slow_first_command_changes_nothing(clean):
    """The plant publishes its first tick once, when the node says it is here; a node whose first
    command is slow gets no second copy of that tick to take for a new one."""
    node, plant, inj = lockstep(scenario(), node_plan=commands({0: FaultClass.DELAY}, delay_s=0.8))
    assert [e.fault for e in inj["node"].log] == [FaultClass.DELAY]
    assert node.report.rejected.total == 0
    np.testing.assert_array_equal(plant.log, clean[1].log)
    assert node.report.ticks == clean[0].report.ticks


@pytest.mark.parametrize("ticks", [2, 3, 5])
def test_a_silent_plant_is_held_for_the_stale_budget_then_faults(ticks):
    node, plant, inj = lockstep(scenario(), states({HIP: FaultClass.SILENCE}, silence_frames=ticks))
    log = inj["plant"].log
    rejected = node.report.rejected.by_frame()
    assert len(log) == 3 * ticks
    assert {k: n for k, n in rejected.items() if k.endswith(":crc")} == expected_counts(log)
    faults = [t for t in node.report.transitions if t[1] == "FAULT"]
    if ticks <= BUDGET:
        assert faults == [] and node.report.lost == {name: ticks for name in STATE_FRAMES}
        assert rejected == expected_counts(log)
    else:  # silent from TICK: 4 ticks old at TICK + 3, FAULT then, and zero torque from there on
        assert faults == [(TICK + BUDGET, "FAULT", "STALE_INPUT")]
        assert np.all(plant.log[TICK + BUDGET + 1:, 11:13] == 0.0)
        # After a gap beyond the counter budget the valid frames are out of sequence until the
        # counter comes round again (the fault stays latched until a reset restarts the inputs).
        assert {k.split(":")[1] for k in rejected} == {"crc", "sequence", "repeated"}


def commands(schedule: dict[int, FaultClass], **kw) -> FaultPlan:
    return FaultPlan(targets=("TorqueCommand",), schedule=schedule, burst_last=("TorqueCommand",), **kw)


@pytest.mark.parametrize("fault", [FaultClass.DROP, FaultClass.FLIP1, FaultClass.WRONG_LENGTH,
                                   FaultClass.STUCK_COUNTER])
def test_a_corrupt_command_is_counted_and_the_plant_holds_the_last_valid_one(clean, fault):
    node, plant, inj = lockstep(scenario(), node_plan=commands({TICK: fault}))
    assert plant.report.rejected.by_frame() == expected_counts(inj["node"].log) and plant.report.rejected.total == 1
    assert plant.report.command_timeouts == 0
    # The rejected tick applied the previous tick's command.
    np.testing.assert_array_equal(plant.log[TICK, 11:13], plant.log[TICK - 1, 11:13])
    np.testing.assert_array_equal(plant.log[:TICK, :], clean[1].log[:TICK, :])


def test_commands_silent_past_the_budget_drive_the_plant_to_zero_torque():
    node, plant, inj = lockstep(scenario(), node_plan=commands({TICK: FaultClass.SILENCE}, silence_frames=6))
    rejected = plant.report.rejected.by_frame()
    assert rejected["TorqueCommand:crc"] == 6 == expected_counts(inj["node"].log)["TorqueCommand:crc"]
    held = plant.log[TICK - 1, 11:13]
    for k in range(TICK, TICK + BUDGET):
        np.testing.assert_array_equal(plant.log[k, 11:13], held)
    assert np.all(plant.log[TICK + BUDGET:TICK + 6, 11:13] == 0.0) and plant.report.command_timeouts == 1
    # Past a gap beyond the counter budget the commands are out of sequence until the counter
    # comes round (at most 15 frames), zero torque meanwhile; then valid commands again.
    out_of_sequence = rejected.get("TorqueCommand:sequence", 0) + rejected.get("TorqueCommand:repeated", 0)
    assert 0 < out_of_sequence < 15
    assert np.all(plant.log[TICK + 6:TICK + 6 + out_of_sequence, 11:13] == 0.0)
    assert np.all(plant.log[TICK + 6 + out_of_sequence, 11:13] != 0.0)


def realtime(sc, plant_plan: FaultPlan, settings: NodeSettings):
    return run_realtime_pair(sc, settings, lambda bus: FaultInjectingBus(bus, default_protocol(), plant_plan, seed=3,
                                                                         lockstep=False))


@pytest.mark.realtime
def test_real_time_withheld_silent_and_frozen_plants():
    """Real time (the only mode where frames are truly withheld): a dropped frame is lost in
    sequence, not rejected; 50 ms of silence latches STALE_INPUT; a frozen plant PEER_TIMEOUT."""
    relaxed = NodeSettings(stale_budget_ticks=10, watchdog_s=0.5)  # two 1 kHz loops share this interpreter
    node, _, inj = realtime(scenario(1.0), states({600: FaultClass.DROP}), relaxed)
    # Index 600 is tick 200's HipState. The plant's alive counter counts ticks, so a tick it
    # caught up on a loaded machine is lost in sequence in all three kinds: HipState loses one more.
    assert [(e.frame, e.fault) for e in inj.log] == [("HipState", FaultClass.DROP)]
    lost = node.report.lost
    assert lost.get("HipState", 0) == lost.get("KneeState", 0) + 1, lost
    assert node.report.rejected.by_reason().get("crc", 0) == 0
    node, _, _ = realtime(scenario(1.0), states({600: FaultClass.SILENCE}, silence_frames=50), relaxed)
    assert ("FAULT", "STALE_INPUT") in [t[1:] for t in node.report.transitions]
    # Frozen: the inputs go stale after the budget; with a budget longer than the watchdog, the
    # watchdog speaks first.
    node, _, _ = realtime(scenario(1.0), states({600: FaultClass.FROZEN}), relaxed)
    assert node.report.transitions[-1][1:] == ("FAULT", "STALE_INPUT")
    node, _, _ = realtime(scenario(1.0), states({600: FaultClass.FROZEN}),
                          NodeSettings(stale_budget_ticks=13, watchdog_s=0.005))
    assert node.report.transitions[-1][1:] == ("FAULT", "PEER_TIMEOUT")


def test_smoke_on_udp_multicast():
    """The injector on python-can's udp_multicast (two buses of one process on loopback)."""
    plan = states({HIP: FaultClass.FLIP2, KNEE + 30: FaultClass.DUPLICATE, HIP + 60: FaultClass.BABBLE})
    node, plant, inj = lockstep(scenario(0.2), plan, interface="udp_multicast", channel="239.74.163.9")
    assert node.report.rejected.by_frame() == expected_counts(inj["plant"].log)
    assert node.report.rejected.total == 12 and node.report.transitions[-1][1] == "ACTIVE"


@pytest.mark.vcan
def test_smoke_on_vcan_with_the_node_as_a_process(tmp_path):
    """On vcan0: the plant in this process behind the injector, the node as its own process."""
    import json

    from harness import VcanTransport

    t = VcanTransport()
    try:
        sc = scenario(0.2)
        handle = t.start_node(sc, 10**6, tmp_path)
        p = default_protocol()
        plan = states({HIP: FaultClass.DROP, KNEE + 30: FaultClass.STUCK_COUNTER, KNEE + 60: FaultClass.BABBLE})
        bus = FaultInjectingBus(canbus.open_bus("socketcan", t.channel), p, plan, seed=4)
        try:
            PlantEmulator(sc, canbus.frame_io(bus), p, PlantSettings(peer_limit_s=PEER_LIMIT_S)).run_lockstep()
        finally:
            bus.shutdown()
        node = t.node_report(handle)
        assert node["rejected"] == expected_counts(bus.log) and sum(node["rejected"].values()) == 12
        assert node["ended_by"] == "end_of_run" and json.dumps(node["transitions"][-1]) == '[9, "ACTIVE", "NONE"]'
    finally:
        t.close()
