"""What a hostile bus can put on a transport that is not a CAN frame (the second hostile trial of
issue 21): a malformed datagram on a udp_multicast group, a CAN FD frame, a sender's own frames
coming back to it (multicast loopback), a second sender of the node's own IDs."""
from __future__ import annotations

import socket

import can
import pytest

from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.node import ControllerNode
from lander_rt.protocol.codec import default_protocol
from lander_rt.recording import read_recording

GROUP = "239.74.163.77"


@pytest.fixture
def pair(tmp_path):
    """Two udp_multicast transports on one group (a node's and a peer's), the node's recorded."""
    port = canbus.free_udp_base_port(1)
    node = canbus.open_frame_io("udp_multicast", GROUP, port=port, record=str(tmp_path / "node.log"))
    peer = canbus.open_frame_io("udp_multicast", GROUP, port=port)
    yield node, peer, port
    node.close()
    peer.close()


def _next(io, timeout=2.0):
    frame = io.recv(timeout)
    assert frame is not None
    return frame


@pytest.mark.parametrize("datagram", [b"\xff\x00garbage", b"", b"\x81\xa1a\x01"], ids=["junk", "empty", "a_map"])
def test_a_malformed_datagram_is_a_refused_frame_and_the_next_one_still_comes(pair, datagram):
    node, peer, port = pair
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        s.sendto(datagram, (GROUP, port))
    peer.send(0x210, bytes(8))
    assert _next(node).frame_id == canbus.REJECTED_ID  # counted by its receiver, never acted on
    assert _next(node)[:2] == (0x210, bytes(8))


@pytest.mark.parametrize("fields", [
    {"arbitration_id": 80.0, "is_extended_id": False, "dlc": 8},     # an ID that is a float
    {"arbitration_id": 80, "is_extended_id": "", "dlc": 8},          # a flag that is not a boolean
    {"arbitration_id": 80, "is_extended_id": False, "dlc": 8, "data": None},
], ids=["float_id", "string_flag", "no_data"])
def test_a_datagram_no_can_controller_could_receive_is_refused_and_never_recorded_as_a_frame(pair, fields, tmp_path):
    import msgpack

    node, peer, port = pair
    message = {"timestamp": 0.0, "data": bytes(8), **fields}
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
        s.sendto(msgpack.packb(message, use_bin_type=True), (GROUP, port))
    assert _next(node).frame_id == canbus.REJECTED_ID
    node.close()  # the recording is written whole: an error frame for it
    assert [m.is_error_frame for m in can.LogReader(str(tmp_path / "node.log"))] == [True]


def test_a_can_fd_frame_is_refused_as_not_a_classic_frame(pair):
    node, peer, _ = pair
    peer.owned_bus.send(can.Message(arbitration_id=0x711, data=bytes(8), is_extended_id=False, is_fd=True,
                                    bitrate_switch=True))
    assert _next(node).frame_id == canbus.REJECTED_ID


def test_a_senders_own_frames_do_not_come_back_to_it_nor_into_its_recording(pair, tmp_path):
    node, peer, _ = pair
    for k in range(3):
        node.send(0x100, bytes([k]) * 8)
    assert [_next(peer)[:2] for _ in range(3)] == [(0x100, bytes([k]) * 8) for k in range(3)]
    peer.send(0x100, bytes([7]) * 8)   # the same ID from another sender does come
    assert _next(node)[:2] == (0x100, bytes([7]) * 8)
    assert node.recv(0.2) is None
    node.close()
    sent = [(m.arbitration_id, bytes(m.data)) for m in read_recording(str(tmp_path / "node.log")).messages]
    assert sent == [(0x100, bytes([k]) * 8) for k in range(3)] + [(0x100, bytes([7]) * 8)]  # each once


def test_the_nodes_own_ids_from_another_sender_are_counted_foreign(lander, case_a):
    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p)
    for name in ("TorqueCommand", "ControllerStatus", "NodeChallenge", "TickRequest"):
        node.ingest(p[name].frame_id, bytes(8), 0)
    assert node.report.rejected.by_frame() == {"ControllerStatus:foreign": 1, "NodeChallenge:foreign": 1,
                                               "TickRequest:foreign": 1, "TorqueCommand:foreign": 1}


class _Node:
    """A node's NodeChallenge frames as a ground station hears them: (challenge, refused) before the
    command, then those the script gives after it; silence after that."""

    def __init__(self, before, after, bus=0, listened=()):
        from lander_rt.bus import Frame

        self.bus = bus
        self.p = default_protocol()
        codec = self.p["NodeChallenge"]
        frames = [codec.encode(values, k % 15) for k, values in enumerate([before, *listened, *after])]
        self._frame = lambda data: Frame(codec.frame_id, data, 0.0)
        self._pending = frames[:1 + len(listened)]     # heard before the command is sent
        self._after = frames[1 + len(listened):]
        self.sent = []

    def send_on(self, bus, frame_id, data):
        self.sent.append((bus, frame_id, data))
        self._pending.extend(self._after)

    def recv_any(self, timeout):
        import time

        if self._pending:
            return self.bus, self._frame(self._pending.pop(0))
        time.sleep(timeout or 0.0)
        return None


