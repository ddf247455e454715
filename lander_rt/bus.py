"""CAN transport: open a python-can bus, and move raw frames (id, data bytes) over it.

python-can opens, configures and filters every bus. The frame transports follow python-can's
own shape (``BusABC.recv`` over ``_recv_internal``): :class:`FrameIO` does the generic work
(recording, and the acceptance rule that only classic data frames with an 11-bit ID get
their ID through) and each transport fills two private hooks:

- :class:`BusFrameIO`: ``BusABC.send``/``recv``, any interface;
- :class:`SocketcanFrameIO`: the SocketCAN fast path, the bus's own raw socket and a
  precompiled ``struct`` (python-can's ``SocketcanBus`` exposes it), the hot path at 1 kHz;
- :class:`ReplayFrameIO`: frames from a recording (any python-can reader), at their pace;

and :class:`MultiFrameIO` serves several buses at once (a tripod: leg i on bus i).

Transports are context managers; recording uses python-can's writers (candump .log, .blf,
.asc, ...: ``can.Logger`` picks by extension). Frames here are bytes: the codec
(lander_rt.protocol.codec) gives them meaning.
"""
from __future__ import annotations

import collections
import errno
import logging
import select
import socket
import struct
import time
from typing import NamedTuple

import can

from lander_rt.errors import CommandError
from lander_rt.recording import read_recording

REJECTED_ID = -1  # the frame_id of a frame that is not a classic 11-bit data frame
EXTENDED, REMOTE, ERROR, FD, MALFORMED = 1, 2, 4, 8, 16  # what else a received frame may be (MALFORMED: what
# the transport could not decode, or an ID beyond 29 bits)


class Frame(NamedTuple):
    frame_id: int     # the 11-bit ID, or REJECTED_ID
    data: bytes
    timestamp: float  # s, the receiver's clock (wall time, as python-can's timestamps)


_new_tuple = tuple.__new__


class BusUnavailable(CommandError):
    """A bus that cannot be opened: one line saying why and what to use instead (exit 2)."""


def _not_a_half_built_bus(record: logging.LogRecord) -> bool:
    return record.msg != "%s was not properly shut down"


def open_bus(interface: str = "socketcan", channel: str = "vcan0", bitrate: int | None = None,
             **kwargs) -> can.BusABC:
    """A python-can bus (close it, or use it as a context manager). Own frames are not received.

    ``bitrate`` (bit/s) configures an adapter that takes it from its driver (pcan, kvaser, slcan,
    ...); a SocketCAN interface has its bit rate from ``ip link set can0 type can bitrate ...``
    (docs/can.md), and a virtual bus has none. BusUnavailable if it cannot be opened."""
    if bitrate is not None and interface not in ("socketcan", "virtual"):
        kwargs["bitrate"] = bitrate
    _check_options(interface, kwargs)
    try:
        try:
            bus = can.Bus(interface=interface, channel=channel, receive_own_messages=False, **kwargs)
            if interface == "udp_multicast":
                _drop_own_echoes(bus)
            return bus
        except BaseException:
            # Some interfaces (udp_multicast) fail after BusABC.__init__: the half-built bus would log
            # "was not properly shut down" when collected, which is no leak of ours.
            logging.getLogger("can.bus").addFilter(_not_a_half_built_bus)
            raise
    except can.CanInterfaceNotImplementedError as err:
        raise BusUnavailable(f"--interface {interface}: {err}") from None
    except (ValueError, TypeError, OverflowError, struct.error) as err:
        # python-can's own checks of an option (a port that is not a number, a hop limit below 0, ...)
        given = "".join(f" --bus-option {k}={v}" for k, v in kwargs.items() if k != "bitrate")
        raise BusUnavailable(f"--interface {interface} --channel {channel}{given}: python-can refused it: {err}") from None
    except (OSError, can.CanError) as err:
        if interface == "socketcan" and getattr(err, "errno", None) == errno.EAFNOSUPPORT:
            raise BusUnavailable(
                "this kernel has no SocketCAN (AF_CAN is not supported): for two processes on one machine use "
                "--interface udp_multicast (its channel a multicast group, e.g. 239.74.163.2; a tripod's three "
                "groups with --channels and --bus-option port=N), for one process --interface virtual; "
                "tools/vcan_vm.sh runs the vcan tests in a VM") from None
        reason = getattr(err, "strerror", None) or str(err)
        hint = {"socketcan": f" (bring it up: docs/can.md, e.g. ip link add dev {channel} type vcan; "
                             f"ip link set up {channel})",
                "udp_multicast": " (its channel is a multicast group, e.g. 239.74.163.2, and --bus-option port=N "
                                 "its port)"}.get(interface, "")
        raise BusUnavailable(f"--interface {interface} --channel {channel}: cannot open: {reason}{hint}") from None


