"""The tripod's node and plant over three CAN buses (leg i on bus i): the same bodies on the
virtual bus (node and plant as threads of one process) and on vcan0..vcan2 (two processes,
started with the ``lander-rt`` command line; in the VM under tools/vcan_vm.sh)."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest

from firmware_sim.tripod.landing import COLUMNS, simulate_tripod
from firmware_sim.tripod.scenario import load_tripod_scenario
from harness import IN_VM
from dbc_reference import dbc_quantized

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
DROP_S = 1.0 if IN_VM else 2.0  # the touchdown (0.024 s) and the impact; the VM is slow
BAD_FROM_S = 0.2                # leg 1's sensors have no reading from here on ...
BAD_RUN_S = 0.5 if IN_VM else DROP_S  # ... to the end of a run this long
# What the plant cannot see: the controller's lifecycle (heard at 10 Hz) and its law's status bits.
CONTROLLER_COLUMNS = ("status", "lifecycle", "fault")


def tilted():
    return load_tripod_scenario(SCENARIOS / "tripod_tilt10.yaml").with_duration(DROP_S)


def bus_1_corrupt():
    """Tilted, and leg 1's three sensors silent from BAD_FROM_S on: in lockstep the plant sends their
    frames with Valid = 0 (no reading), so the node's ticks still close (firmware_sim/emulator/bus_plant.py)."""
    silent = {name: {"silent_from_s": BAD_FROM_S} for name in ("hip", "knee", "foot_force")}
    return tilted().with_duration(BAD_RUN_S).with_overrides(legs=[{}, {"sensors": silent}, {}])


def physical_columns():
    return [(name, col) for name, col in COLUMNS if not name.endswith(CONTROLLER_COLUMNS)]


def test_tilted_tripod_landing_over_three_buses_equals_the_in_process_simulation(transport, tmp_path):
    sc = tilted()
    log, node = transport.run_lockstep_landing(sc, tmp_path)
    assert node["activation_tick"] == 9  # arm_fresh_ticks = 10 fresh ticks on every bus, from tick 0
    assert node["rejected"] == {} and node["ended_by"] == "end_of_run"
    assert [leg["rejected"] for leg in node["legs"]] == [{}, {}, {}]
    ref = simulate_tripod(dbc_quantized(sc)).series
    assert np.flatnonzero(ref["lifecycle"] == 1)[0] == node["activation_tick"]  # the same lifecycle, in C
    assert log.shape[0] == len(ref["t_s"])
    for name, col in physical_columns():
        np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)
    assert ref["leg0_foot_lift_m"].min() < 0.0 and ref["leg1_foot_lift_m"].min() < 0.0  # the feet did land
    assert min(np.abs(ref[f"leg{i}_tau_knee_nm"]).max() for i in range(3)) > 20.0     # and every law acted
    assert np.ptp(ref["tilt_rad"]) > 0.01  # tilted: the legs' motions differ


def test_killing_the_plant_faults_every_leg(transport, tmp_path):
    node = transport.kill_plant_during_landing(tilted().with_duration(30.0), tmp_path)
    assert ("ACTIVE", "NONE") in [(s, f) for _, s, f in node["transitions"]]
    assert tuple(node["transitions"][-1][1:]) == ("FAULT", "PEER_TIMEOUT")
    assert [(leg["final_state"], leg["final_fault"]) for leg in node["legs"]] == [("FAULT", "PEER_TIMEOUT")] * 3
    assert node["ended_by"] == "peer_limit"  # and the process exited with code 4 (the harness checks)