@pytest.mark.parametrize("after, accepted", [
    ([(2, 0), (2, 0)], True),              # a new challenge and nothing refused
    ([(1, 1)], False),                     # refused
    ([(2, 0), (2, 1)], False),             # another station's command took the challenge first; this one refused
])
def test_a_ground_command_is_accepted_only_if_the_node_refused_nothing_after_it(after, accepted):
    from lander_rt.protocol.commanding import send_request

    node = _Node((1, 0), after)
    outcome = send_request(node, node.p, "arm", timeout_s=1.0)
    assert len(node.sent) == 1 and outcome.accepted is accepted, outcome


def test_a_lockstep_replay_is_held_at_each_recorded_answer_and_never_runs_ahead(tmp_path):
    """The recorded node's command holds back what follows it until the replaying node answers; its
    echo (a recording made on udp_multicast before the echo was dropped) is one answer; a command the
    recorded node sent again is passed when the replaying node asks (TickRequest), and an ask while
    not held is not banked."""
    from lander_rt.bus import ReplayFrameIO

    path = tmp_path / "rec.log"
    writer = can.Logger(str(path))
    frames = [(0x200, b"a"), (0x100, b"c1"), (0x100, b"c1"), (0x200, b"b"), (0x100, b"c2"), (0x711, b"st"),
              (0x100, b"c2"), (0x200, b"c"), (0x100, b"c3"), (0x200, b"d")]
    for k, (frame_id, data) in enumerate(frames):
        writer.on_message_received(can.Message(timestamp=float(k), arbitration_id=frame_id, data=data,
                                               is_extended_id=False, channel="vcan0"))
    writer.stop()
    io = ReplayFrameIO(str(path), realtime=False, own_ids=frozenset({0x100, 0x713}), barrier_ids=frozenset({0x100}),
                       release_ids=frozenset({0x713}))
    got = lambda: (f := io.recv(0.0)) and f.data  # noqa: E731
    assert got() == b"a" and got() is None            # held at c1
    io.send(0x713, b"")                                # an ask while held and owed nothing: passes c1 ...
    io.send(0x713, b"")                                # ... once (not banked)
    assert got() == b"b" and got() is None            # c1's echo was no second answer; held at c2
    io.send(0x100, b"x")
    assert got() == b"st" and got() is None           # held at c2 sent again (after the peer's frame)
    io.send(0x713, b"")
    assert got() == b"c" and got() is None            # held at c3: the asks banked nothing
    io.send(0x100, b"y")
    assert got() == b"d"


def test_a_ground_command_goes_out_on_the_bus_the_node_was_heard_on():
    from lander_rt.protocol.commanding import send_request

    node = _Node((1, 0), [(2, 0), (2, 0)], bus=1)  # a tripod's node heard on bus 1 only
    assert send_request(node, node.p, "arm", timeout_s=1.0).accepted and node.sent[0][0] == 1


def test_a_second_plant_in_lockstep_is_conflicting_and_three_ticks_of_it_end_the_run(lander, case_a):
    """Two plants answer on one bus (or a tripod's recording replayed as one bus): each tick brings two
    valid frames of each kind with different contents. The first closes the tick, the other is counted
    ``conflicting`` (an exact copy stays ``repeated``), and SECOND_SENDER_TICKS ticks in a row of it set
    ``second_plant``; one conflicting tick (babble that passed the CRC) does not."""
    from lander_rt.node import SECOND_SENDER_TICKS
    from lander_rt.protocol import e2e

    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p)
    node.lockstep = True
    hip = p["HipState"]

    def frame(tick, q1):
        return hip.encode((q1, 0.0, 1.0), tick, e2e.tick_epoch(tick))

    assert node.ingest(hip.frame_id, frame(0, 0.5), 0) == "HipState"
    node.ingest(hip.frame_id, frame(0, 0.5), 0)                    # the same frame again: repeated
    node.ingest(hip.frame_id, frame(0, 0.6), 0)                    # another plant's: conflicting, one tick
    assert node.report.rejected.by_frame() == {"HipState:conflicting": 1, "HipState:repeated": 1}
    assert not node.second_plant and node.links[0].kinds["HipState"].values[0] == pytest.approx(0.5, abs=1e-3)
    for tick in range(2, 2 + SECOND_SENDER_TICKS):                 # (tick 1 brings none: the streak starts again)
        assert node.ingest(hip.frame_id, frame(tick, 0.5), tick) == "HipState"
        assert not node.second_plant
        node.ingest(hip.frame_id, frame(tick, 0.7), tick)
    assert node.second_plant


