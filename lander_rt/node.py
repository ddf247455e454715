"""The controller node of one leg: frames in, the core's law and supervisor, a command out.

Each tick the node takes the newest valid state frames (hip, knee, foot force; accepted by the
one rule of ``lander_rt.protocol.acceptance``), runs the core's impedance law and then its
supervisor step (``lrt_supervisor_step``, the same C function the lockstep simulation runs), and
sends the command that step decides: the law's torque when ACTIVE, zero torque when INACTIVE
or in FAULT (docs/supervisor.md). The frame carries the law's status bits of the tick; the
ControllerStatus heartbeat their union since the last one.

The node feeds the supervisor the age of each input in ticks (since its last valid frame), the
arm/disarm/reset requests of NodeCommand frames, and whether the peer is alive: in real time,
a valid frame within ``watchdog_s``; in lockstep the peer is alive until it has been silent for
``peer_limit_s``. Either way a silence of ``peer_limit_s`` ends the run (exit code 4 on the
command line), and so does the plant's EndOfRun.

Two drivers: ``run_realtime`` at a fixed 1 kHz on absolute deadlines, and ``run_lockstep``,
where a tick is closed by the arrival of one frame of each state kind, valid or not, and
never by a timeout, so that no wall clock changes what is computed.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from lander_rt import config
from lander_rt.config import setting
from lander_rt.core import Controller, Fault, Lifecycle, Request, Status, Supervisor, TorqueResult
from lander_rt.loop import PERIOD_S, STATS_CAPACITY, STATUS_EVERY_TICKS, PeriodicLoop, TimingStats, monotonic_ns
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import STATE_FRAMES, Protocol
from lander_rt.protocol.rejection import UNKNOWN_FRAME, Rejection, RejectionCounts

# NodeCommand.Request values (lander.dbc) and the supervisor's request bits.
NODE_COMMAND_REQUESTS = {1: Request.ARM, 2: Request.DISARM, 3: Request.RESET}
# The status bits a TorqueCommand carries, in its signals' order after TauHip, TauKnee.
COMMAND_STATUS_BITS = (Status.TORQUE_SATURATED, Status.NEAR_SINGULAR, Status.JOINT_LIMIT,
                       Status.NONFINITE_INPUT | Status.NONFINITE_OUTPUT)
MAX_WAIT_S = 3600.0  # the longest watchdog or peer limit accepted
MAX_AGE_TICKS = 2**30  # an input's age, capped (the supervisor's int32; any age past the budget is stale)


@dataclass(frozen=True)
class NodeSettings:
    """The node's settings; the command line's options and their defaults come from here."""

    stale_budget_ticks: int | None = setting(
        None, "--stale-budget", "ticks before an input is stale (default: the lander file's "
        "supervisor.stale_budget_ticks)", int)
    arm_fresh_ticks: int | None = setting(
        None, "--arm-fresh", "every input fresh this many ticks before arming takes effect (default: the "
        "lander file's supervisor.arm_fresh_ticks)", int)
    watchdog_s: float = setting(0.1, "--watchdog", "real time: no valid frame for this long, s, is a dead peer: "
                                                   "FAULT PEER_TIMEOUT")
    peer_limit_s: float = setting(30.0, "--peer-limit", "a peer silent this long, s, ends the run with exit "
                                                        "code 4 (in lockstep, with FAULT PEER_TIMEOUT)")
    period_s: float = PERIOD_S                      # control period
    status_every_ticks: int = STATUS_EVERY_TICKS    # ControllerStatus at 10 Hz

    def __post_init__(self):
        for name in ("watchdog_s", "peer_limit_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 < v <= MAX_WAIT_S):
                raise ValueError(f"{name} = {v!r} s must be in (0, {MAX_WAIT_S:g}] s")
        if self.peer_limit_s < self.watchdog_s:
            raise ValueError(f"peer_limit_s = {self.peer_limit_s!r} s must not be shorter than watchdog_s = "
                             f"{self.watchdog_s!r} s: the node must reach its safe state before the run ends")
        if not (0 < self.period_s <= 1.0 and self.status_every_ticks >= 1):
            raise ValueError(f"invalid node settings: {self}")

    def supervision(self, lander: config.LanderConfig) -> config.SupervisorSettings:
        """The lander file's supervisor settings with this node's overrides (ConfigError if invalid)."""
        overrides = {k: v for k, v in (("stale_budget_ticks", self.stale_budget_ticks),
                                       ("arm_fresh_ticks", self.arm_fresh_ticks)) if v is not None}
        data = {**lander.supervisor.model_dump(), **overrides}
        return config.parse(config.SupervisorSettings, data, "the node's options")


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

    transitions: list = field(default_factory=list)   # (tick, lifecycle name, fault name)
    rejected: RejectionCounts = field(default_factory=RejectionCounts)
    lost: dict = field(default_factory=dict)          # frame kind -> frames lost in sequence
    activation_tick: int | None = None
    ticks: int = 0
    commands_sent: int = 0
    ended_by: str = "running"                         # ticks, stop, end_of_run, end_of_recording, peer_limit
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
            "ended_by": self.ended_by,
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
        supervision = settings.supervision(controller.lander)
        self.stale_budget_ticks = supervision.stale_budget_ticks
        self.supervisor = Supervisor(supervision, controller, armed)
        self.report = NodeReport()
        self.kinds = {name: _Kind(self._acceptance(name, self.stale_budget_ticks + 1)) for name in STATE_FRAMES}
        self._state_ids = {protocol[name].frame_id: name for name in STATE_FRAMES}
        self._command_codec = protocol["TorqueCommand"]
        self._status_codec = protocol["ControllerStatus"]
        self._node_command_id = protocol["NodeCommand"].frame_id
        self._plant_status_id = protocol["PlantStatus"].frame_id
        self._requests = self._acceptance("NodeCommand", e2e.COUNTER_MODULO - 1)
        self._plant_status = self._acceptance("PlantStatus", e2e.COUNTER_MODULO - 1)
        self._plant_status_fields = [s.name for s in protocol["PlantStatus"].signals]
        self._pending = Request.NONE
        self._law_status = 0
        self._status_union = 0
        self._command_counter = 0
        self._status_counter = 0
        self.peer_seen_ns: int | None = None
        self.peer_ended = False       # the plant's PlantStatus said EndOfRun
        self.peer_diverged = False    # ... and Diverged
        self.report.transitions.append((0, self.state.name, self.fault.name))

    @property
    def state(self) -> Lifecycle:
        return self.supervisor.lifecycle

    @property
    def fault(self) -> Fault:
        return self.supervisor.fault

    def _acceptance(self, name: str, max_delta: int) -> Acceptance:
        return Acceptance(self.protocol[name], self.report.rejected, self.report.lost, max_delta)

    # ------------------------------------------------------------------ frames in
    def ingest(self, frame_id: int, data: bytes, tick: int, rx_wall_s: float | None = None,
               deadline_wall_s: float | None = None) -> str | None:
        """Take one received frame at node tick ``tick``. Returns the state kind updated, or None.

        In real time, a frame received longer than the stale budget before the tick's
        deadline (rx_wall_s against deadline_wall_s) is late: rejected, never acted on.
        """
        name = self._state_ids.get(frame_id)
        if name is None:
            if frame_id == self._node_command_id:
                values = self._requests.accept(data)
                if values is not None:
                    self.request(NODE_COMMAND_REQUESTS[int(values[0])])
            elif frame_id == self._plant_status_id:
                values = self._plant_status.accept(data)
                if values is not None:
                    status = dict(zip(self._plant_status_fields, values))
                    self.peer_ended = self.peer_ended or bool(status["EndOfRun"])
                    self.peer_diverged = self.peer_diverged or bool(status["Diverged"])
            elif frame_id not in self.protocol.by_id or frame_id < 0:
                self.report.rejected.count(UNKNOWN_FRAME, Rejection.UNKNOWN_ID)
            return None
        late = (rx_wall_s is not None and deadline_wall_s is not None
                and deadline_wall_s - rx_wall_s > self.stale_budget_ticks * self.settings.period_s)
        kind = self.kinds[name]
        values = kind.acceptance.accept(data, late)
        if values is None:
            return None
        kind.values = values
        kind.fresh_tick = tick
        kind.seen = True
        self.peer_seen_ns = monotonic_ns()
        return name

    def request(self, request: Request) -> None:
        """Arm, disarm, or reset a latched fault (to INACTIVE: arming is needed again); applied at
        the next update, in the order reset, disarm, arm. A reset of a latched fault restarts the
        inputs at once: frames from here on start them afresh."""
        self._pending |= request
        if request & Request.RESET and self.state == Lifecycle.FAULT:
            self._restart_inputs()

    # ------------------------------------------------------------------ one tick
    def update(self, tick: int, now_ns: int | None = None, peer_alive: bool | None = None) -> tuple[float, float]:
        """The law and the supervisor for one tick: the torques (N m) the command frame will carry.

        ``peer_alive``: given by the lockstep driver; else the real-time watchdog decides.
        """
        kinds = [self.kinds[n] for n in STATE_FRAMES]
        if peer_alive is None:
            now_ns = monotonic_ns() if now_ns is None else now_ns
            peer_alive = self.peer_seen_ns is None or now_ns - self.peer_seen_ns <= self.settings.watchdog_s * 1e9
        law: TorqueResult | None = None
        if all(k.seen for k in kinds):
            (q1, dq1), (q2, dq2), (f_imp, f_f) = (k.values for k in kinds)
            law = self.controller.torque(q1, q2, dq1, dq2, f_imp, f_f)
        else:
            q1 = q2 = 0.0
        ages = [min(tick - k.fresh_tick, MAX_AGE_TICKS) if k.seen else -1 for k in kinds]
        before = (self.state, self.fault)
        tau = self.supervisor.step(law, q1, q2, ages, peer_alive, int(self._pending))
        self._pending = Request.NONE
        self._law_status = law.status if law is not None else 0
        self._status_union |= self._law_status
        self.report.ticks = tick + 1
        if (self.state, self.fault) != before:
            self.report.transitions.append((tick, self.state.name, self.fault.name))
            if self.state == Lifecycle.ACTIVE and self.report.activation_tick is None:
                self.report.activation_tick = tick
        return tau

    def _restart_inputs(self) -> None:
        """After a reset of a latched fault: every input starts afresh, and the peer's watchdog
        from now (a plant that stays silent is caught again)."""
        for kind in self.kinds.values():
            kind.acceptance.reset()
            kind.seen = False
        self.peer_seen_ns = monotonic_ns()

    # ------------------------------------------------------------------ frames out
    def command_frame(self, tau: tuple[float, float]) -> bytes:
        """The TorqueCommand frame with this tick's status bits; zero torque unless ACTIVE."""
        if self.state != Lifecycle.ACTIVE:
            tau = (0.0, 0.0)
        codec = self._command_codec
        bits = tuple(1.0 if self._law_status & b else 0.0 for b in COMMAND_STATUS_BITS)
        frame = codec.encode(codec.saturate((*tau, *bits)), self._command_counter)
        self._command_counter = (self._command_counter + 1) % e2e.COUNTER_MODULO
        self.report.commands_sent += 1
        return frame

    def status_frame(self, misses: int = 0) -> bytes:
        """ControllerStatus: the lifecycle, the fault, the counters, the status union since the last one."""
        rejected = min(self.report.rejected.total, 65535)
        frame = self._status_codec.encode((int(self.state), int(self.fault), rejected, min(misses, 65535),
                                           self._status_union & 0xFF), self._status_counter)
        self._status_counter = (self._status_counter + 1) % e2e.COUNTER_MODULO
        self._status_union = 0
        return frame


