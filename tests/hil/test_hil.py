"""Controller node and plant emulator over CAN: the same bodies on the virtual bus and vcan0."""
from __future__ import annotations

import pathlib
import time

import numpy as np
import pytest

from firmware_sim.leg.landing import COLUMNS
from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import simulate
from harness import IN_VM, WAIT_S
from dbc_reference import dbc_quantized
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import NodeSettings
from lander_rt.protocol import e2e
from lander_rt.protocol.codec import default_protocol
from lander_rt.protocol.commanding import NodeCommander
from lander_rt.protocol.e2e import tick_epoch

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
    """The test as the node's peer: scripted state frames in (each tick's with its tick key), the
    node's commands out, and the node's challenge heard as a ground station hears it."""

    def __init__(self, bus):
        self.io = canbus.frame_io(bus)
        self.p = default_protocol()
        self.tick = 0
        self.commander = NodeCommander(self.p)

    def frame(self, name, values, tick=None):
        tick = self.tick if tick is None else tick
        return self.p[name].encode((*values, 1.0), tick, tick_epoch(tick))  # Valid

    def send(self, frame_id, data):
        self.io.send(frame_id, data)

    def send_set(self, hip, knee, force, before_force=None):
        """Tick's three frames; ``before_force``: a frame sent just ahead of its FootForce."""
        self.send(self.p["HipState"].frame_id, self.frame("HipState", hip))
        self.send(self.p["KneeState"].frame_id, self.frame("KneeState", knee))
        if before_force is not None:
            self.send(self.p["FootForce"].frame_id, before_force)
        self.send(self.p["FootForce"].frame_id, self.frame("FootForce", force) if force is not None else
                  self.p["FootForce"].encode((0.0, 0.0, 0.0), self.tick, tick_epoch(self.tick)))  # no reading

    def command(self, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            f = self.io.recv(0.5)
            if f is None:
                continue
            self.commander.hear(f.frame_id, f.data)
            if f.frame_id == self.p["TorqueCommand"].frame_id:
                counter, values = self.p["TorqueCommand"].decode(f.data, tick_epoch(self.tick))
                assert counter == self.tick % 15  # the tick key: this tick's command
                self.tick += 1
                return values[:2]  # TauHip, TauKnee
        raise AssertionError(f"no command for tick {self.tick}")


def test_corrupt_replayed_out_of_range_and_stale_frames_are_rejected(transport, tmp_path):
    """In lockstep, ahead of tick k's FootForce: a corrupted copy, a replay of an older tick's, one out of
    range with a valid CRC, a short one; each counted, none acted on, none closes the tick (the command
    is the law's of the tick's own frames). Then a force sensor without a reading for four ticks:
    STALE_INPUT, latched; a replayed reset is refused; the ground's fresh reset and arm are taken."""
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml")
    settings = NodeSettings(watchdog_s=WAIT_S, peer_limit_s=WAIT_S, retransmit_s=WAIT_S)
    handle = transport.start_node(sc, 40, tmp_path, settings)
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

    good, other = (120.0, 3.0), (300.0, 3.0)
    commands = []
    for _ in range(15):  # ticks 0-14: valid; arming takes effect at tick 9
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)
        commands.append(peer.command())
    assert commands[8] == (0.0, 0.0) and commands[9] == pytest.approx(expected(good), abs=1e-9)
    replay = peer.frame("FootForce", other, tick=1)  # tick 1's counter is tick 16's: another epoch
    bad = bytearray(peer.frame("FootForce", other))
    bad[4] ^= 0x40
    raw = (round(8300.0 / 0.001) & 0xFFFFFF) << 16 | (round(3.0 / 0.001) & 0xFFFFFF) << 40 | 1 << 12
    out_of_range = bytearray(raw.to_bytes(8, "little"))
    out_of_range[1] = (out_of_range[1] & 0xF0) | 17 % 15
    out_of_range[0] = e2e.p01_crc(out_of_range, e2e.epoch_start(e2e.data_id_start(p["FootForce"].frame_id),
                                                                 tick_epoch(17)))
    for ahead in (bytes(bad), replay, bytes(out_of_range), peer.frame("FootForce", other)[:7]):  # ticks 15-18
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), good, before_force=ahead)
        commands.append(peer.command())
    assert all(c == pytest.approx(expected(good), abs=1e-9) for c in commands[15:19])
    peer.send(0x123, bytes(8))  # an unknown frame: counted, ignored
    for _ in range(4):  # ticks 19-22: the force sensor has no reading; 4 ticks old at tick 22: FAULT
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), None)
        commands.append(peer.command())
    assert commands[19:22] == [pytest.approx(expected(good), abs=1e-9)] * 3 and commands[22] == (0.0, 0.0)
    old_challenge = peer.commander.challenge
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)  # tick 23: valid again, fault latched
    commands.append(peer.command())
    assert commands[23] == (0.0, 0.0)
    reset = p["NodeCommand"].encode((3, 12345 if old_challenge != 12345 else 54321), 0)  # another run's reset
    peer.send(p["NodeCommand"].frame_id, reset)
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)  # tick 24: refused, still in FAULT
    commands.append(peer.command())
    peer.send(p["NodeCommand"].frame_id, peer.commander.command(3))  # reset with the node's challenge
    peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)          # tick 25: INACTIVE
    commands.append(peer.command())
    while peer.commander.challenge == old_challenge:  # the node drew a new challenge: arm with it
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)
        commands.append(peer.command())
    peer.send(p["NodeCommand"].frame_id, peer.commander.command(1))
    while peer.tick < 40:
        peer.send_set((q[0], rates[0]), (q[1], rates[1]), good)
        commands.append(peer.command())
    node = transport.node_report(handle)
    assert node["rejected"] == {"FootForce:crc": 2, "FootForce:range": 1, "FootForce:length": 1,
                                "FootForce:not_valid": 4, "NodeCommand:not_fresh": 1, "unknown:unknown_id": 1}
    arm_tick = [t for t, s, _ in node["transitions"]][-1]
    assert [list(t) for t in node["transitions"]] == [
        [0, "INACTIVE", "NONE"], [9, "ACTIVE", "NONE"], [22, "FAULT", "STALE_INPUT"],
        [25, "INACTIVE", "NONE"], [arm_tick, "ACTIVE", "NONE"]]
    assert node["refused_commands"] == 1 and arm_tick < 40
    assert all(c == (0.0, 0.0) for c in commands[22:arm_tick])
    assert commands[arm_tick] == pytest.approx(expected(good), abs=1e-9)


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
                              "--output", str(out), "--no-figures", "--start-timeout", str(WAIT_S)),
                          capture_output=True, text=True, timeout=WAIT_S * 5, cwd=t.root)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (out / "series.csv").is_file() and (out / "plant.json").is_file() and (out / "node.json").is_file()
    assert "node: ready" in proc.stdout and "plant: 300 ticks" in proc.stdout
