"""A seeded fault injector on a python-can bus: what a faulty bus, sender or peer would do.

:class:`FaultInjectingBus` wraps any python-can bus (virtual, udp_multicast, SocketCAN): the
frames its owner sends pass through it and some of them are dropped, delayed, duplicated,
reordered, bit-flipped, cut short, sent with a stuck counter, followed by babble or by a replay
of an earlier frame, or silenced, or the whole peer freezes. Faults are drawn for every frame of
the target IDs (by default every ID its owner sends) independently, so they overlap: a frame
held back for a reorder may be duplicated, babble may follow a replay, a silence may swallow a
retransmission. Everything is logged: :attr:`FaultInjectingBus.log` (each fault at the frame
it hit) and, with ``record_wire``, :attr:`FaultInjectingBus.wire` (every frame put on the bus,
with the fault that made it), so that a soak can join what went on the bus with what each
receiver did with it.

The same faults in both modes: a dropped or silenced frame is withheld (in lockstep the node asks
for it again; lander_rt/node.py). Babble is hostile: random payloads on the frame's ID, not
redrawn when one happens to carry a valid CRC (1 in 256 does); a replay re-sends, after the frame,
one of the last ``replay_depth`` frames of its ID, with its valid CRC. A delay holds a frame back
in wall-clock time (lockstep: the sending thread sleeps). CRC-8 (polynomial 0x1D) detects every
1- or 2-bit flip of an 8-byte frame.
"""
from __future__ import annotations

import array
import enum
import random
import time
from collections import deque
from dataclasses import dataclass, field

import can

from lander_rt.protocol import e2e
from lander_rt.protocol.codec import Protocol
from lander_rt.protocol.rejection import Rejection


class FaultClass(str, enum.Enum):
    DROP = "drop"                    # withheld
    DELAY = "delay"                  # held back delay_s in wall-clock time
    DUPLICATE = "duplicate"          # sent twice
    REORDER = "reorder"              # sent after the next frame
    FLIP1 = "flip1"                  # one bit flipped
    FLIP2 = "flip2"                  # two bits flipped
    WRONG_LENGTH = "wrong_length"    # the last byte cut off
    STUCK_COUNTER = "stuck_counter"  # sent with the previous frame's alive counter (and a valid CRC)
    BABBLE = "babble"                # followed by babble_frames frames of random payload (some pass the CRC)
    REPLAY = "replay"                # followed by an earlier frame of its ID, as it was sent then
    SILENCE = "silence"              # this and the sender's next silence_frames - 1 target frames withheld
    FROZEN = "frozen"                # the sender falls silent for good


# The classes that put a frame on the bus that its sender did not send as it is: a receiver must
# reject every one of them (but a replayed or babbled frame that happens to be exactly the one
# expected, which the soak reports).
CORRUPTING = frozenset({FaultClass.DUPLICATE, FaultClass.FLIP1, FaultClass.FLIP2, FaultClass.WRONG_LENGTH,
                        FaultClass.STUCK_COUNTER, FaultClass.BABBLE, FaultClass.REPLAY})
# The classes that withhold frames: a receiver sees an absence (a lockstep node asks again; in real
# time the counter jumps, or the input goes stale).
WITHHOLDING = frozenset({FaultClass.DROP, FaultClass.SILENCE, FaultClass.FROZEN})
FAULT_CODES = {fault: code for code, fault in enumerate(FaultClass, start=1)}  # 0: a frame as its sender sent it
CLASS_OF_CODE = {code: fault for fault, code in FAULT_CODES.items()}


@dataclass
class FaultPlan:
    """Which frames get which fault: ``schedule`` (the index of a frame among those of the target
    IDs -> its fault) and, for every frame not scheduled, a random draw with probability ``rate``
    among ``classes``. ``targets``: the frame names the faults hit (None: every ID the owner sends).
    A fault that cannot apply is not injected: a stuck counter on a first frame, or on a frame that
    already carries its previous frame's counter (a lockstep re-send of a tick asked for again: the
    "stuck" frame would be the genuine one, bit for bit)."""

    targets: tuple[str, ...] | None = None
    schedule: dict[int, FaultClass] = field(default_factory=dict)
    rate: float = 0.0
    classes: tuple[FaultClass, ...] = tuple(f for f in FaultClass if f != FaultClass.FROZEN)
    delay_s: float = 0.5
    babble_frames: int = 10
    silence_frames: int | tuple[int, ...] = 5         # the sender's target frames, any ID; a tuple: drawn
    replay_depth: int = 1000                          # a replay takes one of this many earlier frames of its ID


