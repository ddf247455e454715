"""The absolute-deadline loop and the node's logic without a bus (flight side only)."""
from __future__ import annotations

import time

import pytest

from lander_rt.core import Controller, Fault, Status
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
    frames = [p["HipState"].encode((0.7, 0.0, 1.0), 0), p["KneeState"].encode((0.7, 0.0, 1.0), 0),
              p["FootForce"].encode((100.0, 0.0, 1.0), 0)]
    for tick in range(5):
        for f, name in zip(frames, STATE_FRAMES):
            node.ingest(p[name].frame_id, p[name].encode(p[name].decode(f)[1], tick), tick)
        assert node.update(tick) == (0.0, 0.0)
        assert node.state == Lifecycle.INACTIVE
    node.request(Request.ARM)
    states = []
    for tick in range(5, 10):
        for name, values in (("HipState", (0.7, 0.0, 1.0)), ("KneeState", (0.7, 0.0, 1.0)),
                             ("FootForce", (100.0, 0.0, 1.0))):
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
    node.ingest(p["HipState"].frame_id, p["HipState"].encode((0.7, 0.0, 1.0), 0), 0)
    node.update(0, monotonic_ns())
    assert node.state == Lifecycle.INACTIVE
    node.update(1, monotonic_ns() + int(0.2e9))
    assert (node.state.name, node.fault.name) == ("FAULT", "PEER_TIMEOUT")


_REALTIME_CHILD = """
import ctypes, json, os
from lander_rt.loop import request_realtime
notes = request_realtime(1)
vm_lck_kb = int(next(l for l in open("/proc/self/status") if l.startswith("VmLck:")).split()[1])
policy = os.sched_getscheduler(0)
# What this process may do, asked again independently of lander_rt (after the request, so the
# answers cannot change the state it reported): normal scheduling back, then FIFO once more.
libc = ctypes.CDLL(None, use_errno=True)
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    fifo_allowed = True
except OSError:
    fifo_allowed = False
mlock_allowed = libc.mlockall(3) == 0
print(json.dumps({"notes": notes, "fifo": policy == os.SCHED_FIFO, "locked_kb": vm_lck_kb,
                  "fifo_allowed": fifo_allowed, "mlock_allowed": mlock_allowed}))
"""


def test_realtime_request_asks_for_each_privilege_and_says_what_it_got():
    """SCHED_FIFO and mlockall where permitted, a clear line where not, each line checked against
    the process's real state (in a child process: the test runner itself must not become a
    real-time task): a request that never asks would claim a privilege the process lacks, or
    say "not permitted" where the kernel permits it."""
    import json
    import subprocess
    import sys

    got = json.loads(subprocess.run([sys.executable, "-c", _REALTIME_CHILD], capture_output=True, text=True,
                                    check=True, cwd="/").stdout)
    fifo_note, mlock_note = got["notes"]
    if got["fifo_allowed"]:
        assert fifo_note == "SCHED_FIFO priority 1: granted" and got["fifo"]
    else:
        assert fifo_note.startswith("SCHED_FIFO not permitted (") and not got["fifo"]
    if got["mlock_allowed"]:
        assert mlock_note == "mlockall: memory locked" and got["locked_kb"] > 0
    else:
        assert mlock_note.startswith("mlockall not permitted (") and got["locked_kb"] == 0


def feed(node, p, tick, hip, knee, force):
    for name, values in (("HipState", hip), ("KneeState", knee), ("FootForce", force)):
        node.ingest(p[name].frame_id, p[name].encode((*values, 1.0), tick % 15), tick)  # Valid


def active_node(lander, gains, p):
    """An armed node fed ten ticks at the reference pose, at rest (ACTIVE from then on)."""
    node = ControllerNode(Controller(lander, gains), p, NodeSettings(), armed=True)
    ref = lander.controller.reference_pose
    for tick in range(10):
        feed(node, p, tick, (ref.hip_rad, 0.0), (ref.knee_rad, 0.0), (0.0, 0.0))
        node.update(tick)
    return node


