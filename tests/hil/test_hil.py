"""Controller node and plant emulator over CAN: the same bodies on the virtual bus and vcan0."""
from __future__ import annotations

import pathlib
import time

import numpy as np
import pytest

from firmware_sim.fault_injection import protect
from firmware_sim.landing import COLUMNS
from firmware_sim.scenario import load_scenario
from firmware_sim.simulate import simulate
from harness import IN_VM, WAIT_S
from dbc_reference import dbc_quantized
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import NodeSettings
from lander_rt.protocol.codec import default_protocol

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
DROP_S = 1.0 if IN_VM else 3.0  # the touchdown (0.024 s) and the impact; the VM is slow


def test_lockstep_landing_follows_in_process_simulation_exactly(transport, tmp_path):
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=DROP_S)
    log, node = transport.run_lockstep_landing(sc, tmp_path)
    assert node["activation_tick"] == 9  # arm_fresh_ticks = 10 fresh ticks, from tick 0
    assert node["rejected"] == {} and node["ended_by"] == "end_of_run"
    ref = simulate(dbc_quantized(sc)).series
    assert np.flatnonzero(ref["lifecycle"] == 1)[0] == node["activation_tick"]  # the same supervisor
    assert log.shape[0] == len(ref["t_s"])
    for name, col in COLUMNS:
        if name not in ("status", "lifecycle", "fault"):  # the plant does not see the controller's
            np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)
    assert np.abs(ref["tau_knee_nm"]).max() > 100.0  # the law did act: the impact was met


def test_killing_the_plant_drives_the_node_to_its_safe_state(transport, tmp_path):
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml")
    node = transport.kill_plant_during_landing(sc, tmp_path)
    states = [(s, f) for _, s, f in node["transitions"]]
    assert ("ACTIVE", "NONE") in states
    assert states[-1] == ("FAULT", "PEER_TIMEOUT")
    assert node["ended_by"] == "peer_limit"  # and the process exited with code 4 (the harness checks)


def test_killing_the_node_drives_the_plant_to_zero_torque(transport, tmp_path):
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml")
    plant = transport.kill_node_during_landing(sc, tmp_path)
    assert plant["ended_by"] == "peer_limit" and plant["rc"] == 4
    assert plant["zero_torque_at_end"] is True
    assert plant["summary"] is None  # no verdict for a run the node abandoned