@pytest.mark.parametrize("policy", ["isolate", "all"])
def test_no_reading_on_bus_1_faults_leg_1_and_the_policy_decides_the_others(transport, tmp_path, policy):
    sc = bus_1_corrupt()
    log, node = transport.run_lockstep_landing(sc, tmp_path, policy=policy)
    legs = node["legs"]
    assert legs[0]["rejected"] == {} and legs[2]["rejected"] == {}  # only bus 1's frames had no reading
    bad_ticks = round((BAD_RUN_S - BAD_FROM_S) * 1000)
    assert legs[1]["rejected"] == {f"{name}:not_valid": bad_ticks for name in ("FootForce", "HipState", "KneeState")}
    budget = sc.lander.supervisor.stale_budget_ticks
    fault_tick = round(BAD_FROM_S * 1000) + budget  # the last valid frame at BAD_FROM_S - 1 ms, stale after the budget
    assert [t for t, leg, s, f in node["leg_transitions"] if leg == 1 and s == "FAULT"] == [fault_tick]
    assert legs[1]["final_state"] == "FAULT" and legs[1]["final_fault"] == "STALE_INPUT"
    col = dict(COLUMNS)
    tau = {i: np.abs(log[:, [col[f"leg{i}_tau_hip_nm"], col[f"leg{i}_tau_knee_nm"]]]).max(axis=1) for i in range(3)}
    after = slice(fault_tick, None)  # the plant applies tick k's command at tick k
    assert not tau[1][after].any()
    if policy == "isolate":
        assert node["final_state"] == "DEGRADED"
        assert [legs[i]["final_state"] for i in (0, 2)] == ["ACTIVE", "ACTIVE"]
        assert tau[0][after].min() > 0.0 and tau[2][after].min() > 0.0  # legs 0 and 2 go on
    else:
        assert node["final_state"] == "FAULT"
        assert not tau[0][after].any() and not tau[2][after].any()    # every leg at zero torque
    # The same fault at the same tick in the in-process simulation, and the same trajectory.
    ref = simulate_tripod(dbc_quantized(sc), policy=policy).series
    assert np.flatnonzero(ref["leg1_lifecycle"] == 2)[0] == fault_tick
    for name, c in physical_columns():
        np.testing.assert_array_equal(log[:, c], ref[name], err_msg=name)


def test_killing_the_node_zeroes_torque_on_every_leg(transport, tmp_path):
    # In lockstep no tick passes without the node: the plant ends at --peer-limit with zero torque on
    # every leg (the real-time rule, each leg's command held for the stale budget then zero, is
    # test_commands_silent_on_a_bus_past_the_budget_zero_that_legs_torque below).
    plant = transport.kill_node_during_landing(tilted().with_duration(30.0), tmp_path)
    assert plant["ended_by"] == "peer_limit" and plant["rc"] == 4
    # the node had been commanding each leg: it was ACTIVE (from tick 9) when killed, a command per bus per tick
    assert [leg["commands"] >= 10 for leg in plant["legs"]] == [True] * 3
    assert plant["zero_torque_at_end"] is True
    assert [leg["zero_torque_at_end"] for leg in plant["legs"]] == [True] * 3
    assert plant["summary"] is None  # no verdict for a run the node abandoned


class Scripted:
    """A transport that sends nowhere and receives nothing: the test hands the plant its frames."""

    def send_on(self, bus, frame_id, data):
        pass

    def recv_any(self, timeout):
        return None


@pytest.mark.parametrize("silent_buses", [(1,), (0, 1, 2)])
def test_commands_silent_on_a_bus_past_the_budget_zero_that_legs_torque(silent_buses):
    """What the motor drivers do when the node dies (every bus) or one bus does, tick by tick: each
    leg holds its last valid command for the stale budget, then zero torque, counted per leg."""
    from firmware_sim.emulator.bus_plant import PlantSettings
    from firmware_sim.emulator.tripod import TripodPlantEmulator
    from lander_rt.bus import Frame
    from lander_rt.protocol.codec import default_protocol

    p = default_protocol()
    cmd = p["TorqueCommand"]
    plant = TripodPlantEmulator(tilted(), Scripted(), p, PlantSettings())
    budget = plant.stale_budget_ticks
    applied = []
    for k in range(5 + budget + 3):
        for bus in range(3):
            if k < 5 or bus not in silent_buses:
                torque = (10.0 * (bus + 1) + k, -5.0)
                assert plant.take_command(Frame(cmd.frame_id, cmd.encode((*torque, 0, 0, 0, 0), k % 15), 0.0), bus)
        assert plant.step()
        applied.append(plant.tau)
    for k in range(5, len(applied)):
        for bus in range(3):
            leg = applied[k][2 * bus:2 * bus + 2]
            if bus not in silent_buses:
                assert leg[0] == pytest.approx(10.0 * (bus + 1) + k, abs=0.002)
            elif k - 4 <= budget:
                assert leg == applied[4][2 * bus:2 * bus + 2]  # held
            else:
                assert leg == (0.0, 0.0), (k, bus)
    report = plant._finish(True, "stop")
    assert [leg["command_timeouts"] for leg in report.legs] == [1 if b in silent_buses else 0 for b in range(3)]
    assert [leg["zero_torque_at_end"] for leg in report.legs] == [b in silent_buses for b in range(3)]


