"""The tripod's node without a plant: three buses in one transport, the lander's lifecycle over
three laws, what each bus's ControllerStatus says, and the command line's refusals (flight side)."""
from __future__ import annotations

import pytest

from lander_rt import bus as canbus, cli
from lander_rt.core import Controller, Fault, Lifecycle, Request
from lander_rt.node import ControllerNode, FrameAges, NodeSettings
from lander_rt.protocol.codec import STATE_FRAMES, default_protocol
from lander_rt.protocol.imu import attitude_signals

from test_cli_inputs import NODE, one_line_error

P = default_protocol()
STATE = {"HipState": (0.70, 0.01, 1.0), "KneeState": (0.71, -0.02, 1.0), "FootForce": (120.0, 2.0, 1.0)}  # Valid


def virtual_buses(name: str, n: int = 3):
    channels = [f"{name}-{i}" for i in range(n)]
    return canbus.open_buses("virtual", channels), canbus.open_buses("virtual", channels)


def test_frames_on_three_buses_arrive_with_their_bus_and_a_busy_bus_starves_none():
    a, b = virtual_buses("mfio")
    with a, b:
        for bus in range(3):
            a.send_on(bus, 0x200 + bus, bytes([bus]))
        got = [b.recv_any(1.0) for _ in range(3)]
        assert sorted((bus, f.frame_id, f.data) for bus, f in got) == [(i, 0x200 + i, bytes([i])) for i in range(3)]
        assert b.recv_any(0.0) is None and b.recv_any(0.01) is None
        for k in range(100):  # a flood on bus 0, one frame on bus 2
            a.send_on(0, 0x100, bytes([k % 256]))
        a.send_on(2, 0x300, b"x")
        first = [b.recv_any(1.0)[0] for _ in range(3)]
        assert 2 in first  # round robin: bus 2's frame within the first three reads


def test_three_udp_multicast_buses_on_one_base_port_do_not_hear_each_other():
    groups = ["239.74.163.12", "239.74.163.13", "239.74.163.14"]
    port = canbus.free_udp_base_port(3)
    a = canbus.open_buses("udp_multicast", groups, port=port)
    b = canbus.open_buses("udp_multicast", groups, port=port)
    with a, b:
        a.send_on(1, 0x201, b"\x01")
        bus, frame = b.recv_any(2.0)
        assert (bus, frame.frame_id) == (1, 0x201)
        assert b.recv_any(0.2) is None  # heard once, on its own bus only


def fresh_tick(node: ControllerNode, tick: int, legs=(0, 1, 2), bus_1_counter: int | None = None) -> tuple[float, ...]:
    for bus in legs:
        counter = tick if bus != 1 or bus_1_counter is None else bus_1_counter
        for name in STATE_FRAMES:
            node.ingest(P[name].frame_id, P[name].encode(STATE[name], counter % 15), tick, bus=bus)
    return node.update(tick)


@pytest.mark.parametrize("policy", ["isolate", "all"])
def test_a_stale_bus_faults_its_leg_and_each_bus_status_says_the_lander_and_its_leg(lander, case_a, policy):
    node = ControllerNode(Controller(lander, case_a), P, NodeSettings(), armed=True, legs=3, policy=policy)
    law = Controller(lander, case_a).torque(0.70, 0.71, 0.01, -0.02, 120.0, 2.0)
    for tick in range(20):
        tau = fresh_tick(node, tick)
    assert node.state == Lifecycle.ACTIVE and node.report.activation_tick == 9
    assert tau == (law.tau_hip, law.tau_knee) * 3  # each leg's command is the law's of its own frames
    budget = node.stale_budget_ticks
    for tick in range(20, 21 + budget):  # bus 1 falls silent
        tau = fresh_tick(node, tick, legs=(0, 2))
    assert node.supervisor.leg_fault(1) == Fault.STALE_INPUT
    assert [t for t, leg, s, _ in node.report.leg_transitions if leg == 1 and s == "FAULT"] == [20 + budget]
    status = {bus: P["ControllerStatus"].decode(node.status_frame(bus=bus))[1] for bus in range(3)}
    lander_state = Lifecycle.DEGRADED if policy == "isolate" else Lifecycle.FAULT
    assert [int(status[bus][0]) for bus in range(3)] == [lander_state] * 3
    assert [int(status[bus][1]) for bus in range(3)] == [Fault.NONE, Fault.STALE_INPUT, Fault.NONE]
    commands = [P["TorqueCommand"].decode(node.command_frame(tau, bus))[1][:2] for bus in range(3)]
    assert commands[1] == (0.0, 0.0)
    if policy == "isolate":
        assert commands[0] != (0.0, 0.0) and commands[2] != (0.0, 0.0)
    else:
        assert commands[0] == commands[2] == (0.0, 0.0)