def test_node_acts_on_the_cores_status_for_frames_inside_the_dbc_ranges(lander, case_a):
    """Both joints at 3.2 rad, rates 80 rad/s, 8 kN on the foot (every value inside its DBC
    range): the law saturates at the joint limit; the supervisor latches FAULT JOINT_LIMIT on the
    hold's tenth tick and the node commands zero torque from then on. The command frames carry
    the status bits of each tick, ControllerStatus their union."""
    p = default_protocol()
    node = active_node(lander, case_a, p)
    assert node.state == Lifecycle.ACTIVE
    commands = []
    for tick in range(10, 22):
        feed(node, p, tick, (3.2, 80.0), (3.2, 80.0), (8000.0, 0.0))
        tau = node.update(tick)
        commands.append(p["TorqueCommand"].decode(node.command_frame(tau))[1])
    assert (node.state, node.fault) == (Lifecycle.FAULT, Fault.JOINT_LIMIT)
    assert node.report.transitions[-1] == (19, "FAULT", "JOINT_LIMIT")  # beyond from tick 10: the 10th tick
    tau_hip, tau_knee, saturated, near_singular, joint_limit, nonfinite = commands[0]
    assert abs(tau_hip) == abs(tau_knee) == 10_000.0 and saturated == joint_limit == 1.0 and nonfinite == 0.0
    assert all(c[:2] == (0.0, 0.0) for c in commands[9:])
    state, fault, _, _, union, band = p["ControllerStatus"].decode(node.status_frame())[1]
    assert band == 0.0  # no schedule
    assert (state, fault) == (Lifecycle.FAULT, Fault.JOINT_LIMIT)
    assert int(union) & (Status.TORQUE_SATURATED | Status.JOINT_LIMIT) == Status.TORQUE_SATURATED | Status.JOINT_LIMIT
    assert p["ControllerStatus"].decode(node.status_frame())[1][4] == 0.0  # the union restarts each window


def test_requests_of_one_tick_apply_in_the_order_reset_disarm_arm(lander, case_a):
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(), armed=False)
    node.request(Request.DISARM)
    node.request(Request.ARM)
    node.update(0)
    assert node.supervisor._state.arm_requested == 1  # disarm, then arm


def test_supervisor_latches_a_nonfinite_law_at_once(lander, case_a):
    from lander_rt.core import Supervisor, TorqueResult

    ctl = Controller(lander, case_a)
    sup = Supervisor(lander.supervisor, ctl, armed=True)
    ok = TorqueResult(1.0, 2.0, 0)
    for _ in range(10):
        assert sup.step(ok, 0.7, 0.7, (0, 0, 0), True) in ((0.0, 0.0), (1.0, 2.0))
    assert sup.lifecycle == Lifecycle.ACTIVE
    assert sup.step(TorqueResult(0.0, 0.0, Status.NONFINITE_INPUT), 0.7, 0.7, (0, 0, 0), True) == (0.0, 0.0)
    assert (sup.lifecycle, sup.fault) == (Lifecycle.FAULT, Fault.NONFINITE)


def test_node_and_plant_settings_refuse_unbounded_waits():
    for bad in (float("inf"), float("nan"), 0.0, -1.0, 1e9):
        with pytest.raises(ValueError, match="peer_limit_s"):
            NodeSettings(peer_limit_s=bad)
        with pytest.raises(ValueError, match="watchdog_s"):
            NodeSettings(watchdog_s=bad)


def test_a_reset_restarts_the_watchdog_so_a_dead_plant_is_caught_again(lander, case_a):
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(watchdog_s=0.05), armed=True)
    feed(node, p, 0, (0.7, 0.0), (0.7, 0.0), (0.0, 0.0))
    node.update(0, monotonic_ns())
    node.update(1, monotonic_ns() + int(0.2e9))
    assert node.fault == Fault.PEER_TIMEOUT
    node.request(Request.RESET)
    node.update(2, monotonic_ns())
    assert node.state == Lifecycle.INACTIVE
    node.update(3, monotonic_ns() + int(0.2e9))  # still no plant
    assert (node.state, node.fault) == (Lifecycle.FAULT, Fault.PEER_TIMEOUT)


def test_a_peer_limit_shorter_than_the_watchdog_is_refused():
    with pytest.raises(ValueError, match="must not be shorter than watchdog_s"):
        NodeSettings(watchdog_s=0.1, peer_limit_s=0.05)


