"""Why a received frame is not acted on, and the counts of such frames by frame and reason.

Every receiver (the controller node, the plant emulator) counts with the same
:class:`RejectionCounts`, so their reports use the same keys: ``"<Frame>:<reason>"`` (e.g.
``"FootForce:crc"``; ``"unknown:unknown_id"`` for an ID the DBC does not define). The rule that
decides is ``lander_rt.protocol.acceptance``.
"""
from __future__ import annotations

import enum
from collections import Counter


class Rejection(enum.IntEnum):
    """The reason a frame is rejected; NONE (0, falsy) means accepted."""

    NONE = 0
    LENGTH = 1       # not the DBC's length
    CRC = 2          # the E2E CRC does not match
    RANGE = 3        # a signal outside its DBC range
    REPEATED = 4     # the same alive counter again: a replay or a duplicate
    SEQUENCE = 5     # a counter jump beyond the budget: old or reordered frames
    LATE = 6         # received longer than the stale budget before the tick's deadline
    UNKNOWN_ID = 7   # an ID the DBC does not define (or an extended, remote or error frame)
    COUNTER = 8      # an alive counter Profile 1 does not use (15)
    NOT_VALID = 9    # a sensor frame whose Valid bit says the sensor has no reading (its counter kept, not its values)
    NOT_FRESH = 10   # a NodeCommand without the node's current challenge (replayed, or from another run), or a
                     # PlantStatus whose Tick does not advance
    FOREIGN = 11     # a frame with an ID only the receiver itself sends: another sender of it (a second node)
    CONFLICTING = 12  # lockstep: a valid frame of a tick already taken, with other contents: a second sender of
                      # its kind (a second plant or node, several buses' recording replayed as one)
    ORDER = 13       # lockstep: a valid frame of the tick ahead of a kind its sender sends before it (a babbled
                     # frame trailing the tick before, which passed E2E by chance; a reordered one: asked again)

    @property
    def key(self) -> str:
        """The reason as reports write it: crc, unknown_id, ..."""
        return self.name.lower()


UNKNOWN_FRAME = "unknown"


class RejectionCounts:
    """Rejected frames counted by (frame name, reason)."""

    def __init__(self, parent: RejectionCounts | None = None) -> None:
        self._counts: Counter[tuple[str, Rejection]] = Counter()
        self._parent = parent  # counts of a whole receiver, of which these (one bus's) are part
        self.last: Rejection = Rejection.NONE  # the reason last counted (an audit reads it frame by frame)

    def count(self, frame: str, reason: Rejection) -> None:
        self._counts[frame, reason] += 1
        self.last = reason
        if self._parent is not None:
            self._parent.count(frame, reason)

    @property
    def total(self) -> int:
        return sum(self._counts.values())

    def by_frame(self) -> dict[str, int]:
        """{"<Frame>:<reason>": count}."""
        return {f"{frame}:{reason.key}": n for (frame, reason), n in sorted(self._counts.items())}

    def of_reason(self, reason: Rejection) -> dict[str, int]:
        """{"<Frame>:<reason>": count} of one reason (what a run's end names: foreign, conflicting)."""
        return {f"{frame}:{r.key}": n for (frame, r), n in sorted(self._counts.items()) if r == reason}

    def by_reason(self) -> dict[str, int]:
        """{"<reason>": count}, over all frames."""
        out: Counter[str] = Counter()
        for (_, reason), n in self._counts.items():
            out[reason.key] += n
        return dict(sorted(out.items()))
