"""The controller node of one leg: lifecycle, watchdogs, counters, and its two drivers.

Each tick it takes the newest valid state frames (hip, knee, foot force), runs the core's
impedance law (one cffi call) and sends a torque command. What goes out depends on the
lifecycle state, checked on every path that sends a torque:

- INACTIVE: reads, commands zero torque (which also drives time in lockstep);
- ACTIVE: commands the law's torque;
- FAULT: commands zero torque, latched until an explicit reset.

INACTIVE becomes ACTIVE once arming was requested (flag or NodeCommand frame) and every
state frame kind has been fresh for ``arm_fresh_ticks`` consecutive ticks. A kind is stale
when its newest valid frame is older than ``stale_budget_ticks`` ticks (by alive counter in
lockstep, by receive time against the tick deadline in real time); stale input, once the
kind has been seen, latches FAULT. So does a dead peer (no valid frame for ``watchdog_s``
of wall clock, in both modes) and a non-finite output of the law. Every rejected frame is
counted by frame and reason (``lander_rt.protocol.rejection``), and the frames lost in
sequence (skipped alive counters) by frame kind; what is accepted is decided by one rule
(``lander_rt.protocol.acceptance``), the plant emulator's too.
"""
from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field

from lander_rt.config import setting
from lander_rt.core import Controller, Status
from lander_rt.loop import PERIOD_S, STATS_CAPACITY, STATUS_EVERY_TICKS, PeriodicLoop, TimingStats, monotonic_ns
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import STATE_FRAMES, Protocol
from lander_rt.protocol.rejection import UNKNOWN_FRAME, Rejection, RejectionCounts


class NodeState(enum.IntEnum):
    INACTIVE = 0
    ACTIVE = 1
    FAULT = 2


class Fault(enum.IntEnum):
    NONE = 0
    STALE_INPUT = 1
    PEER_TIMEOUT = 2
    CORE_OUTPUT = 3


class Request(enum.IntEnum):
    """NodeCommand.Request values (lander.dbc)."""

    ARM = 1
    DISARM = 2
    RESET = 3


@dataclass(frozen=True)
class NodeSettings:
    """The node's settings; the command line's options and their defaults come from here."""

    stale_budget_ticks: int = setting(3, "--stale-budget", "ticks before a frame kind is stale")
    arm_fresh_ticks: int = setting(10, "--arm-fresh", "all kinds fresh this many ticks before arming takes effect")
    watchdog_s: float = setting(0.1, "--watchdog", "dead peer: no valid frame for this long, s (wall clock)")
    lockstep_gap_s: float = setting(0.05, "--lockstep-gap", "lockstep: give up waiting for a frame set after this, s")
    period_s: float = PERIOD_S                      # control period
    status_every_ticks: int = STATUS_EVERY_TICKS    # ControllerStatus at 10 Hz

    def __post_init__(self):
        if not (0 < self.period_s <= 1.0 and 1 <= self.stale_budget_ticks <= 13 and self.arm_fresh_ticks >= 1
                and self.watchdog_s > 0 and self.lockstep_gap_s > 0 and self.status_every_ticks >= 1):
            raise ValueError(f"invalid node settings: {self}")


@dataclass
class _Kind:
    """The newest valid frame of one state kind."""

    acceptance: Acceptance
    values: tuple = ()
    fresh_tick: int = -1            # node tick at which the newest valid frame was taken
    seen: bool = False


@dataclass
class NodeReport:
    """What a run leaves: lifecycle events, rejections, timing. Written to the run's log."""

    transitions: list = field(default_factory=list)   # (tick, state name, fault name)
    rejected: RejectionCounts = field(default_factory=RejectionCounts)
    lost: dict = field(default_factory=dict)          # frame kind -> frames lost in sequence
    activation_tick: int | None = None
    ticks: int = 0
    commands_sent: int = 0
    timing: dict | None = None
    realtime_notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "ticks": self.ticks,
            "commands_sent": self.commands_sent,
            "activation_tick": self.activation_tick,
            "transitions": self.transitions,
            "rejected": self.rejected.by_frame(),
            "rejected_by_reason": self.rejected.by_reason(),
            "lost": dict(self.lost),
            "timing": self.timing,
            "realtime_notes": self.realtime_notes,
        }


