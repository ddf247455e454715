"""The ground station's side of NodeCommand: a command the node acts on carries its challenge.

The node publishes NodeChallenge (every 100 ms and at once after each change, on every bus); a
NodeCommand is acted on only if it carries the challenge the node sent last, and the node draws a
new one after each command it accepts (lander_rt/node.py). So a command is fresh by construction,
and a command replayed from earlier in a run, or from another run's recording, is refused
(counted ``not_fresh``; NodeChallenge.Refused says how many). ``NodeCommander`` keeps the newest
challenge heard and makes a request's frame; ``send_request`` does the whole exchange over a
transport. Pure frames here, the transport is passed in.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import Protocol
from lander_rt.protocol.rejection import RejectionCounts

REQUESTS = {"arm": 1, "disarm": 2, "reset": 3}  # NodeCommand.Request (lander.dbc)


class NoChallenge(LookupError):
    """No NodeChallenge has been heard yet: a command could not be fresh."""


class NodeCommander:
    """The newest NodeChallenge heard (on any bus: the node's challenge is the lander's), and
    NodeCommand frames that carry it."""

    def __init__(self, protocol: Protocol, rejected: RejectionCounts | None = None):
        self.rejected = rejected if rejected is not None else RejectionCounts()
        self._challenges: dict[int, Acceptance] = {}
        self._challenge_codec = protocol["NodeChallenge"]
        self._command = protocol["NodeCommand"]
        self.challenge: int | None = None
        self.refused: int | None = None    # NodeChallenge.Refused: commands the node refused so far
        self.bus = 0                       # the bus the newest challenge was heard on
        self._counter = 0

    @property
    def challenge_id(self) -> int:
        return self._challenge_codec.frame_id

    @property
    def command_id(self) -> int:
        return self._command.frame_id

    def hear(self, frame_id: int, data: bytes, bus: int = 0) -> bool:
        """A frame from the node: True if it is a valid NodeChallenge (its challenge now the newest)."""
        if frame_id != self._challenge_codec.frame_id:
            return False
        acceptance = self._challenges.get(bus)
        if acceptance is None:
            acceptance = self._challenges[bus] = Acceptance(self._challenge_codec, self.rejected, {},
                                                            e2e.COUNTER_MODULO - 1)
        values = acceptance.accept(data)
        if values is None:
            return False
        self.challenge, self.refused = int(values[0]), int(values[1])
        self.bus = bus  # a command goes out where the node was heard
        return True

    def command(self, request: int) -> bytes:
        """A NodeCommand frame for ``request`` (REQUESTS) with the newest challenge; NoChallenge if none."""
        if self.challenge is None:
            raise NoChallenge("no NodeChallenge heard from the node yet")
        frame = self._command.encode((request, self.challenge), self._counter)
        self._counter = (self._counter + 1) % e2e.COUNTER_MODULO
        return frame


@dataclass(frozen=True)
class Outcome:
    request: str
    accepted: bool
    detail: str


SETTLE_S = 0.25  # after a new challenge, how long a higher Refused is still awaited (NodeChallenge: 100 ms)


def send_request(io, protocol: Protocol, request: str, timeout_s: float, buses: int = 1,
                 commander: NodeCommander | None = None) -> Outcome:
    """One request over ``io`` (a FrameIO or MultiFrameIO): wait for the node's challenge and listen
    SETTLE_S (a challenge that changes, or a Refused count that falls, is not one node's: not sent), send the
    command on the bus it was heard on, then wait for the node's answer: a higher Refused (refused),
    or a new challenge and no higher Refused for SETTLE_S after it (accepted: a new challenge alone
    may be another ground station's command, accepted first, which made this one stale). Each wait ends after
    ``timeout_s``. (Without a MAC a recording of a node's NodeChallenge frames replayed onto a bus
    passes for a node: docs/supervisor.md, "What the tick key cannot reject".)"""
    commander = commander or NodeCommander(protocol)
    deadline = time.monotonic() + timeout_s
    while commander.challenge is None:
        if not _hear(io, commander, deadline):
            return Outcome(request, False, f"no NodeChallenge from the node within {timeout_s:g} s: is a node "
                                           f"running on this bus?")
    if (why := _not_one_nodes(io, commander, deadline)) is not None:
        return Outcome(request, False, f"not sent: {why}")
    before, refused = commander.challenge, commander.refused
    io.send_on(commander.bus, commander.command_id, commander.command(REQUESTS[request]))
    deadline = time.monotonic() + timeout_s
    changed_at = None
    highest = refused
    while True:
        heard = _hear(io, commander, deadline if changed_at is None else min(deadline, changed_at + SETTLE_S))
        if commander.refused < highest:
            return Outcome(request, False, f"unknown: the node's Refused count fell from {highest} to "
                                           f"{commander.refused} after the command ({NOT_ONE_NODE})")
        highest = commander.refused
        if commander.refused > refused:
            return Outcome(request, False, "refused by the node (not fresh: another command took its challenge "
                                           "first, or this one was not the node's)" if changed_at is not None
                           else "refused by the node (not fresh)")
        if changed_at is not None and not heard:
            return Outcome(request, True, "accepted: the node drew a new challenge and refused nothing")
        if not heard:
            return Outcome(request, False, f"the node did not answer within {timeout_s:g} s")
        if changed_at is None and commander.challenge != before:
            changed_at = time.monotonic()


NOT_ONE_NODE = "the NodeChallenge frames heard are not one node's: a replay, or a second node on the bus"


def _not_one_nodes(io, commander: NodeCommander, deadline: float) -> str | None:
    """Listen SETTLE_S before sending (two or more of the node's NodeChallenge): a node changes its
    challenge only when it accepts a command, and its Refused count never falls. Why the frames heard
    are not one node's, or None."""
    challenge, refused = commander.challenge, commander.refused
    until = min(deadline, time.monotonic() + SETTLE_S)
    while _hear(io, commander, until):
        if commander.refused < refused:
            return f"the node's Refused count fell from {refused} to {commander.refused} ({NOT_ONE_NODE})"
        refused = commander.refused
        if commander.challenge != challenge:
            return (f"the node's challenge changed before this command was sent (another ground station's command; "
                    f"or {NOT_ONE_NODE}): try again")
    return None


def _hear(io, commander: NodeCommander, deadline: float) -> bool:
    """Frames until a valid NodeChallenge is heard (True) or the deadline passes (False)."""
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        got = io.recv_any(min(left, 0.05))
        if got is not None and commander.hear(got[1].frame_id, got[1].data, got[0]):
            return True
