"""The one rule by which a receiver accepts a frame of one kind, and acts on nothing else.

A frame is accepted when it decodes (the DBC's length, the E2E CRC, every signal inside its DBC
range), is not late, and its alive counter is the one the receiver expects. A frame that fails
is counted under its reason (``lander_rt.protocol.rejection``) and yields nothing. What "the
counter it expects" means depends on the mode:

- **real time** (``accept``): the counter follows the last accepted one within the budget (E2E
  Profile 1, ``e2e.CounterCheck``, with its resynchronisation after a longer gap); frames skipped
  within the budget are counted as lost in sequence;
- **lockstep** (``accept_tick``): the counter is the tick's (tick mod 15), the CRC also covers the
  rest of the tick (its epoch, tick div 15, sent by neither side: ``e2e.tick_epoch``), and no frame
  of this kind has been taken for that tick yet: the tick key. Exactly one frame of each kind
  closes a tick; a duplicate, a babbled frame, a frame replayed from another tick closes nothing.
  A valid frame of the tick taken with other contents is ``conflicting``: a second sender. Kinds
  its sender sends in a fixed order each tick are taken in that order (``ready``): a valid frame
  ahead of one sent before it is ``order``.

Every receiver uses it: the node for the plant's state frames and the ground's NodeCommand, the
plant emulator for the node's TorqueCommand.
"""
from __future__ import annotations

from collections import Counter

from lander_rt.protocol import e2e
from lander_rt.protocol.codec import FrameError, MessageCodec
from lander_rt.protocol.rejection import Rejection, RejectionCounts


def total_lost(losts) -> dict[str, int]:
    """Frames lost in sequence summed by frame name over several receivers' counts (a tripod's buses)."""
    out: Counter[str] = Counter()
    for lost in losts:
        out.update(lost)
    return dict(out)