class ControllerNode:
    """The node's logic, without transport or clock: frames in, commands out."""

    def __init__(self, controller: Controller, protocol: Protocol, settings: NodeSettings = NodeSettings(),
                 armed: bool = False):
        self.controller = controller
        self.protocol = protocol
        self.settings = settings
        self.state = NodeState.INACTIVE
        self.fault = Fault.NONE
        self.arm_requested = armed
        self.report = NodeReport()
        self.kinds = {name: _Kind(self._acceptance(name, settings.stale_budget_ticks + 1)) for name in STATE_FRAMES}
        self._state_ids = {protocol[name].frame_id: name for name in STATE_FRAMES}
        self._command_codec = protocol["TorqueCommand"]
        self._status_codec = protocol["ControllerStatus"]
        self._node_command = protocol["NodeCommand"]
        self._requests = self._acceptance("NodeCommand", e2e.COUNTER_MODULO - 1)
        self._fresh_streak = 0
        self._command_counter = 0
        self._status_counter = 0
        self.peer_seen_ns: int | None = None
        self.report.transitions.append((0, self.state.name, self.fault.name))

    # ------------------------------------------------------------------ frames in
    def ingest(self, frame_id: int, data: bytes, tick: int, rx_wall_s: float | None = None,
               deadline_wall_s: float | None = None) -> str | None:
        """Take one received frame at node tick ``tick``. Returns the kind updated, or None.

        In real time, a frame received longer than the stale budget before the tick's
        deadline (rx_wall_s against deadline_wall_s) is late: rejected, never acted on.
        """
        name = self._state_ids.get(frame_id)
        if name is None:
            if frame_id == self._node_command.frame_id:
                self._ingest_request(data)
            elif frame_id not in self.protocol.by_id or frame_id < 0:
                self.report.rejected.count(UNKNOWN_FRAME, Rejection.UNKNOWN_ID)
            return None
        late = (rx_wall_s is not None and deadline_wall_s is not None
                and deadline_wall_s - rx_wall_s > self.settings.stale_budget_ticks * self.settings.period_s)
        kind = self.kinds[name]
        values = kind.acceptance.accept(data, late)
        if values is None:
            return None
        kind.values = values
        kind.fresh_tick = tick
        kind.seen = True
        self.peer_seen_ns = monotonic_ns()
        return name

    def _acceptance(self, name: str, max_delta: int) -> Acceptance:
        return Acceptance(self.protocol[name], self.report.rejected, self.report.lost, max_delta)

    def _ingest_request(self, data: bytes) -> None:
        values = self._requests.accept(data)
        if values is not None:
            self.request(Request(int(values[0])))

    def request(self, request: Request) -> None:
        """Arm, disarm, or reset a latched fault (to INACTIVE: arming is needed again)."""
        if request == Request.ARM:
            self.arm_requested = True
        elif request == Request.DISARM:
            self.arm_requested = False
            if self.state == NodeState.ACTIVE:
                self._enter(NodeState.INACTIVE, Fault.NONE, self.report.ticks)
        elif request == Request.RESET and self.state == NodeState.FAULT:
            self.arm_requested = False
            for kind in self.kinds.values():
                kind.acceptance.reset()
                kind.seen = False
            self.peer_seen_ns = None
            self._enter(NodeState.INACTIVE, Fault.NONE, self.report.ticks)

    # ------------------------------------------------------------------ one tick
    def _enter(self, state: NodeState, fault: Fault, tick: int) -> None:
        if state != self.state or fault != self.fault:
            self.state, self.fault = state, fault
            self._fresh_streak = 0
            self.report.transitions.append((tick, state.name, fault.name))

    def update(self, tick: int, now_ns: int | None = None) -> tuple[float, float]:
        """Lifecycle and law for one tick: the torques (N m) the command frame will carry."""
        budget = self.settings.stale_budget_ticks
        kinds = self.kinds
        self.report.ticks = tick + 1
        now_ns = monotonic_ns() if now_ns is None else now_ns
        if self.state != NodeState.FAULT:
            if self.peer_seen_ns is not None and now_ns - self.peer_seen_ns > self.settings.watchdog_s * 1e9:
                self._enter(NodeState.FAULT, Fault.PEER_TIMEOUT, tick)
            elif any(k.seen and tick - k.fresh_tick > budget for k in kinds.values()):
                self._enter(NodeState.FAULT, Fault.STALE_INPUT, tick)
        if self.state == NodeState.FAULT:
            return 0.0, 0.0
        if all(k.fresh_tick == tick for k in kinds.values()):
            self._fresh_streak += 1
        else:
            self._fresh_streak = 0
        if self.state == NodeState.INACTIVE:
            if self.arm_requested and self._fresh_streak >= self.settings.arm_fresh_ticks:
                self._enter(NodeState.ACTIVE, Fault.NONE, tick)
                if self.report.activation_tick is None:
                    self.report.activation_tick = tick
            else:
                return 0.0, 0.0
        (q1, dq1), (q2, dq2), (f_imp, f_f) = (kinds[n].values for n in STATE_FRAMES)
        r = self.controller.torque(q1, q2, dq1, dq2, f_imp, f_f)
        if r.status & (Status.NONFINITE_INPUT | Status.NONFINITE_OUTPUT):
            self._enter(NodeState.FAULT, Fault.CORE_OUTPUT, tick)
            return 0.0, 0.0
        return r.tau_hip, r.tau_knee

    # ------------------------------------------------------------------ frames out
    def command_frame(self, tau: tuple[float, float]) -> bytes:
        """The TorqueCommand frame; zero torque unless ACTIVE, whatever tau says."""
        if self.state != NodeState.ACTIVE:
            tau = (0.0, 0.0)
        codec = self._command_codec
        frame = codec.encode(codec.saturate(tau), self._command_counter)
        self._command_counter = (self._command_counter + 1) % e2e.COUNTER_MODULO
        self.report.commands_sent += 1
        return frame

    def status_frame(self, misses: int = 0) -> bytes:
        rejected = min(self.report.rejected.total, 65535)
        frame = self._status_codec.encode((int(self.state), int(self.fault), rejected, min(misses, 65535)),
                                          self._status_counter)
        self._status_counter = (self._status_counter + 1) % e2e.COUNTER_MODULO
        return frame