# ---------------------------------------------------------------------- drivers
def _peer_lost(node: ControllerNode, since_ns: int | None, now_ns: int) -> bool:
    return since_ns is not None and now_ns - since_ns > node.settings.peer_limit_s * 1e9


def run_realtime(node: ControllerNode, io, n_ticks: int | None = None, stop=lambda: False,
                 loop: PeriodicLoop | None = None) -> NodeReport:
    """The node at a fixed rate on absolute deadlines: drain frames, update, send. Ends after
    n_ticks, on stop(), on the plant's EndOfRun, or when the peer is silent for peer_limit_s."""
    loop = loop or PeriodicLoop(node.settings.period_s, capacity=min(n_ticks or STATS_CAPACITY, STATS_CAPACITY))
    cmd_id = node.protocol["TorqueCommand"].frame_id
    status_id = node.protocol["ControllerStatus"].frame_id
    offset_wall = time.time() - monotonic_ns() / 1e9  # deadlines are monotonic; frame times wall
    every = node.settings.status_every_ticks
    ended = []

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
        if node.peer_ended:
            ended.append("end_of_run")
        elif _peer_lost(node, node.peer_seen_ns, monotonic_ns()):
            ended.append("peer_limit")

    stats = loop.run(read, update, write, n_ticks, lambda: bool(ended) or stop())
    node.report.ended_by = ended[0] if ended else ("ticks" if n_ticks is not None and stats.ticks >= n_ticks
                                                   else "stop")
    node.report.timing = stats.summary()
    return node.report