def test_imu_frames_are_checked_on_bus_0_and_refused_on_the_others(lander, case_a):
    node = ControllerNode(Controller(lander, case_a), P, NodeSettings(), armed=True, legs=3)
    attitude = P["ImuAttitude"]
    frame = attitude.encode(attitude_signals((0.99, 0.0, 0.0, 0.1)), 0)
    node.ingest(attitude.frame_id, frame, 0, bus=0)
    assert node.links[0].imu_values["ImuAttitude"] == pytest.approx(attitude_signals((0.99, 0.0, 0.0, 0.1)), abs=1e-4)
    node.ingest(attitude.frame_id, frame, 0, bus=1)  # the DBC puts it on bus 0 only
    node.ingest(attitude.frame_id, bytes([frame[0] ^ 1]) + frame[1:], 1, bus=0)  # a broken CRC
    assert node.links[1].rejected.by_frame() == {"ImuAttitude:unknown_id": 1}
    assert node.links[0].rejected.by_frame() == {"ImuAttitude:crc": 1}
    assert node.report.rejected.total == 2  # and the node's totals count both


def test_a_node_command_on_any_bus_acts_on_the_whole_lander(lander, case_a):
    node = ControllerNode(Controller(lander, case_a), P, NodeSettings(), armed=False, legs=3)
    for tick in range(12):
        fresh_tick(node, tick)
    assert node.state == Lifecycle.INACTIVE
    arm = P["NodeCommand"].encode((1, node.challenge), 0)  # arm, on bus 2, with the node's challenge
    node.ingest(P["NodeCommand"].frame_id, arm, 12, bus=2)
    for tick in range(12, 14):
        fresh_tick(node, tick)
    assert node.state == Lifecycle.ACTIVE
    assert [node.supervisor.leg_lifecycle(i) for i in range(3)] == [Lifecycle.ACTIVE] * 3


@pytest.mark.parametrize("argv, message", [
    (["--channels", "vcan0,vcan1,vcan2", "--replay", "{rec}"], "--replay drives a single leg's node"),
    (["--leg-fault-policy", "isolate", "--channel", "vcan0"], "--leg-fault-policy is a tripod's"),
])
def test_the_node_refuses_what_a_tripod_does_not_go_with_in_one_line(tmp_path, capsys, argv, message):
    rec = tmp_path / "r.log"
    rec.write_text("")
    err = one_line_error(capsys, [*NODE, *[a.replace("{rec}", str(rec)) for a in argv]])
    assert message in err


@pytest.mark.parametrize("channels, message", [
    ("vcan0,vcan1", "is not 3 channels"), ("vcan0,vcan0,vcan1", "names a channel twice")])