def command(p, node_or_challenge, request, counter=0) -> bytes:
    challenge = getattr(node_or_challenge, "challenge", node_or_challenge)
    return p["NodeCommand"].encode((request, challenge), counter)


def test_a_lifecycle_command_is_acted_on_only_with_the_current_challenge(lander, case_a):
    """A replayed RESET + ARM (issue 21: it cleared a latched JOINT_LIMIT and re-armed the node) is
    refused: each accepted command draws a new challenge, so a copy of one carries a stale one; so
    does a command from another run (another node's challenge), whatever its E2E counter."""
    p = default_protocol()
    node = active_node(lander, case_a, p)
    ref = lander.controller.reference_pose
    for tick in range(10, 20):  # beyond the knee's limit for the hold: FAULT JOINT_LIMIT, latched
        feed(node, p, tick, (3.2, 0.0), (3.2, 0.0), (0.0, 0.0))
        node.update(tick)
    assert (node.state, node.fault) == (Lifecycle.FAULT, Fault.JOINT_LIMIT)
    heard = node.challenge  # the ground's reset and arm, both with the challenge it heard
    node.ingest(p["NodeCommand"].frame_id, command(p, heard, 3, 0), 20)
    node.ingest(p["NodeCommand"].frame_id, command(p, heard, 1, 1), 20)
    feed(node, p, 20, (ref.hip_rad, 0.0), (ref.knee_rad, 0.0), (0.0, 0.0))
    node.update(20)
    assert node.state == Lifecycle.INACTIVE and node.report.refused_commands == 1  # the arm's challenge was used
    recorded = [command(p, heard, 3, 0), command(p, node, 1, 2)]  # what a recording of the bus holds
    node.ingest(p["NodeCommand"].frame_id, recorded[1], 21)  # the arm with the new challenge: accepted
    arm = recorded[1]
    for tick in range(21, 32):
        feed(node, p, tick, (ref.hip_rad, 0.0), (ref.knee_rad, 0.0), (0.0, 0.0))
        node.update(tick)
    assert node.state == Lifecycle.ACTIVE
    for tick in range(32, 42):
        feed(node, p, tick, (3.2, 0.0), (3.2, 0.0), (0.0, 0.0))
        node.update(tick)
    assert (node.state, node.fault) == (Lifecycle.FAULT, Fault.JOINT_LIMIT)
    # The recording replayed (counters 0 and 1, then its arm again), and a command from another
    # node's run: every one refused, the fault stays latched.
    other = ControllerNode(Controller(lander, case_a), p, NodeSettings(), armed=False)
    for k, frame in enumerate([*recorded, arm, command(p, other, 3, 5), command(p, other, 1, 6)]):
        node.ingest(p["NodeCommand"].frame_id, frame, 42 + k)
        feed(node, p, 42 + k, (ref.hip_rad, 0.0), (ref.knee_rad, 0.0), (0.0, 0.0))
        node.update(42 + k)
    assert (node.state, node.fault) == (Lifecycle.FAULT, Fault.JOINT_LIMIT)
    assert node.report.refused_commands == 6 and node.report.rejected.by_frame()["NodeCommand:not_fresh"] == 6
    # NodeChallenge says the challenge and the refusals, as the ground reads them.
    challenge, refused = p["NodeChallenge"].decode(node.challenge_frame())[1]
    assert (int(challenge), int(refused)) == (node.challenge, 6)
    # A refused frame does not take the alive counter the ground's next one carries: fresh, it is acted on.
    node.ingest(p["NodeCommand"].frame_id, command(p, node, 3, 0), 48)
    node.update(48)
    assert node.state == Lifecycle.INACTIVE


