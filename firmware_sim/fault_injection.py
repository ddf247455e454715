"""A seeded fault injector on a python-can bus: what a faulty bus, sender or peer would do.

:class:`FaultInjectingBus` wraps any python-can bus (virtual, udp_multicast, SocketCAN): the
frames its owner sends pass through it and some of them are dropped, delayed, duplicated,
reordered, bit-flipped, cut short, sent with a stuck counter, drowned in babble or silenced,
or the whole peer freezes; everything it does is logged (:attr:`FaultInjectingBus.log`), so that
a test can check that every fault was detected and counted under its reason.

In lockstep a tick is closed by the arrival of one frame of each kind (lander_rt/node.py), so
the injector never withholds a frame there: a dropped or silenced frame is replaced by one whose
CRC is broken (counted as ``crc``, and the next valid frame as lost in sequence); a delay holds
a frame back in wall-clock time only and must change nothing; the frames babble and duplicates
add follow the frame they accompany, and never the last frame of a tick's burst (``burst_last``),
nor is that one held back for a reorder: a frame after it would fall into the next tick. Frames
are truly withheld in real time only, where the frozen peer is also possible. CRC-8 (polynomial 0x1D) detects every 1- or 2-bit flip of an
8-byte frame; a truly random payload carries a valid CRC with probability 1/256, which is why a
babbling payload that happens to is redrawn.
"""
from __future__ import annotations

import enum
import random
import time
from dataclasses import dataclass, field

import can

from lander_rt.protocol import e2e
from lander_rt.protocol.codec import Protocol
from lander_rt.protocol.rejection import Rejection


class FaultClass(str, enum.Enum):
    DROP = "drop"                    # lockstep: broken CRC; real time: withheld
    DELAY = "delay"                  # held back delay_s in wall-clock time
    DUPLICATE = "duplicate"          # sent twice
    REORDER = "reorder"              # sent after the next frame
    FLIP1 = "flip1"                  # one bit flipped
    FLIP2 = "flip2"                  # two bits flipped
    WRONG_LENGTH = "wrong_length"    # the last byte cut off
    STUCK_COUNTER = "stuck_counter"  # sent with the previous frame's alive counter (and a valid CRC)
    BABBLE = "babble"                # followed by babble_frames frames of random payload, CRC broken
    SILENCE = "silence"              # this and the next silence_frames - 1 frames of each target ID
    FROZEN = "frozen"                # real time only: the sender falls silent for good


# What a receiver must count for each fault class in lockstep (per frame on the bus), None: nothing
# (a delay, or a reorder of two frames of different kinds, each with its own counter).
COUNTED_AS = {
    FaultClass.DROP: Rejection.CRC, FaultClass.FLIP1: Rejection.CRC, FaultClass.FLIP2: Rejection.CRC,
    FaultClass.WRONG_LENGTH: Rejection.LENGTH, FaultClass.DUPLICATE: Rejection.REPEATED,
    FaultClass.STUCK_COUNTER: Rejection.REPEATED, FaultClass.BABBLE: Rejection.CRC,
    FaultClass.SILENCE: Rejection.CRC, FaultClass.DELAY: None, FaultClass.REORDER: None,
    FaultClass.FROZEN: None,
}


@dataclass
class FaultPlan:
    """Which frames get which fault: ``schedule`` (the index of a frame among those of the target
    IDs -> its fault) and, for the frames not scheduled, a random draw with probability ``rate``
    among ``classes``. A fault that cannot apply (in lockstep: FROZEN, and REORDER, DUPLICATE or
    BABBLE of the last frame of a tick's burst) is not injected."""

    targets: tuple[str, ...]                          # frame names the faults hit
    schedule: dict[int, FaultClass] = field(default_factory=dict)
    rate: float = 0.0
    classes: tuple[FaultClass, ...] = tuple(FaultClass)
    delay_s: float = 0.5
    babble_frames: int = 10
    silence_frames: int | tuple[int, ...] = 5         # per target ID (lockstep), or ms (real time); a tuple: drawn
    burst_last: tuple[str, ...] = ()                  # lockstep: a tick's last frame (nothing after it)
    min_gap: int = 0                                  # target frames without a new fault after one