def test_channels_are_three_different_buses(capsys, channels, message):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["node", "--channels", channels])
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_a_reset_while_degraded_restarts_the_faulted_legs_inputs_and_it_arms_again(lander, case_a):
    node = ControllerNode(Controller(lander, case_a), P, NodeSettings(), armed=True, legs=3, policy="isolate")
    for tick in range(20):
        fresh_tick(node, tick)
    for tick in range(20, 30):  # bus 1 silent: leg 1 FAULT, the lander DEGRADED
        fresh_tick(node, tick, legs=(0, 2))
    assert node.state == Lifecycle.DEGRADED and node.supervisor.leg_fault(1) == Fault.STALE_INPUT
    node.request(Request.RESET)
    # Bus 1 comes back with its alive counter 7 ahead (past the budget): accepted, as after a restart.
    for tick in range(30, 32):
        fresh_tick(node, tick, bus_1_counter=tick + 7)
    assert node.supervisor.leg_lifecycle(1) == Lifecycle.INACTIVE and node.links[1].rejected.total == 0
    node.request(Request.ARM)
    for tick in range(32, 50):
        fresh_tick(node, tick, bus_1_counter=tick + 7)
    assert node.state == Lifecycle.ACTIVE and node.links[1].rejected.total == 0
    assert node.report.leg_transitions[-2:] == [(30, 1, "INACTIVE", "NONE"), (39, 1, "ACTIVE", "NONE")]


def test_frame_ages_summarise_negative_ages_too():
    ages = FrameAges(capacity=4)
    assert ages.summary() is None
    for age in (-30e-6, -20e-6, -10e-6, -40e-6, -50e-6):  # read after the deadline: at or below zero
        ages.record(age)
    summary = ages.summary()
    assert summary["frames"] == 5 and summary["max_us"] == pytest.approx(-10.0)
    assert summary["p50_us"] == pytest.approx(-30.0)  # of the newest four: -20, -10, -40, -50


def test_a_bus_that_cannot_open_shuts_the_opened_ones_and_says_which_in_one_line(monkeypatch):
    opened, real_open = [], canbus.open_bus

    def open_bus(interface, channel, bitrate=None, **kwargs):
        if channel == "bad":
            raise canbus.BusUnavailable(f"--interface {interface} --channel {channel}: cannot open: no such device")
        bus = real_open(interface, channel, bitrate, **kwargs)
        opened.append(bus)
        return bus

    monkeypatch.setattr(canbus, "open_bus", open_bus)
    with pytest.raises(canbus.BusUnavailable, match="bus 2 of --channels ok0,ok1,bad: --interface virtual --channel "
                                                    "bad: cannot open"):
        canbus.open_buses("virtual", ["ok0", "ok1", "bad"])
    assert len(opened) == 2 and all(b._is_shutdown for b in opened)


@pytest.mark.parametrize("port, message", [("x", "port=x"), (65534, "port=65534")])
def test_a_udp_port_that_leaves_no_room_for_three_buses_is_one_line(capsys, port, message):
    err = one_line_error(capsys, ["node", "--interface", "udp_multicast", "--channels", "239.1.1.1,239.1.1.2,239.1.1.3",
                                  "--bus-option", f"port={port}", "--no-rt"])
    assert message in err and "P + i" in err


def test_a_recording_of_three_buses_names_each_frames_bus_and_is_not_replayed_into_one_leg(tmp_path, capsys):
    import can

    path = tmp_path / "tripod.log"
    a, b = (canbus.open_buses("virtual", ["rec-0", "rec-1", "rec-2"], record=str(path) if i else None)
            for i in range(2))
    with a, b:
        for bus in range(3):
            a.send_on(bus, 0x200, bytes(8))
        for _ in range(3):
            assert b.recv_any(1.0) is not None
        b.send_on(1, 0x100, bytes(8))
    channels = sorted((m.channel, m.arbitration_id) for m in can.LogReader(str(path)))
    assert channels == [("rec-0", 0x200), ("rec-1", 0x100), ("rec-1", 0x200), ("rec-2", 0x200)]
    err = one_line_error(capsys, [*NODE, "--replay", str(path)])
    assert "holds frames of 3 buses" in err and "a tripod's recording" in err


def test_the_base_install_has_what_udp_multicast_needs():
    # python-can's udp_multicast packs frames with msgpack: the demo's default bus, and the way to run
    # node and plant as two processes on a machine without kernel CAN
    from importlib.metadata import requires

    base = [r for r in requires("lander_rt") if "extra ==" not in r]
    assert any(r.replace(" ", "").startswith("msgpack") for r in base), base