class Acceptance:
    """The acceptance of one frame kind: its codec, its alive-counter check, where it counts.
    ``last_data``: the bytes of the last frame accepted (a lockstep receiver tells a repeated
    frame from a stuck counter by them). ``copies``: lockstep, copies of the frame last taken that the
    receiver had asked its sender for (``expect_copy``), neither taken nor counted as rejected."""

    def __init__(self, codec: MessageCodec, rejected: RejectionCounts, lost: dict[str, int], max_delta: int):
        self.codec = codec
        self.rejected = rejected
        self.lost = lost            # frame name -> frames lost in sequence, shared by a receiver's kinds
        self.resynced: dict[str, int] = {}  # frame name -> resynchronisations after a gap beyond the budget
        self._counter = e2e.CounterCheck(max_delta)
        self._taken: int | None = None      # lockstep: the counter of the last tick taken
        self.last_data: bytes | None = None
        self.last_reason = Rejection.NONE   # lockstep: why the last frame was not taken (NONE: it was)
        self.copies = 0                     # lockstep: copies asked for, received (not rejections)
        self._copies_due: dict[int, int] = {}  # ... and still expected: tick counter -> copies

    def accept(self, data: bytes, late: bool = False) -> tuple[float, ...] | None:
        """Real time: the frame's physical values if it is accepted, else None (and the rejection
        counted). ``late``: the receiver found it received too long before the tick's deadline."""
        name = self.codec.name
        try:
            counter, values = self.codec.decode(data)
        except FrameError as err:
            self.rejected.count(name, err.reason)
            return None
        reason = Rejection.LATE if late else self._counter.accept(counter)
        if reason:
            self.rejected.count(name, reason)
            return None
        if self._counter.lost:
            self.lost[name] = self._counter.lost
        if self._counter.resyncs:
            self.resynced[name] = self._counter.resyncs
        self.last_data = data
        return values

    def accept_unsequenced(self, data: bytes) -> tuple[float, ...] | None:
        """A frame whose freshness its receiver checks by its content (NodeCommand's challenge), not by
        the alive counter: decoded and range-checked only, so a frame refused by that check cannot
        take the counter a genuine one will carry."""
        try:
            return self.codec.decode(data)[1]
        except FrameError as err:
            self.rejected.count(self.codec.name, err.reason)
            return None

    def accept_tick(self, data: bytes, tick: int, ready: bool = True) -> tuple[float, ...] | None:
        """Lockstep: the values of tick ``tick``'s frame of this kind (its counter and epoch, none
        taken for it yet), else None and the rejection counted: ``crc`` for a frame of another epoch
        (another tick's with the same counter), ``repeated`` for the counter of the frame last taken
        (a duplicate, or the frames sent again), ``conflicting`` for that counter with other bytes than
        the frame taken (a second sender of this kind: one sender never sends two contents for a tick),
        ``sequence`` for any other. ``ready``: whether the kinds its sender sends before this one each
        tick have been taken for ``tick``; a frame that would be taken before them is ``order``."""
        name = self.codec.name
        counter = tick % e2e.COUNTER_MODULO
        try:
            got, values = self.codec.decode(data, e2e.tick_epoch(tick))
        except FrameError as err:
            reason = err.reason
            if reason == Rejection.CRC and counter == 0 and tick > 0 and self._is_previous_ticks(data, tick - 1):
                reason = Rejection.REPEATED  # the tick before, across an epoch's edge
            self.last_reason = reason
            if not self._copy_asked_for(reason, data):
                self.rejected.count(name, reason)
            return None
        if got == counter and self._taken != counter and not ready:
            self.last_reason = Rejection.ORDER
            self.rejected.count(name, Rejection.ORDER)
            return None
        if got == counter and self._taken != counter:
            self._taken = counter
            self.last_data = data
            self.last_reason = Rejection.NONE
            self._copies_due = {counter: self._copies_due[counter]} if counter in self._copies_due else {}
            return values
        self.last_reason = (Rejection.COUNTER if got >= e2e.COUNTER_MODULO else
                            Rejection.SEQUENCE if got != self._taken else
                            Rejection.REPEATED if data == self.last_data else Rejection.CONFLICTING)
        if not self._copy_asked_for(self.last_reason, data):
            self.rejected.count(name, self.last_reason)
        return None

    def took(self, tick: int) -> bool:
        """Lockstep: whether this kind's frame of tick ``tick`` has been taken (the receiver is at that
        tick or the one after it: the counter tells them apart)."""
        return self._taken == tick % e2e.COUNTER_MODULO

    def expect_copy(self, tick: int) -> None:
        """Lockstep: the receiver has asked the sender for tick ``tick``'s frame again (a TickRequest, or a
        PlantStatus that says the command has not been taken): one copy of that frame, once taken, is
        then the answer, not a fault (the original may have been only slow). Due until a later tick's
        frame is taken (an answer may come after the receiver has asked for the next tick)."""
        counter = tick % e2e.COUNTER_MODULO
        self._copies_due[counter] = self._copies_due.get(counter, 0) + 1

    def _copy_asked_for(self, reason: Rejection, data: bytes) -> bool:
        """Whether a frame refused as ``repeated`` is a copy asked for: bit for bit the frame last taken,
        with a copy still due (each ask allows one). Refused all the same; counted in ``copies``."""
        if reason != Rejection.REPEATED or not self._copies_due.get(self._taken) or data != self.last_data:
            return False
        self._copies_due[self._taken] -= 1
        self.copies += 1
        return True

    def _is_previous_ticks(self, data: bytes, tick: int) -> bool:
        try:
            got, _ = self.codec.decode(data, e2e.tick_epoch(tick))
        except FrameError:
            return False
        return got == tick % e2e.COUNTER_MODULO

    def is_last_taken(self, data: bytes) -> bool:
        """Whether ``data`` is the very frame last taken (the sender sending it again)."""
        return data == self.last_data

    def reset(self) -> None:
        """Forget the last accepted counter: the next valid frame is accepted whatever its counter."""
        self._counter.reset()
        self._taken = None
        self._copies_due = {}
