"""The one rule by which a receiver accepts a frame of one kind, and acts on nothing else.

A frame is accepted when it decodes (the DBC's length, the E2E CRC, every signal inside its DBC
range), is not late, and its alive counter follows the last accepted one within the budget (E2E
Profile 1, ``e2e.CounterCheck``). A frame that fails is counted under its reason
(``lander_rt.protocol.rejection``) and yields nothing; frames skipped within the budget are
counted as lost in sequence. Every receiver uses it: the node for the plant's state frames and
the ground's NodeCommand, the plant emulator for the node's TorqueCommand.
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
    """The acceptance of one frame kind: its codec, its alive-counter check, where it counts."""

    def __init__(self, codec: MessageCodec, rejected: RejectionCounts, lost: dict[str, int], max_delta: int):
        self.codec = codec
        self.rejected = rejected
        self.lost = lost            # frame name -> frames lost in sequence, shared by a receiver's kinds
        self._counter = e2e.CounterCheck(max_delta)

    def accept(self, data: bytes, late: bool = False) -> tuple[float, ...] | None:
        """The frame's physical values if it is accepted, else None (and the rejection counted).
        ``late``: the receiver found it received too long before the tick's deadline."""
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
        return values

    def reset(self) -> None:
        """Forget the last accepted counter: the next valid frame is accepted whatever its counter."""
        self._counter.reset()