@dataclass(frozen=True)
class Injected:
    """One entry of the injector's log."""

    index: int              # the frame's index among the target frames sent
    frame: str              # its DBC name
    fault: FaultClass
    on_bus: int = 1         # frames the fault put on the bus that its sender did not send as they are
    counted_as: Rejection | None = None  # what a receiver counts for them, where that is certain
    length: int = 1         # a silence: its frames at the frame that starts it, 0 at the frames it
                            # silences after that


# What a receiver counts in real time for an isolated fault of each class where that is certain
# (tests/hil/test_faults.py); babble and replays may pass the CRC, a lockstep receiver's count
# depends on the tick, so the soak audits every frame instead (firmware_sim/emulator/soak.py).
COUNTED_AS = {
    FaultClass.FLIP1: Rejection.CRC, FaultClass.FLIP2: Rejection.CRC, FaultClass.WRONG_LENGTH: Rejection.LENGTH,
    FaultClass.DUPLICATE: Rejection.REPEATED, FaultClass.STUCK_COUNTER: Rejection.REPEATED,
}


class WireLog:
    """Every frame an injector put on its bus, compactly: its ID, its bytes (short ones zero-padded,
    with their length), the fault that made it (FAULT_CODES; 0: as its sender sent it) and its origin:
    the index, among the frames its sender sent (FaultInjectingBus.sends), of the one it was sent for."""

    def __init__(self):
        self.ids = array.array("H")
        self.lengths = array.array("B")
        self.data = bytearray()
        self.faults = array.array("B")
        self.origins = array.array("q")

    def add(self, frame_id: int, data: bytes, fault: FaultClass | None, origin: int = -1) -> None:
        self.ids.append(frame_id)
        self.lengths.append(len(data))
        self.data += data.ljust(8, b"\0")[:8]
        self.faults.append(0 if fault is None else FAULT_CODES[fault])
        self.origins.append(origin)

    def __len__(self) -> int:
        return len(self.ids)

    def frame(self, i: int) -> bytes:
        return bytes(self.data[8 * i:8 * i + self.lengths[i]])