class FakePlant:
    """The test as the node's peer: scripted state frames in, the node's commands out."""

    def __init__(self, bus):
        self.io = canbus.frame_io(bus)
        self.p = default_protocol()
        self.tick = 0

    def frame(self, name, values, counter=None):
        return self.p[name].encode(values, self.tick if counter is None else counter)

    def send(self, frame_id, data):
        self.io.send(frame_id, data)

    def send_set(self, hip, knee, force, force_frame=None):
        self.send(self.p["HipState"].frame_id, self.frame("HipState", hip))
        self.send(self.p["KneeState"].frame_id, self.frame("KneeState", knee))
        self.send(self.p["FootForce"].frame_id, force_frame if force_frame is not None else
                  self.frame("FootForce", force))

    def command(self, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            f = self.io.recv(0.5)
            if f is not None and f.frame_id == self.p["TorqueCommand"].frame_id:
                self.tick += 1
                return self.p["TorqueCommand"].decode(f.data)[1][:2]  # TauHip, TauKnee
        raise AssertionError(f"no command for tick {self.tick}")


def test_corrupt_replayed_out_of_range_and_stale_frames_are_rejected(transport, tmp_path):
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml")
    settings = NodeSettings(watchdog_s=WAIT_S, peer_limit_s=WAIT_S)
    handle = transport.start_node(sc, 36, tmp_path, settings)
    peer = FakePlant(transport.open_peer_bus())
    p = peer.p
    ctl = Controller(sc.lander, sc.gains)
    q = (0.70, 0.72)
    rates = (0.01, -0.02)

    def expected(force):
        hip, knee = p["HipState"].quantize((q[0], rates[0])), p["KneeState"].quantize((q[1], rates[1]))
        fq = p["FootForce"].quantize(force)
        r = ctl.torque(hip[0], knee[0], hip[1], knee[1], fq[0], fq[1])
        return p["TorqueCommand"].quantize((r.tau_hip, r.tau_knee))

    good = (120.0, 3.0)
    commands = []
    for _ in range(15):  # ticks 0-14: valid; arming takes effect at tick 9
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)
        commands.append(peer.command())
    assert commands[8] == (0.0, 0.0) and commands[9] == pytest.approx(expected(good), abs=1e-9)
    replay = peer.frame("FootForce", good, counter=14)

    # tick 15: a corrupted CRC; 16: a replay of tick 14's frame; 17: out of range with a valid CRC;
    # 18: a short frame. None is acted on: the torque keeps using tick 14's force.
    bad = bytearray(peer.frame("FootForce", (300.0, 3.0)))
    bad[4] ^= 0x40
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), None, force_frame=bytes(bad))
    commands.append(peer.command())
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), None, force_frame=replay)
    commands.append(peer.command())
    raw = (round(8300.0 / 0.001) & 0xFFFFFF) << 16 | (round(3.0 / 0.001) & 0xFFFFFF) << 40
    out_of_range = bytearray(raw.to_bytes(8, "little"))
    protect(out_of_range, p["FootForce"].frame_id, 17)
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), None, force_frame=bytes(out_of_range))
    commands.append(peer.command())
    for c in commands[15:18]:
        assert c == pytest.approx(expected(good), abs=1e-9)
    peer.send(0x123, bytes(8))  # an unknown frame: counted, ignored
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), None, force_frame=peer.frame("FootForce", good)[:7])
    commands.append(peer.command())
    assert commands[18] == (0.0, 0.0)  # the force is 4 ticks stale: FAULT, zero torque

    peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)  # tick 19: valid again, fault latched
    commands.append(peer.command())
    assert commands[19] == (0.0, 0.0)
    for request, counter in ((3, 0), (1, 1)):  # reset, then arm (NodeCommand frames)
        peer.send(p["NodeCommand"].frame_id, p["NodeCommand"].encode((request,), counter))
    for _ in range(16):  # ticks 20-35
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)
        commands.append(peer.command())
    node = transport.node_report(handle)

    # Tick 19's valid force frame is a counter jump of 5 after four rejected ones, more than the
    # budget allows (3 + 1): rejected as out of sequence, as E2E Profile 1's check would.
    assert node["rejected"] == {"FootForce:crc": 1, "FootForce:repeated": 1, "FootForce:range": 1,
                                "FootForce:length": 1, "FootForce:sequence": 1, "unknown:unknown_id": 1}
    assert [list(t) for t in node["transitions"]] == [
        [0, "INACTIVE", "NONE"], [9, "ACTIVE", "NONE"], [18, "FAULT", "STALE_INPUT"],
        [20, "INACTIVE", "NONE"], [29, "ACTIVE", "NONE"]]
    assert all(c == (0.0, 0.0) for c in commands[18:29])
    assert commands[29] == pytest.approx(expected(good), abs=1e-9)


@pytest.mark.vcan
def test_demo_command_runs_both_processes_on_vcan(tmp_path):
    """`lander-rt demo`: node and plant as two processes on vcan0, lockstep, a short landing. Without
    the figures: drawing them in the emulated VM costs a minute, and tests/sim/test_demo.py checks
    them natively."""
    import subprocess

    from harness import VcanTransport, cli

    t = VcanTransport()
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=0.3)
    scenario = t._scenario_file(sc, tmp_path)
    out = tmp_path / "demo"
    proc = subprocess.run(cli("demo", str(scenario), "--lockstep", "--interface", "socketcan", "--channel", "vcan0",
                              "--output", str(out), "--no-figures"),
                          capture_output=True, text=True, timeout=WAIT_S * 5, cwd=t.root)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (out / "series.csv").is_file() and (out / "plant.json").is_file() and (out / "node.json").is_file()
    assert "node: ready" in proc.stdout and "plant: 300 ticks" in proc.stdout
