"""The absolute-deadline loop and the node's logic without a bus (flight side only)."""
from __future__ import annotations

import time

from lander_rt.core import Controller
from lander_rt.loop import PeriodicLoop, monotonic_ns
from lander_rt.core import Lifecycle, Request
from lander_rt.node import ControllerNode, NodeSettings
from lander_rt.protocol.codec import STATE_FRAMES, default_protocol


def test_loop_keeps_absolute_deadlines_and_counts_overruns():
    loop = PeriodicLoop(period_s=2e-3)
    wakes = []

    def update(tick, deadline, _):
        wakes.append(deadline)
        if tick == 20:
            time.sleep(0.011)  # an overrun of about 5 periods

    stats = loop.run(lambda t, d: None, update, lambda t, c: None, n_ticks=40)
    assert stats.ticks == 40
    assert stats.misses >= 4
    steps = [b - a for a, b in zip(wakes, wakes[1:])]
    assert all(s % loop.period_ns == 0 for s in steps)  # deadlines stay on the grid
    assert steps[20] > loop.period_ns                  # skipped ahead after the overrun
    summary = stats.summary()
    assert summary["ticks"] == 40 and summary["update"]["max_us"] > 10_000


def test_node_stays_inactive_until_armed_and_fresh(lander, case_a):
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(arm_fresh_ticks=3), armed=False)
    frames = [p["HipState"].encode((0.7, 0.0), 0), p["KneeState"].encode((0.7, 0.0), 0),
              p["FootForce"].encode((100.0, 0.0), 0)]
    for tick in range(5):
        for f, name in zip(frames, STATE_FRAMES):
            node.ingest(p[name].frame_id, p[name].encode(p[name].decode(f)[1], tick), tick)
        assert node.update(tick) == (0.0, 0.0)
        assert node.state == Lifecycle.INACTIVE
    node.request(Request.ARM)
    states = []
    for tick in range(5, 10):
        for name, values in (("HipState", (0.7, 0.0)), ("KneeState", (0.7, 0.0)), ("FootForce", (100.0, 0.0))):
            node.ingest(p[name].frame_id, p[name].encode(values, tick % 15), tick)
        tau = node.update(tick)
        states.append(node.state)
    assert states[-1] == Lifecycle.ACTIVE and tau != (0.0, 0.0)
    # A disarm takes effect at the next tick; a command frame never carries a torque unless ACTIVE.
    node.request(Request.DISARM)
    assert node.update(10) == (0.0, 0.0) and node.state == Lifecycle.INACTIVE
    assert p["TorqueCommand"].decode(node.command_frame((500.0, 500.0)))[1][:2] == (0.0, 0.0)


def test_peer_watchdog_faults_the_node(lander, case_a):
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(watchdog_s=0.05), armed=True)
    node.ingest(p["HipState"].frame_id, p["HipState"].encode((0.7, 0.0), 0), 0)
    node.update(0, monotonic_ns())
    assert node.state == Lifecycle.INACTIVE
    node.update(1, monotonic_ns() + int(0.2e9))
    assert (node.state.name, node.fault.name) == ("FAULT", "PEER_TIMEOUT")


def test_realtime_request_reports_each_privilege():
    """SCHED_FIFO and mlockall where permitted, a clear line where not (in a child process:
    the test runner itself must not become a real-time task)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", "from lander_rt.loop import request_realtime\n"
                          "print('\\n'.join(request_realtime(1)))"], capture_output=True, text=True, check=True,
                         cwd="/").stdout.splitlines()
    assert len(out) == 2
    assert out[0].startswith("SCHED_FIFO priority 1: granted") or "not permitted" in out[0]
    assert out[1].startswith("mlockall: memory locked") or "not permitted" in out[1]