class FaultInjectingBus(can.BusABC):
    """A python-can bus whose sent frames suffer the faults of a plan, seeded and logged."""

    def __init__(self, bus: can.BusABC, protocol: Protocol, plan: FaultPlan, seed: int = 0, lockstep: bool = True,
                 record_wire: bool = False):
        super().__init__(channel=getattr(bus, "channel_info", "faults"))
        self.bus = bus
        self.plan = plan
        self.lockstep = lockstep
        self.rng = random.Random(seed)
        self.log: list[Injected] = []
        self.wire: WireLog | None = WireLog() if record_wire else None
        self.sends: WireLog | None = WireLog() if record_wire else None  # what its owner sent, before any fault
        names = plan.targets if plan.targets is not None else tuple(protocol.messages)
        self._names = {protocol[n].frame_id: n for n in names}
        self._index = 0
        self._last_counter: dict[int, int] = {}
        self._history: dict[int, deque] = {}     # frame ID -> its last replay_depth frames as sent
        self._silent = 0                          # target frames left silent
        self._frozen = False
        self._held: list[tuple[can.Message, FaultClass | None, int]] = []  # reordered: sent after the next frame
        self._puts = 0
        self._origin = -1
        self._delayed: list[tuple[float, can.Message, int]] = []  # real time: (release at, frame, origin)

    # ------------------------------------------------------------------ python-can
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._release_delayed()
        if self.sends is not None:
            self.sends.add(msg.arbitration_id, bytes(msg.data), None)
        self._origin = len(self.sends) - 1 if self.sends is not None else -1
        held, puts = len(self._held), self._puts
        self._send(msg)
        if held and self._puts > puts:  # frames reordered before this one follow the first frame put after them
            earlier, self._held = self._held[:held], self._held[held:]
            for m, fault, origin in earlier:
                self._put(m, fault, origin)

    def _send(self, msg: can.Message) -> None:
        if self._frozen:  # the whole sender, every ID
            return
        name = self._names.get(msg.arbitration_id)
        if name is None:
            self._put(msg)
            return
        index, self._index = self._index, self._index + 1
        data = bytes(msg.data)
        counter = data[1] & 0x0F if len(data) > 1 else 0
        previous = self._last_counter.get(msg.arbitration_id)
        self._last_counter[msg.arbitration_id] = counter
        history = self._history.setdefault(msg.arbitration_id, deque(maxlen=self.plan.replay_depth))
        earlier = history[self.rng.randrange(len(history))] if history else None
        history.append(data)
        if self._silenced(msg, name, index):
            return
        fault = self.plan.schedule.get(index)
        if fault is None and self.plan.rate and self.rng.random() < self.plan.rate:
            fault = self.rng.choice(self.plan.classes)
        if (fault is None or (fault == FaultClass.STUCK_COUNTER and previous in (None, counter))
                or (fault == FaultClass.REPLAY and earlier is None)):
            self._put(msg)
        else:
            self._inject(fault, msg, name, index, previous, earlier)

    def _recv_internal(self, timeout: float | None):
        self._release_delayed()
        return self.bus.recv(timeout), False

    def shutdown(self) -> None:
        super().shutdown()
        self.bus.shutdown()

    # ------------------------------------------------------------------ faults
    def _silenced(self, msg: can.Message, name: str, index: int) -> bool:
        if self._silent > 0:
            self._silent -= 1
            self.log.append(Injected(index, name, FaultClass.SILENCE, 0, None, length=0))
            return True
        return False

    def _inject(self, fault: FaultClass, msg: can.Message, name: str, index: int, previous: int | None,
                earlier: bytes | None) -> None:
        on_bus, length = 1, 1
        if fault == FaultClass.DROP:
            on_bus = 0
        elif fault == FaultClass.DELAY:
            on_bus = 0
            if self.lockstep:
                time.sleep(self.plan.delay_s)
                self._put(msg, fault)
            else:
                self._delayed.append((time.monotonic() + self.plan.delay_s, msg, self._origin))
        elif fault == FaultClass.DUPLICATE:
            self._put(msg)
            self._put(self._copy(msg, bytes(msg.data)), fault)
        elif fault == FaultClass.REORDER:
            on_bus = 0
            self._held.append((msg, fault, self._origin))
        elif fault in (FaultClass.FLIP1, FaultClass.FLIP2):
            data = bytearray(msg.data)
            for bit in self.rng.sample(range(8 * len(data)), 1 if fault == FaultClass.FLIP1 else 2):
                data[bit // 8] ^= 1 << (bit % 8)
            self._put(self._copy(msg, bytes(data)), fault)
        elif fault == FaultClass.WRONG_LENGTH:
            self._put(self._copy(msg, bytes(msg.data)[:-1]), fault)
        elif fault == FaultClass.STUCK_COUNTER:
            data = bytearray(msg.data)
            protect(data, msg.arbitration_id, previous)
            self._put(self._copy(msg, bytes(data)), fault)
        elif fault == FaultClass.BABBLE:
            self._put(msg)
            for _ in range(self.plan.babble_frames):
                self._put(self._copy(msg, bytes(self.rng.getrandbits(8) for _ in range(len(msg.data)))), fault)
            on_bus = self.plan.babble_frames
        elif fault == FaultClass.REPLAY:
            self._put(msg)
            self._put(self._copy(msg, earlier), fault)
        elif fault == FaultClass.SILENCE:
            n = self.plan.silence_frames
            n = length = self.rng.choice(n) if isinstance(n, tuple) else n
            on_bus = 0
            self._silent = n - 1
        elif fault == FaultClass.FROZEN:
            self._frozen = True
            on_bus = 0
        self.log.append(Injected(index, name, fault, on_bus, COUNTED_AS.get(fault), length))

    # ------------------------------------------------------------------ frames
    def _put(self, msg: can.Message, fault: FaultClass | None = None, origin: int | None = None) -> None:
        self.bus.send(msg)
        self._puts += 1
        if self.wire is not None:
            self.wire.add(msg.arbitration_id, bytes(msg.data), fault, self._origin if origin is None else origin)

    @staticmethod
    def _copy(msg: can.Message, data: bytes) -> can.Message:
        return can.Message(arbitration_id=msg.arbitration_id, data=data, is_extended_id=False)

    def _release_delayed(self) -> None:
        if self._delayed:
            now = time.monotonic()
            due = [(m, o) for t, m, o in self._delayed if t <= now]
            self._delayed = [d for d in self._delayed if d[0] > now]
            for m, origin in due:
                self._put(m, FaultClass.DELAY, origin)


def protect(frame: bytearray, frame_id: int, counter: int) -> None:
    """Give raw frame bytes a valid E2E Profile 1 header: the counter into byte 1's low
    nibble, then the CRC (data ID = the frame ID) into byte 0."""
    start = e2e.data_id_start(frame_id)
    frame[1] = (frame[1] & 0xF0) | (counter % e2e.COUNTER_MODULO)
    frame[0] = e2e.p01_crc(frame, start) if len(frame) == 8 else e2e.p01_crc_any(frame, start)


def expected_counts(log: list[Injected]) -> dict[str, int]:
    """What a real-time receiver must count for isolated faults whose count is certain:
    {"<Frame>:<reason>": n}."""
    out: dict[str, int] = {}
    for entry in log:
        if entry.counted_as is not None and entry.on_bus:
            key = f"{entry.frame}:{entry.counted_as.key}"
            out[key] = out.get(key, 0) + entry.on_bus
    return out