# ---------------------------------------------------------------------- drivers
def run_realtime(node: ControllerNode, io, n_ticks: int | None = None, stop=lambda: False,
                 loop: PeriodicLoop | None = None) -> NodeReport:
    """The node at a fixed rate on absolute deadlines: drain frames, update, send."""
    loop = loop or PeriodicLoop(node.settings.period_s, capacity=min(n_ticks or STATS_CAPACITY, STATS_CAPACITY))
    cmd_id = node.protocol["TorqueCommand"].frame_id
    status_id = node.protocol["ControllerStatus"].frame_id
    offset_wall = time.time() - monotonic_ns() / 1e9  # deadlines are monotonic; frame times wall
    every = node.settings.status_every_ticks

    def read(tick, deadline_ns):
        deadline_wall = deadline_ns / 1e9 + offset_wall
        while (frame := io.recv(0.0)) is not None:
            node.ingest(frame.frame_id, frame.data, tick, frame.timestamp, deadline_wall)

    def update(tick, deadline_ns, _):
        return node.update(tick, deadline_ns)

    def write(tick, tau):
        io.send(cmd_id, node.command_frame(tau))
        if tick % every == 0:
            io.send(status_id, node.status_frame(loop.stats.misses))

    stats = loop.run(read, update, write, n_ticks, stop)
    node.report.timing = stats.summary()
    return node.report


def run_lockstep(node: ControllerNode, io, n_ticks: int, stop=lambda: False) -> NodeReport:
    """The node driven by the plant: each tick waits for a frame of every state kind (valid
    or not), or lockstep_gap_s, or the watchdog, then updates and answers one command."""
    stats = TimingStats(min(n_ticks, STATS_CAPACITY))
    cmd_id = node.protocol["TorqueCommand"].frame_id
    status_id = node.protocol["ControllerStatus"].frame_id
    state_ids = {node.protocol[n].frame_id for n in STATE_FRAMES}
    settings = node.settings
    tick = 0
    while tick < n_ticks and not stop():
        arrived: set[int] = set()
        t_first = None
        read_ns = 0
        wait_start = monotonic_ns()
        while arrived != state_ids:
            now = monotonic_ns()
            if t_first is not None and now - t_first > settings.lockstep_gap_s * 1e9:
                break
            if now - wait_start > settings.watchdog_s * 1e9:
                break
            frame = io.recv(min(settings.lockstep_gap_s, settings.watchdog_s))
            if frame is None:
                continue
            t0 = monotonic_ns()
            if frame.frame_id in state_ids:
                arrived.add(frame.frame_id)
                t_first = t_first or t0
            node.ingest(frame.frame_id, frame.data, tick)
            read_ns += monotonic_ns() - t0
        if not arrived and node.peer_seen_ns is None:
            continue  # the plant has not started: wait, commanding nothing
        t1 = monotonic_ns()
        tau = node.update(tick)
        t2 = monotonic_ns()
        io.send(cmd_id, node.command_frame(tau))
        if tick % settings.status_every_ticks == 0:
            io.send(status_id, node.status_frame())
        t3 = monotonic_ns()
        stats.record(0, read_ns, t2 - t1, t3 - t2)
        tick += 1
    node.report.timing = stats.summary()
    return node.report