@dataclass(frozen=True)
class Injected:
    """One entry of the injector's log."""

    index: int              # the frame's index among the target frames sent
    frame: str              # its DBC name
    fault: FaultClass
    on_bus: int = 1         # frames the fault put on the bus that a receiver must count
    counted_as: Rejection | None = None
    length: int = 1         # a silence: its frames of each target ID (lockstep) or ms (real time) at the
                            # frame that starts it, 0 at the frames it silences after that


class FaultInjectingBus(can.BusABC):
    """A python-can bus whose sent frames suffer the faults of a plan, seeded and logged."""

    def __init__(self, bus: can.BusABC, protocol: Protocol, plan: FaultPlan, seed: int = 0, lockstep: bool = True):
        super().__init__(channel=getattr(bus, "channel_info", "faults"))
        self.bus = bus
        self.plan = plan
        self.lockstep = lockstep
        self.rng = random.Random(seed)
        self.log: list[Injected] = []
        self._names = {protocol[n].frame_id: n for n in plan.targets}
        self._burst_last = {protocol[n].frame_id for n in plan.burst_last}
        self._index = 0
        self._quiet_until = 0                    # no drawn fault before this target frame index
        self._silence_length = 0
        self._last_counter: dict[int, int] = {}
        self._silent: dict[int, int] = {}        # lockstep: frame ID -> frames left silent
        self._silent_until = 0.0                 # real time: monotonic s
        self._frozen = False
        self._held: can.Message | None = None    # a frame reordered after the next one
        self._delayed: list[tuple[float, can.Message]] = []  # real time: (release at, frame)

    # ------------------------------------------------------------------ python-can
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._release_delayed()
        self._send(msg)
        if self._held is not None and self._held is not msg:  # a reordered frame follows the next one
            held, self._held = self._held, None
            self._put(held)

    def _send(self, msg: can.Message) -> None:
        name = self._names.get(msg.arbitration_id)
        if name is None:
            self._put(msg)
            return
        index, self._index = self._index, self._index + 1
        data = bytes(msg.data)
        counter = data[1] & 0x0F if len(data) > 1 else 0
        previous = self._last_counter.get(msg.arbitration_id)
        self._last_counter[msg.arbitration_id] = counter
        if self._frozen:
            return
        if self._silenced(msg, name, index):
            return
        fault = self.plan.schedule.get(index)
        if fault is None and self.plan.rate and index >= self._quiet_until and self.rng.random() < self.plan.rate:
            fault = self.rng.choice(self.plan.classes)
        if fault is None or not self._applies(fault, msg) or (fault == FaultClass.STUCK_COUNTER and previous is None):
            self._put(msg)
        else:
            self._inject(fault, msg, name, index, previous)
            self._quiet_until = index + self.plan.min_gap + (self._silence_length * len(self._names)
                                                             if fault == FaultClass.SILENCE else 0)

    def _recv_internal(self, timeout: float | None):
        self._release_delayed()
        return self.bus.recv(timeout), False

    def shutdown(self) -> None:
        super().shutdown()
        self.bus.shutdown()

    # ------------------------------------------------------------------ faults
    def _applies(self, fault: FaultClass, msg: can.Message) -> bool:
        if fault == FaultClass.FROZEN:
            return not self.lockstep
        if fault in (FaultClass.REORDER, FaultClass.DUPLICATE, FaultClass.BABBLE):
            if self.lockstep and msg.arbitration_id in self._burst_last:
                return False
            return fault != FaultClass.REORDER or self._held is None
        return True

    def _silenced(self, msg: can.Message, name: str, index: int) -> bool:
        if self.lockstep and self._silent.get(msg.arbitration_id, 0) > 0:
            self._silent[msg.arbitration_id] -= 1
            self._put(self._broken(msg))
            self.log.append(Injected(index, name, FaultClass.SILENCE, 1, Rejection.CRC, length=0))
            return True
        if not self.lockstep and time.monotonic() < self._silent_until:
            self.log.append(Injected(index, name, FaultClass.SILENCE, 0, None, length=0))
            return True
        return False

    def _inject(self, fault: FaultClass, msg: can.Message, name: str, index: int, previous: int | None) -> None:
        on_bus, counted = 1, COUNTED_AS[fault]
        if fault == FaultClass.DROP:
            if self.lockstep:
                self._put(self._broken(msg))
            else:
                on_bus, counted = 0, None
        elif fault == FaultClass.DELAY:
            if self.lockstep:
                time.sleep(self.plan.delay_s)
                self._put(msg)
            else:
                self._delayed.append((time.monotonic() + self.plan.delay_s, msg))
        elif fault == FaultClass.DUPLICATE:
            self._put(msg)
            self._put(self._copy(msg, bytes(msg.data)))
        elif fault == FaultClass.REORDER:
            self._held = msg
        elif fault in (FaultClass.FLIP1, FaultClass.FLIP2):
            data = bytearray(msg.data)
            for bit in self.rng.sample(range(8 * len(data)), 1 if fault == FaultClass.FLIP1 else 2):
                data[bit // 8] ^= 1 << (bit % 8)
            self._put(self._copy(msg, bytes(data)))
        elif fault == FaultClass.WRONG_LENGTH:
            self._put(self._copy(msg, bytes(msg.data)[:-1]))
        elif fault == FaultClass.STUCK_COUNTER:
            data = bytearray(msg.data)
            protect(data, msg.arbitration_id, previous)
            self._put(self._copy(msg, bytes(data)))
        elif fault == FaultClass.BABBLE:
            self._put(msg)
            for _ in range(self.plan.babble_frames):
                self._put(self._babble(msg))
            on_bus = self.plan.babble_frames
        elif fault == FaultClass.SILENCE:
            n = self.plan.silence_frames
            n = self._silence_length = self.rng.choice(n) if isinstance(n, tuple) else n
            if self.lockstep:
                self._put(self._broken(msg))
                for frame_id in self._names:
                    self._silent[frame_id] = n - (1 if frame_id == msg.arbitration_id else 0)
            else:
                self._silent_until = time.monotonic() + n * 1e-3
                on_bus, counted = 0, None
        elif fault == FaultClass.FROZEN:
            self._frozen = True
            on_bus = 0
        self.log.append(Injected(index, name, fault, on_bus, counted,
                                 self._silence_length if fault == FaultClass.SILENCE else 1))

    # ------------------------------------------------------------------ frames
    def _put(self, msg: can.Message) -> None:
        self.bus.send(msg)

    @staticmethod
    def _copy(msg: can.Message, data: bytes) -> can.Message:
        return can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=False)

    def _broken(self, msg: can.Message) -> can.Message:
        """The frame with its CRC byte inverted: certainly wrong."""
        data = bytes(msg.data)
        return self._copy(msg, bytes((data[0] ^ 0xFF,)) + data[1:])

    def _babble(self, msg: can.Message) -> can.Message:
        """Random bytes on the frame's ID whose CRC byte is wrong (a payload that happens to carry
        a valid one is redrawn)."""
        start = e2e.data_id_start(msg.arbitration_id)
        while True:
            data = bytes(self.rng.getrandbits(8) for _ in range(len(msg.data)))
            if e2e.p01_crc(data, start) != data[0]:
                return self._copy(msg, data)

    def _release_delayed(self) -> None:
        if self._delayed:
            now = time.monotonic()
            due = [m for t, m in self._delayed if t <= now]
            self._delayed = [(t, m) for t, m in self._delayed if t > now]
            for m in due:
                self._put(m)


def protect(frame: bytearray, frame_id: int, counter: int) -> None:
    """Give raw frame bytes a valid E2E Profile 1 header: the counter into byte 1's low
    nibble, then the CRC (data ID = the frame ID) into byte 0."""
    start = e2e.data_id_start(frame_id)
    frame[1] = (frame[1] & 0xF0) | (counter % e2e.COUNTER_MODULO)
    frame[0] = e2e.p01_crc(frame, start) if len(frame) == 8 else e2e.p01_crc_any(frame, start)


def expected_counts(log: list[Injected]) -> dict[str, int]:
    """What a receiver must have counted for the injected faults: {"<Frame>:<reason>": n}."""
    out: dict[str, int] = {}
    for entry in log:
        if entry.counted_as is not None and entry.on_bus:
            key = f"{entry.frame}:{entry.counted_as.key}"
            out[key] = out.get(key, 0) + entry.on_bus
    return out