def _check_options(interface: str, options: dict) -> None:
    """BusUnavailable for a --bus-option the interface does not take (python-can would ignore it)."""
    import inspect

    from can.interfaces import BACKENDS

    if not options or interface not in BACKENDS:
        return
    module, name = BACKENDS[interface]
    try:
        cls = getattr(__import__(module, fromlist=[name]), name)
    except ImportError:
        return  # its own error, when it is opened
    taken = {p for c in (cls, can.BusABC) for p in inspect.signature(c.__init__).parameters} - {"self", "kwargs", "args"}
    for fixed in ("channel", "interface", "receive_own_messages"):
        if fixed in options:
            raise BusUnavailable(f"--bus-option {fixed}: set by lander_rt itself (--channel, --interface; a "
                                 f"receiver never hears its own frames), not an option")
    unknown = sorted(set(options) - taken - {"bitrate"})
    if unknown:
        raise BusUnavailable(f"--bus-option {unknown[0]}: python-can's {interface} interface takes no such option; "
                             f"its options: {', '.join(sorted(taken - {'channel', 'receive_own_messages'}))}")


class FrameIO:
    """Frames in and out, recorded if asked. Subclasses fill _send_internal and _recv_internal."""

    records_received = True  # a recording holds both directions (a replay's input is one already)

    def __init__(self, record: str | None = None):
        self._logger = can.Logger(record) if record else None

    def _send_internal(self, frame_id: int, data: bytes) -> None:
        raise NotImplementedError

    def _recv_internal(self, timeout: float | None) -> tuple[int, bytes, float, int] | None:
        """(arbitration ID, data, timestamp, EXTENDED | REMOTE | ERROR flags) or None on timeout."""
        raise NotImplementedError

    def send(self, frame_id: int, data: bytes) -> None:
        self._send_internal(frame_id, data)
        if self._logger is not None:
            self._record(frame_id, data, time.time(), 0)

    def recv(self, timeout: float | None) -> Frame | None:
        """The next frame within timeout s (None: wait; 0: do not), or None."""
        got = self._recv_internal(timeout)
        if got is None:
            return None
        can_id, data, timestamp, flags = got
        if flags & MALFORMED:
            can_id = 0  # recorded as an error frame (its ID, if any, says nothing)
        if self._logger is not None and self.records_received:
            self._record(can_id, data, timestamp, flags)
        # tuple.__new__ skips NamedTuple's Python-level __new__: this runs for every frame at 1 kHz.
        return _new_tuple(Frame, (REJECTED_ID if flags else can_id, data, timestamp))

    def _record(self, can_id: int, data: bytes, timestamp: float, flags: int) -> None:
        self._logger.on_message_received(can.Message(
            timestamp=timestamp, arbitration_id=can_id, data=data, is_extended_id=bool(flags & EXTENDED),
            is_remote_frame=bool(flags & REMOTE), is_error_frame=bool(flags & (ERROR | MALFORMED)),
            is_fd=bool(flags & FD), channel=self.record_channel))

    def share_recording(self, logger, channel: str) -> None:
        """Record into another's logger (MultiFrameIO's: one file for every bus), each frame with this
        bus's channel; the logger is its owner's to stop."""
        self._logger, self.record_channel, self._owns_logger = logger, channel, False

    # One bus as bus 0 of the drivers' interface (MultiFrameIO is the same for several).
    def recv_any(self, timeout: float | None) -> tuple[int, Frame] | None:
        frame = self.recv(timeout)
        return None if frame is None else (0, frame)

    def send_on(self, bus: int, frame_id: int, data: bytes) -> None:
        if bus != 0:
            raise ValueError(f"bus {bus}: this transport has one bus (a tripod's node needs a MultiFrameIO)")
        self.send(frame_id, data)

    def close(self) -> None:
        if self._logger is not None:
            if self._owns_logger:
                self._logger.stop()
            self._logger = None
        bus, self.owned_bus = self.owned_bus, None
        if bus is not None:
            bus.shutdown()

    owned_bus: can.BusABC | None = None  # a bus this transport opened, shut down with it (open_frame_io)
    record_channel: str | None = None     # the channel a recording names its frames by (None: none)
    _owns_logger = True

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class BusFrameIO(FrameIO):
    """Frames over any python-can bus."""

    def __init__(self, bus: can.BusABC, record: str | None = None):
        super().__init__(record)
        self.bus = bus

    def _send_internal(self, frame_id: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    def _recv_internal(self, timeout):
        try:
            msg = self.bus.recv(timeout)
        except (can.CanOperationError, ValueError, TypeError, KeyError, OverflowError):
            # What the transport could not make into a message (a malformed UDP datagram on a
            # udp_multicast group, say): a frame that is not a classic data frame, counted and refused.
            return 0, b"", time.time(), MALFORMED
        if msg is None:
            return None
        try:
            return msg.arbitration_id, bytes(msg.data), float(msg.timestamp), _flags(msg)  # (recv zeroes a malformed ID)
        except (TypeError, ValueError, OverflowError):  # fields a CAN frame could not have (data None, ...)
            return 0, b"", time.time(), MALFORMED


ECHO_WINDOW = 256  # udp_multicast: frames sent whose echo is still awaited, at most


def _drop_own_echoes(bus: can.BusABC) -> None:
    """udp_multicast: a socket hears its own datagrams (multicast loopback, which the peers on this host
    need), which a CAN bus never gives its sender. Each message sent on ``bus`` (by whatever wraps it: a
    fault injector's frames too) is remembered until its echo comes back, and the echo is dropped."""
    pending: dict[tuple, int] = {}
    order: collections.deque = collections.deque()
    send, recv_internal = bus.send, bus._recv_internal

    def key(msg: can.Message) -> tuple:
        return (msg.arbitration_id, msg.is_extended_id, msg.is_remote_frame, msg.is_error_frame, msg.is_fd,
                bytes(msg.data))

    def forget(k: tuple) -> None:
        n = pending.get(k, 0)
        if n <= 1:
            pending.pop(k, None)
        else:
            pending[k] = n - 1

    def send_remembered(msg: can.Message, timeout: float | None = None) -> None:
        send(msg, timeout)
        k = key(msg)
        pending[k] = pending.get(k, 0) + 1
        order.append(k)
        if len(order) > ECHO_WINDOW:  # an echo that never came (a receive queue overflowed)
            forget(order.popleft())

    def recv_without_echoes(timeout: float | None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            msg, filtered = recv_internal(timeout)
            if msg is None or not pending:
                return msg, filtered
            k = key(msg)
            if k not in pending:
                return msg, filtered
            forget(k)  # its own frame, back
            order.remove(k)
            if deadline is not None:  # (at 0 the next frame already queued is still read)
                timeout = max(0.0, deadline - time.monotonic())

    bus.send = send_remembered
    bus._recv_internal = recv_without_echoes


_CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame: id, dlc, pad, data
_CAN_EFF_FLAG, _CAN_RTR_FLAG, _CAN_ERR_FLAG = 0x80000000, 0x40000000, 0x20000000


class SocketcanFrameIO(FrameIO):
    """The SocketCAN fast path: the bus's own raw socket, struct-packed frames."""

    def __init__(self, bus: can.BusABC, record: str | None = None):
        super().__init__(record)
        self.bus = bus
        self.sock: socket.socket = bus.socket
        self._poll = select.poll()
        self._poll.register(self.sock, select.POLLIN)

    def _send_internal(self, frame_id: int, data: bytes) -> None:
        self.sock.send(_CAN_FRAME.pack(frame_id, len(data), data))

    def _recv_internal(self, timeout):
        # A frame already queued is read without a poll (one syscall on the 1 kHz drain);
        # poll only to wait.
        try:
            raw = self.sock.recv(16, socket.MSG_DONTWAIT)
        except BlockingIOError:
            if timeout == 0.0 or not self._poll.poll(-1 if timeout is None else max(1, int(timeout * 1000))):
                return None
            raw = self.sock.recv(16)
        can_id, dlc, data = _CAN_FRAME.unpack(raw)
        flags = 0
        if can_id & (_CAN_EFF_FLAG | _CAN_RTR_FLAG | _CAN_ERR_FLAG):
            flags = ((EXTENDED if can_id & _CAN_EFF_FLAG else 0) | (REMOTE if can_id & _CAN_RTR_FLAG else 0)
                     | (ERROR if can_id & _CAN_ERR_FLAG else 0))
        return can_id & 0x1FFFFFFF, data[:dlc], time.time(), flags


class MultiFrameIO:
    """Several buses as one transport (a tripod: leg i on bus i): ``recv_any`` gives (bus, frame)
    from whichever bus has one, ``send_on`` sends on one. On SocketCAN (every bus's raw socket)
    one ``poll`` waits on all the sockets at once; elsewhere each bus is polled in turn, waiting
    with ``select`` where every bus has a file descriptor (python-can's ``fileno``) and in short
    sleeps where not (the virtual bus). The buses are read round robin from the one after the
    last that gave a frame, so that a busy bus does not starve the others. ``record``: one file
    for every bus, each frame with its bus's channel."""

    def __init__(self, ios: list[FrameIO], channels: list[str], record: str | None = None,
                 buses: list[can.BusABC] = ()):
        self.ios = ios
        self._buses = list(buses)  # shut down on close (open_buses opened them)
        self._logger = can.Logger(record) if record else None
        if self._logger is not None:  # each bus's transport records, as one bus's does, into one file
            for io, channel in zip(ios, channels):
                io.share_recording(self._logger, channel)
        self._next = 0
        socks = [getattr(io, "sock", None) for io in ios]
        self._poll = None
        if all(isinstance(io, SocketcanFrameIO) for io in ios):
            self._poll = select.poll()
            for sock in socks:
                self._poll.register(sock, select.POLLIN)
        self._fds = None
        if self._poll is None:
            try:
                self._fds = [io.bus.fileno() for io in ios]
            except (AttributeError, NotImplementedError, OSError):
                self._fds = None
            if self._fds is not None and any(not isinstance(fd, int) or fd < 0 for fd in self._fds):
                self._fds = None

    def send_on(self, bus: int, frame_id: int, data: bytes) -> None:
        self.ios[bus].send(frame_id, data)

    def _take(self) -> tuple[int, Frame] | None:
        n = len(self.ios)
        for k in range(n):
            bus = (self._next + k) % n
            frame = self.ios[bus].recv(0.0)
            if frame is not None:
                self._next = (bus + 1) % n
                return bus, frame
        return None

    def recv_any(self, timeout: float | None) -> tuple[int, Frame] | None:
        """The next frame on any bus within timeout s (None: wait; 0: do not), as (bus, frame)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            got = self._take()
            if got is not None:
                return got
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0.0:
                return None
            if self._poll is not None:
                self._poll.poll(-1 if left is None else max(1, int(left * 1000)))
            elif self._fds is not None:
                select.select(self._fds, [], [], left)
            else:
                time.sleep(0.0002 if left is None else min(left, 0.0002))

    def close(self) -> None:
        for io in self.ios:
            io.close()
        if self._logger is not None:
            self._logger.stop()
            self._logger = None
        while self._buses:
            self._buses.pop().shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_frame_io(interface: str, channel: str, bitrate: int | None = None, record: str | None = None,
                  fast: bool = True, **kwargs) -> FrameIO:
    """One bus opened (open_bus) and its fastest FrameIO, which shuts it down when closed."""
    bus = open_bus(interface, channel, bitrate, **kwargs)
    try:
        io = frame_io(bus, record, fast)
    except BaseException:
        bus.shutdown()
        raise
    io.owned_bus = bus
    return io


UDP_MULTICAST_PORT = 43113  # python-can's default port for udp_multicast


def free_udp_base_port(n: int = 1) -> int:
    """A port P with P .. P + n - 1 free for UDP now (udp_multicast's bus i uses P + i); OSError if
    none is found."""
    for _ in range(50):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("", 0))
            base = s.getsockname()[1]
        socks: list[socket.socket] = []
        try:
            for port in range(base + 1, base + n):
                socks.append(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
                socks[-1].bind(("", port))
            return base
        except OSError:
            continue
        finally:
            for sock in socks:
                sock.close()
    raise OSError(f"no {n} consecutive free UDP ports")


def open_buses(interface: str, channels: list[str], bitrate: int | None = None, record: str | None = None,
               fast: bool = True, **kwargs) -> MultiFrameIO:
    """Bus i on channels[i] (a tripod: leg i on bus i) as one MultiFrameIO, which shuts them down
    when closed. On udp_multicast bus i uses port P + i (P: the port option, else python-can's
    43113): a socket bound to a port hears every group joined on that port, so buses on one port
    would hear each other. BusUnavailable if one cannot be opened (those opened are shut down)."""
    if len(set(channels)) != len(channels):
        raise BusUnavailable(f"--channels {','.join(channels)}: each bus needs its own channel")
    base = None
    if interface == "udp_multicast":
        port = kwargs.get("port", UDP_MULTICAST_PORT)
        if not (isinstance(port, int) and 1 <= port <= 65535 - (len(channels) - 1)):
            raise BusUnavailable(f"--bus-option port={port}: udp_multicast's bus i uses port P + i, so P must be "
                                 f"an integer from 1 to {65535 - (len(channels) - 1)}")
        base = port
    buses: list[can.BusABC] = []
    try:
        for i, channel in enumerate(channels):
            options = dict(kwargs)
            if base is not None:
                options["port"] = base + i
            try:
                buses.append(open_bus(interface, channel, bitrate, **options))
            except BusUnavailable as err:
                raise BusUnavailable(f"bus {i} of --channels {','.join(channels)}: {err}") from None
        return MultiFrameIO([frame_io(bus, fast=fast) for bus in buses], list(channels), record, buses)
    except BaseException:
        for bus in buses:
            bus.shutdown()
        raise


def _flags(msg: can.Message) -> int:
    """What makes a message other than a classic 11-bit data frame (a CAN FD frame included: the DBC's
    frames are classic CAN; python-can's udp_multicast carries FD frames by default)."""
    flags = ((EXTENDED if msg.is_extended_id else 0) | (REMOTE if msg.is_remote_frame else 0)
             | (ERROR if msg.is_error_frame else 0) | (FD if msg.is_fd else 0))
    # A transport that decodes what it receives (udp_multicast's msgpack) may give an ID that is a float
    # or flags that are not booleans: not a frame a CAN controller could receive.
    well_formed = (type(msg.arbitration_id) is int and type(msg.is_extended_id) is bool  # (no generator: 1 kHz)
                   and type(msg.is_remote_frame) is bool and type(msg.is_error_frame) is bool
                   and type(msg.is_fd) is bool)
    if not well_formed or (not flags and not 0 <= msg.arbitration_id <= 0x7FF):
        flags = MALFORMED
    return flags


def frame_io(bus: can.BusABC, record: str | None = None, fast: bool = True) -> FrameIO:
    """The fastest FrameIO for a bus: the raw socket on SocketCAN, the generic path elsewhere."""
    if fast and getattr(bus, "socket", None) is not None and type(bus).__name__ == "SocketcanBus":
        return SocketcanFrameIO(bus, record)
    return BusFrameIO(bus, record)


class ReplayFrameIO(FrameIO):
    """Frames from a recording (any python-can reader), released at their recorded pace.

    recv() returns the next recorded frame once its time offset has elapsed on the
    monotonic clock (at once with realtime=False); send() drops the node's answers
    (recording them if asked: the recording of a replay holds the answers only).

    ``own_ids``: the IDs the replaying receiver sends itself (a recording of the bus holds its
    earlier self's frames): never given back, as a bus does not give a sender its own frames.
    ``barrier_ids`` (lockstep): a recorded frame with one of these IDs is where the recorded sender
    answered; the frames after it are held back until this receiver has sent a frame with an ID of
    ``release_ids`` (its own answer, or its asking for more), so a lockstep replay sees, tick by
    tick, what had arrived before each answer.
    """

    records_received = False

    def __init__(self, path: str, record: str | None = None, realtime: bool = True,
                 own_ids: frozenset[int] = frozenset(), barrier_ids: frozenset[int] = frozenset(),
                 release_ids: frozenset[int] = frozenset()):
        recording = read_recording(path)  # RecordingError, before anything is opened, if there is none
        super().__init__(record)
        self.warnings = recording.warnings  # what could not be read (a truncated file): said, not hidden
        self._messages = recording.messages
        self._next = 0
        self._realtime = realtime
        self._own = own_ids | barrier_ids
        self._barriers = barrier_ids
        self._releases = release_ids | barrier_ids
        self._answers = 0  # answers sent and not yet matched by a recorded barrier
        self._blocked = False  # held at a recorded barrier, waiting for an answer
        self._last_answer: tuple | None = None  # the last recorded barrier passed ...
        self._peer_since = False                # ... and whether a peer's frame came after it
        self._t0_rec = self._messages[0].timestamp if self._messages else 0.0
        self._t0 = time.monotonic()

    @property
    def exhausted(self) -> bool:
        return self._next >= len(self._messages)

    def _send_internal(self, frame_id: int, data: bytes) -> None:
        if frame_id in self._barriers:  # its answer (a command): the recorded one's frames follow
            self._answers += 1
        elif frame_id in self._releases and self._blocked and not self._answers:
            # its asking for more while held at a recorded answer it has not matched (the recorded node
            # sent its command again): one release, never banked (a bank would run the replay ahead)
            self._answers = 1

    def _recv_internal(self, timeout):
        while not self.exhausted and self._messages[self._next].arbitration_id in self._own:
            m = self._messages[self._next]
            if m.arbitration_id in self._barriers:
                answer = (m.arbitration_id, bytes(m.data))
                echo = answer == self._last_answer and not self._peer_since
                # (a recording made on udp_multicast before its echo was dropped holds each frame the
                # recorded node sent twice, with none of the peer's between: one answer)
                if not echo:
                    if not self._answers:  # the recorded answer: nothing after it until this receiver answers
                        self._blocked = True
                        if timeout:
                            time.sleep(min(timeout, 0.001))
                        return None
                    self._answers -= 1
                    self._last_answer, self._peer_since = answer, False
            self._blocked = False
            self._next += 1
        if self.exhausted:
            if timeout:
                time.sleep(timeout)
            return None
        msg = self._messages[self._next]
        if self._realtime:
            wait = msg.timestamp - self._t0_rec - (time.monotonic() - self._t0)
            if wait > 0:
                if timeout is not None and wait > timeout:
                    if timeout:
                        time.sleep(timeout)
                    return None
                time.sleep(wait)
        self._next += 1
        self._peer_since = True
        return msg.arbitration_id, bytes(msg.data), time.time(), _flags(msg)