@pytest.mark.parametrize("listened, why", [
    ([(1, 0), (1, 0)], None),                      # one node's challenge, steady: sent
    ([(1, 0), (5, 0)], "challenge changed"),       # a replayed stream, or another station's command
    ([(1, 3), (1, 0)], "Refused count fell"),      # a node's Refused never falls
])
def test_a_ground_command_is_sent_only_after_one_nodes_challenge_held_steady(listened, why):
    """Issue 21's third hostile round (#23, #24): replayed or forged NodeChallenge frames beside a node
    made the station say "refused by the node" when the node refused nothing, or "accepted" with no
    node at all. It listens first: a challenge that changes with no command sent, or a Refused count
    that falls, is not one node's."""
    from lander_rt.protocol.commanding import send_request

    node = _Node((1, 0), [(2, 0), (2, 0)], listened=listened)
    outcome = send_request(node, node.p, "arm", timeout_s=1.0)
    if why is None:
        assert outcome.accepted and len(node.sent) == 1
    else:
        assert not outcome.accepted and not node.sent and why in outcome.detail, outcome


def test_a_refused_count_that_falls_after_the_command_is_no_answer():
    from lander_rt.protocol.commanding import send_request

    node = _Node((1, 4), [(1, 2)])
    outcome = send_request(node, node.p, "arm", timeout_s=1.0)
    assert not outcome.accepted and "fell from 4 to 2" in outcome.detail, outcome


def test_a_recording_whose_reader_needs_a_missing_package_says_which(tmp_path, monkeypatch):
    """Issue 21's third round (#37): a .mf4 replay without asammdf was a message cut mid-word."""
    from lander_rt import recording

    monkeypatch.setitem(recording._MISSING_DEPENDENCY, ".mf4", lambda: True)
    path = tmp_path / "run.mf4"
    path.write_bytes(b"\x00" * 64)
    with pytest.raises(recording.RecordingError) as err:
        read_recording(path)
    assert "needs the asammdf package" in str(err.value) and ".mf4" not in str(err.value).split("recordings are")[1]


def test_a_lockstep_node_whose_plant_steps_with_another_node_ends_at_its_peer_limit(lander, case_a):
    """Issue 21's third round (#58): a second lockstep node on a bus whose plant steps with the first
    hears only frames of other ticks (refused). It waited for a plant forever; now the peer limit runs
    from the first plant frame refused, and the node says it heard them."""
    import time

    from lander_rt.bus import Frame
    from lander_rt.node import NodeSettings, run_lockstep
    from lander_rt.protocol import e2e

    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(peer_limit_s=0.3, watchdog_s=0.1), armed=True)
    hip = p["HipState"]

    class OtherNodesPlant:  # frames of ticks far ahead of this node's (another epoch): all refused
        tick = 500

        def send_on(self, bus, frame_id, data):
            pass

        def recv_any(self, timeout):
            self.tick += 1
            time.sleep(0.001)
            return 0, Frame(hip.frame_id, hip.encode((0.1, 0.0, 1.0), self.tick, e2e.tick_epoch(self.tick)), 0.0)

    started = time.monotonic()
    report = run_lockstep(node, OtherNodesPlant(), 1000, stop=lambda: time.monotonic() - started > 5.0)
    assert report.ended_by == "peer_limit"
    assert node.links[0].refused_since_valid > 0 and report.rejected.total == node.links[0].refused_since_valid


def test_a_lockstep_node_ends_at_once_on_an_end_of_run_that_came_after_its_tick(lander, case_a):
    """Issue 21's third round (#16): a plant stopped by SIGINT sends EndOfRun twice; taken with the frames
    already here after the tick closed, it ended the node only at its peer limit (12 s with --peer-limit
    12). Now at the next tick's start."""
    import time

    from lander_rt.bus import Frame
    from lander_rt.node import NodeSettings, run_lockstep
    from lander_rt.protocol import e2e

    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p, NodeSettings(peer_limit_s=5.0, watchdog_s=0.1), armed=True)
    status = p["PlantStatus"]

    def plant_status(counter):
        named = {"Mode": 1.0, "EndOfRun": 1.0}
        return status.encode([named.get(s.name, 0.0) for s in status.signals], counter)

    states = [p[n].encode((0.1, 0.0, 1.0), 0, e2e.tick_epoch(0)) for n in ("HipState", "KneeState")]
    states.append(p["FootForce"].encode((0.0, 0.0, 1.0), 0, e2e.tick_epoch(0)))
    script = [(p[n].frame_id, d) for n, d in zip(("HipState", "KneeState", "FootForce"), states)]
    script += [(status.frame_id, plant_status(0)), (status.frame_id, plant_status(1))]

    class StoppedPlant:
        def send_on(self, bus, frame_id, data):
            pass

        def recv_any(self, timeout):
            if script:
                frame_id, data = script.pop(0)
                return 0, Frame(frame_id, data, 0.0)
            time.sleep(timeout or 0.0)
            return None

    started = time.monotonic()
    report = run_lockstep(node, StoppedPlant(), 1000, stop=lambda: time.monotonic() - started > 8.0)
    assert report.ended_by == "end_of_run" and report.ticks == 1 and time.monotonic() - started < 2.0