def test_a_sensor_frame_without_a_reading_keeps_the_sequence_but_not_its_values(lander, case_a):
    """Valid = 0 (a sensor that says it has no reading): counted not_valid, its values never taken, the
    input ages as if silent, and STALE_INPUT after the budget."""
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(), armed=True)
    for tick in range(12):
        feed(node, p, tick, (0.7, 0.0), (0.7, 0.0), (100.0, 0.0))
        node.update(tick)
    assert node.state == Lifecycle.ACTIVE
    before = node.links[0].law_inputs()
    for tick in range(12, 16):
        for name, values in (("HipState", (0.7, 0.0, 1.0)), ("KneeState", (0.7, 0.0, 1.0)),
                             ("FootForce", (900.0, 9.0, 0.0))):  # the force sensor: no reading
            node.ingest(p[name].frame_id, p[name].encode(values, tick % 15), tick)
        node.update(tick)
        assert node.links[0].law_inputs()[4:] == before[4:]  # the last valid force, never 900 N
    assert node.report.transitions[-1] == (15, "FAULT", "STALE_INPUT")  # 4 ticks old at tick 15
    assert node.report.rejected.by_frame() == {"FootForce:not_valid": 4} and node.report.lost == {}


def plant_status(p, tick, counter, end=0, held=0, timeout=0):
    return p["PlantStatus"].encode((1, timeout, tick, 0, end, 0, held), counter)


def test_a_plant_status_is_taken_only_while_its_tick_does_not_fall_back(lander, case_a):
    """PlantStatus's Tick is its freshness: a replayed EndOfRun from earlier (a smaller Tick) is refused;
    what the plant says of its command holds and timeouts reaches the node's report."""
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(), armed=True)
    old_end = plant_status(p, 100, 0, end=1)
    for k, (tick, held, timeout) in enumerate(((200, 2, 0), (300, 5, 1), (400, 0, 0), (500, 3, 1))):
        node.ingest(p["PlantStatus"].frame_id, plant_status(p, tick, k + 1, held=held, timeout=timeout), tick)
    node.ingest(p["PlantStatus"].frame_id, old_end, 501)
    assert not node.peer_ended and node.report.rejected.by_frame() == {"PlantStatus:not_fresh": 1}
    assert node.report.plant == {"held_ticks": 10, "command_timeouts": 2}
    node.ingest(p["PlantStatus"].frame_id, plant_status(p, 600, 6, end=1), 600)
    assert not node.peer_ended  # one EndOfRun could be a babbled frame that passed E2E
    node.ingest(p["PlantStatus"].frame_id, plant_status(p, 601, 7, end=0), 601)
    node.ingest(p["PlantStatus"].frame_id, plant_status(p, 602, 8, end=1), 602)
    assert not node.peer_ended  # not two in a row
    node.ingest(p["PlantStatus"].frame_id, plant_status(p, 603, 9, end=1), 603)
    assert node.peer_ended      # the plant's two at its end


def test_a_plant_in_the_other_mode_is_taken_from_two_plant_status_in_a_row(lander, case_a):
    """A real-time node hearing a lockstep plant (PlantStatus Mode 1) ends (plant_mode) instead of flying
    on frames it cannot take; one such frame (a babbled one) is not enough."""
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(), armed=True)
    lockstep_status = [p["PlantStatus"].encode((mode, 0, tick, 0, 0, 0, 0), tick) for tick, mode in
                       ((1, 1), (2, 0), (3, 1), (4, 1))]
    for k, frame in enumerate(lockstep_status):
        node.ingest(p["PlantStatus"].frame_id, frame, k)
        assert node.wrong_mode == (k == 3)


def test_a_leg_sample_is_the_one_order_the_frames_are_handed_to_the_law_in(lander, case_a):
    """Issue 22: the law's six inputs cross each boundary as one named type, in Controller.torque's order."""
    import inspect

    from lander_rt.core import Controller, LegSample
    from lander_rt.node import ControllerNode
    from lander_rt.protocol.codec import default_protocol

    assert list(inspect.signature(Controller.torque).parameters)[1:] == list(LegSample._fields)
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p)
    for name, values in (("HipState", (0.5, 1.5, 1.0)), ("KneeState", (-0.25, -2.5, 1.0)),
                         ("FootForce", (400.0, 20.0, 1.0))):
        node.ingest(p[name].frame_id, p[name].encode(values, 0), 0)
    sample = node.links[0].law_inputs()
    assert isinstance(sample, LegSample)
    assert sample == pytest.approx(LegSample(q1=0.5, q2=-0.25, dq1=1.5, dq2=-2.5, f_imp=400.0, f_f=20.0), abs=1e-5)