@pytest.mark.parametrize("scenario, argv, message", [
    ("tripod_tilt10.yaml", ["--channel", "vcan0"], "is a tripod scenario: give its three buses"),
    ("short_drop_case_a.yaml", ["--channels", "vcan0,vcan1,vcan2"], "is a single leg's scenario"),
])
def test_the_plant_asks_a_tripod_for_three_buses_and_a_single_leg_for_one(capsys, scenario, argv, message):
    from lander_rt import cli

    assert cli.main(["plant", str(SCENARIOS / scenario), "--lockstep", *argv]) == cli.EXIT_CONFIG
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and message in captured.err and "Traceback" not in captured.err


def test_a_plant_stopped_says_end_of_run_so_the_node_ends_then_not_at_its_peer_limit(tmp_path):
    from harness import VirtualTransport

    transport = VirtualTransport()
    try:
        sc = tilted()
        emulator = transport._emulator(sc)
        handle = transport.start_node(sc, 10**9, tmp_path)
        report = emulator.run_lockstep(stop=lambda: emulator.report.ticks >= 100)  # Ctrl-C, say
        node = transport.node_report(handle, timeout=5.0)  # well within the peer limit
    finally:
        transport.close()
    assert report.ended_by == "stop" and node["ended_by"] == "end_of_run"
    # the plant published tick 100's frames before its EndOfRun: the node answers that tick or not,
    # as the three buses' frames are read round robin
    assert node["ticks"] in (100, 101)


def test_a_storm_on_bus_1_changes_nothing_that_is_computed(tmp_path):
    """Lockstep over three buses, every class of fault on every frame of bus 1, both ways, at 20 %
    (babble not redrawn, replays, reorders, drops): the tilted landing bit for bit as without them,
    one plant tick per node tick (the tick key, per bus)."""
    from firmware_sim.emulator.fault_injection import FaultInjectingBus, FaultPlan
    from harness import VirtualTransport
    from lander_rt.node import NodeSettings
    from lander_rt.protocol.codec import default_protocol

    sc = tilted().with_duration(0.3)
    runs = []
    for storm in (False, True):
        t = VirtualTransport()
        try:
            if storm:  # the injectors wrap bus 1 of the plant's and of the node's transport
                real_bus = t.bus

                def bus(index=0, real_bus=real_bus):
                    b = real_bus(index)
                    return FaultInjectingBus(b, default_protocol(), FaultPlan(rate=0.2, delay_s=0.002),
                                             seed=len(t._buses)) if index == 1 else b
                t.bus = bus
            settings = NodeSettings(watchdog_s=5.0, peer_limit_s=5.0, retransmit_s=0.005)
            emulator = t._emulator(sc)
            handle = t.start_node(sc, emulator.n_ticks + 1, tmp_path, settings=settings)
            emulator.run_lockstep()
            runs.append((emulator.log[: emulator.report.ticks], t.node_report(handle)))
        finally:
            t.close()
    (clean_log, clean_node), (log, node) = runs
    for name, c in physical_columns():  # (the lifecycle the plant hears may show a tick later or earlier)
        np.testing.assert_array_equal(log[:, c], clean_log[:, c], err_msg=name)
    assert node["transitions"] == clean_node["transitions"] and node["ticks"] == clean_node["ticks"]
    assert sum(node["legs"][1]["rejected"].values()) > 0 and node["asked"] > 0
    # Buses 0 and 2 saw no fault: at most copies of their own frames, sent again when the node asked
    # every bus at once (no frame of the tick had come yet).
    assert set(node["legs"][0]["rejected_by_reason"]) | set(node["legs"][2]["rejected_by_reason"]) <= {"repeated"}
