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

    def __init__(self, before, after, bus=0):
        from lander_rt.bus import Frame

        self.bus = bus
        self.p = default_protocol()
        codec = self.p["NodeChallenge"]
        frames = [codec.encode(values, k % 15) for k, values in enumerate([before, *after])]
        self._frame = lambda data: Frame(codec.frame_id, data, 0.0)
        self._pending = [frames[0]]
        self._after = frames[1:]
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