def run_lockstep(node: ControllerNode, io, n_ticks: int, stop=lambda: False, poll_s: float = 0.2) -> NodeReport:
    """The node driven by the plant. The node says it is here (ControllerStatus, repeated until the
    plant is heard) and the plant publishes its first tick once it hears that, so that tick is
    published once. A tick is closed by the arrival of one frame of each state kind, valid or not,
    and answered by one command; no timeout closes a tick. Before the plant
    is first heard the node waits; once heard, a silence of peer_limit_s latches FAULT
    PEER_TIMEOUT, sends that tick's zero-torque command and ends the run (``ended_by``
    "peer_limit"). The plant's EndOfRun ends it too, and so does the end of a replayed recording."""
    stats = TimingStats(min(n_ticks, STATS_CAPACITY))
    cmd_id = node.protocol["TorqueCommand"].frame_id
    status_id = node.protocol["ControllerStatus"].frame_id
    state_ids = {node.protocol[n].frame_id for n in STATE_FRAMES}
    plant_ids = state_ids | {node.protocol["PlantStatus"].frame_id}  # what says the plant is alive
    every = node.settings.status_every_ticks
    heard_ns: int | None = None
    tick = 0
    node.report.ended_by = "ticks"
    io.send(status_id, node.status_frame())  # here: the plant waits for this before its first tick
    while tick < n_ticks:
        arrived: set[int] = set()
        read_ns = 0
        peer_alive = True
        while arrived != state_ids:
            if stop():
                node.report.ended_by = "stop"
                break
            frame = io.recv(poll_s)
            now = monotonic_ns()
            if frame is None:
                if heard_ns is None:  # the plant publishes its first tick once it hears the node
                    io.send(status_id, node.status_frame())
                if getattr(io, "exhausted", False):  # a replayed recording has ended
                    node.report.ended_by = "end_of_recording"
                    break
                if _peer_lost(node, heard_ns, now):
                    peer_alive = False
                    break
                continue
            if frame.frame_id in plant_ids:
                heard_ns = now
            if frame.frame_id in state_ids:
                arrived.add(frame.frame_id)
            node.ingest(frame.frame_id, frame.data, tick)
            read_ns += monotonic_ns() - now
            if node.peer_ended:
                break
        if node.report.ended_by in ("stop", "end_of_recording"):
            break
        if node.peer_ended and arrived != state_ids:
            node.report.ended_by = "end_of_run"
            break
        t1 = monotonic_ns()
        tau = node.update(tick, peer_alive=peer_alive)
        t2 = monotonic_ns()
        io.send(cmd_id, node.command_frame(tau))
        if tick % every == 0 or not peer_alive:
            io.send(status_id, node.status_frame())
        stats.record(0, read_ns, t2 - t1, monotonic_ns() - t2)
        tick += 1
        if not peer_alive:
            node.report.ended_by = "peer_limit"
            break
    node.report.timing = stats.summary()
    return node.report
