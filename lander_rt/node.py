"""The controller node: frames in, the core's law and lifecycle, commands out, for one leg on one
bus or a tripod's three legs on three buses (leg i on bus i: the bus is the leg's address).

Each tick the node takes the newest valid state frames of each leg (hip, knee, foot force;
accepted by the one rule of ``lander_rt.protocol.acceptance``), runs the core's impedance law
for each, then the lifecycle step (``lrt_supervisor_step`` for one leg, ``lrt_tripod_lifecycle_step``
over three: the same C functions the lockstep simulations run), and sends on each bus the
command that step decides: the law's torque while that leg is commanded, zero torque when
INACTIVE or in FAULT (docs/supervisor.md). The frame carries the law's status bits of the tick;
the ControllerStatus heartbeat on each bus the lander's lifecycle, that leg's fault, and the
union of that leg's status bits since the last one. NodeCommand is accepted on any bus and acts
on the whole lander; the IMU frames (bus 0) are checked and kept, not used by the law.

The node feeds the lifecycle the age of each input in ticks (since its last valid frame), the
arm/disarm/reset requests of NodeCommand frames, and whether the peer is alive: in real time,
a valid state frame on that leg's bus within ``watchdog_s`` (one dead bus faults its leg, and the
policy decides the others); in lockstep the peer is alive until it has been silent for
``peer_limit_s``. Either way a silence of ``peer_limit_s`` on every bus ends the run (exit code 4
on the command line), and so does the plant's EndOfRun.

Two drivers: ``run_realtime`` at a fixed 1 kHz on absolute deadlines, and ``run_lockstep``,
where a tick is closed by the tick's own frames: of each state kind on every bus, the first that
passes the acceptance rule with the tick's alive counter (tick mod 15, the tick key). A frame that
does not (corrupt, a duplicate, babble, a replay, another tick's) is counted and closes nothing;
what has already arrived when a tick closes is counted against that tick before the node answers
(it cannot be an answer to the command not yet sent). A tick's frame that never comes is asked for
again: the node sends its last command again after ``retransmit_s`` (at once when a frame of a kind
still missing was rejected), and the plant answers a repeated command with its frames again. No
wall clock changes what is computed, only when (docs/supervisor.md, "Lockstep").

NodeCommand changes the lifecycle, so it must be fresh: it is acted on only when it carries the
node's current challenge (NodeChallenge, sent every 100 ms and at once after each change), and the
node draws a new challenge after each command it accepts; a command replayed from earlier in this
run or from another run's log carries a stale one and is refused (``not_fresh``). PlantStatus's
Tick must grow (in lockstep: be the tick's).
"""
from __future__ import annotations

import secrets
import time
from dataclasses import dataclass, field

import numpy as np

from lander_rt import config
from lander_rt.config import setting
from lander_rt.core import (Controller, Fault, GainScheduler, LegSample, Lifecycle, Request, Status, Supervisor,
                            TorqueResult, TripodLifecycle, leg_sample)
from lander_rt.loop import PERIOD_S, STATS_CAPACITY, STATUS_EVERY_TICKS, PeriodicLoop, TimingStats, monotonic_ns
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance, total_lost
from lander_rt.protocol.codec import IMU_FRAMES, NAV_FRAME, STATE_FRAMES, Protocol
from lander_rt.protocol.rejection import UNKNOWN_FRAME, Rejection, RejectionCounts
from lander_rt.schedule import NODE_MAX_BANDS

# NodeCommand.Request values (lander.dbc) and the supervisor's request bits.
NODE_COMMAND_REQUESTS = {1: Request.ARM, 2: Request.DISARM, 3: Request.RESET}
# The status bits a TorqueCommand carries, in its signals' order after TauHip, TauKnee.
COMMAND_STATUS_BITS = (Status.TORQUE_SATURATED, Status.NEAR_SINGULAR, Status.JOINT_LIMIT,
                       Status.NONFINITE_INPUT | Status.NONFINITE_OUTPUT)
MAX_WAIT_S = 3600.0  # the longest watchdog or peer limit accepted
MAX_AGE_TICKS = 2**30  # an input's age, capped (the supervisor's int32; any age past the budget is stale)
AGES_CAPACITY = 1 << 16  # state-frame ages kept per bus for the timing report (the newest)
NAV_STALE_TICKS = 200    # a navigation estimate older than 200 ms is no longer valid (docs/schedule.md)
PLANT_TICK_MODULO = 1 << 24  # PlantStatus.Tick's range
PLANT_STATUS_CONFIRM = 2  # PlantStatus in a row that must say EndOfRun (or Diverged) before the node takes it
ENDED_FRAMES = 2  # lockstep: TickRequest Ended frames on each bus once the EndOfRun is taken (one may be lost)
# Lockstep: ticks in a row on which a bus brought a conflicting state frame (a valid frame of a tick taken, with
# other contents) before the node ends the run as not one plant's. A babbled frame conflicts by chance with odds
# of about 1 in 4096 (its counter 1 in 16, the CRC 1 in 256): three ticks in a row are not babble.
SECOND_SENDER_TICKS = 3


class SchedulerTooLarge(ValueError):
    """A gain schedule with more bands than ControllerStatus.GainBand can say."""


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
    retransmit_s: float = setting(0.05, "--retransmit", "lockstep: the tick's frames not all here after this "
                                  "long, s: the node sends its last command again (the plant answers with its "
                                  "frames again); wall clock decides when, never what")
    period_s: float = PERIOD_S                      # control period
    status_every_ticks: int = STATUS_EVERY_TICKS    # ControllerStatus at 10 Hz

    def __post_init__(self):
        for name in ("watchdog_s", "peer_limit_s", "retransmit_s"):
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


class FrameAges:
    """Real time: how long before its tick's deadline each accepted state frame of one bus was
    received, s (the newest AGES_CAPACITY kept; the count and the maximum over all)."""

    def __init__(self, capacity: int = AGES_CAPACITY):
        self._ages = np.zeros(capacity)
        self.count = 0
        self.max_s = -np.inf

    def record(self, age_s: float) -> None:
        self._ages[self.count % len(self._ages)] = age_s
        self.count += 1
        if age_s > self.max_s:
            self.max_s = age_s

    def summary(self) -> dict | None:
        if self.count == 0:
            return None
        v = self._ages[: min(self.count, len(self._ages))] * 1e6
        return {"frames": self.count, "p50_us": float(np.percentile(v, 50)), "p99_us": float(np.percentile(v, 99)),
                "max_us": self.max_s * 1e6}


class BusLink:
    """One bus's side of the node: the state frames of the leg on it (the bus is the leg's
    address), the NodeCommand and PlantStatus frames heard on it, and the node's frames out on it,
    each kind with its own E2E alive counter. Rejections count here and in the node's totals."""

    def __init__(self, protocol: Protocol, bus: int, stale_budget_ticks: int, rejected: RejectionCounts,
                 lost: dict):
        self.bus = bus
        self.rejected = rejected
        self.lost = lost
        self.kinds = {name: _Kind(self._acceptance(protocol, name, stale_budget_ticks + 1)) for name in STATE_FRAMES}
        self._kinds = tuple(self.kinds.values())  # hip, knee, foot force: the per-tick order
        self._earlier = {id(k): self._kinds[:i] for i, k in enumerate(self._kinds)}  # the kinds sent before each
        self.requests = self._acceptance(protocol, "NodeCommand", e2e.COUNTER_MODULO - 1)
        self.plant_status = self._acceptance(protocol, "PlantStatus", e2e.COUNTER_MODULO - 1)
        self.plant_tick: int | None = None  # the newest PlantStatus.Tick accepted on this bus
        self.plant_behind = False           # lockstep: its last PlantStatus says it has not taken the last command
        self.end_votes = self.diverged_votes = 0  # PlantStatus in a row saying EndOfRun, Diverged
        self.mode_votes = 0                 # ... saying the other mode (lockstep, real time) than the node's
        self.conflict_tick: int | None = None  # lockstep: the last tick a conflicting state frame came
        self.conflict_ticks = 0             # ... and the ticks in a row (to it) that brought one
        self.refused_since_valid = 0        # state frames refused since the last one taken (a peer limit says it)
        self.imu = {name: self._acceptance(protocol, name, e2e.COUNTER_MODULO - 1) for name in IMU_FRAMES
                    if bus in protocol[name].buses}
        self.imu_values: dict[str, tuple] = {}   # the newest valid IMU frames (logged, not used by the law)
        self.nav = self._acceptance(protocol, NAV_FRAME, e2e.COUNTER_MODULO - 1) if bus in protocol[NAV_FRAME].buses \
            else None
        self.ages = FrameAges()
        self.law_status = 0
        self.status_union = 0
        self.command_counter = 0
        self.status_counter = 0
        self.challenge_counter = 0
        self.request_counter = 0
        self.last_command: bytes | None = None  # lockstep: the last TorqueCommand sent, sent again if asked
        self.peer_seen_ns: int | None = None

    def _acceptance(self, protocol: Protocol, name: str, max_delta: int) -> Acceptance:
        return Acceptance(protocol[name], self.rejected, self.lost, max_delta)

    def ready(self, kind: _Kind, tick: int) -> bool:
        """Lockstep: whether the kinds the plant sends before ``kind`` each tick (hip, knee, foot force)
        have been taken for ``tick``: the tick's frames are taken in the order they are sent, so a
        babbled frame that trails the tick before and passes E2E by chance with this tick's key
        (1 in 256 x 15) is refused as ``order``, not taken ahead of the genuine one."""
        return all(k.acceptance.took(tick) for k in self._earlier[id(kind)])

    def input_ages(self, tick: int) -> list[int]:
        """Each state input's age in ticks since its last valid frame (-1: none yet)."""
        return [min(tick - k.fresh_tick, MAX_AGE_TICKS) if k.seen else -1 for k in self._kinds]

    def law_inputs(self) -> LegSample | None:
        """The leg's inputs from the newest valid frames of each kind; None until each kind has one."""
        hip, knee, force = self._kinds
        if not (hip.seen and knee.seen and force.seen):
            return None
        (q1, dq1), (q2, dq2), (f_imp, f_f) = hip.values, knee.values, force.values  # each frame's two signals
        return leg_sample(q1, q2, dq1, dq2, f_imp, f_f)

    def restart(self) -> None:
        """After a reset of its leg's latched fault: every input starts afresh (any alive counter is
        accepted next), and the bus's watchdog from now (a bus that stays silent is caught again)."""
        for kind in self.kinds.values():
            kind.acceptance.reset()
            kind.seen = False
        self.peer_seen_ns = monotonic_ns()

    def expect_copies(self, tick: int) -> None:
        """Lockstep: the plant was asked for tick ``tick``'s frames again: one copy of each is its answer."""
        for kind in self._kinds:
            kind.acceptance.expect_copy(tick)

    def copies(self) -> int:
        """Lockstep: copies of state frames already taken, received in answer to an ask (not rejections)."""
        return sum(kind.acceptance.copies for kind in self._kinds)

    def resynced(self) -> dict[str, int]:
        """State kinds resynchronised after a gap beyond the budget (real time), by name."""
        return {name: n for kind in self._kinds for name, n in kind.acceptance.resynced.items()}

    def report(self) -> dict:
        return {"bus": self.bus, "rejected": self.rejected.by_frame(), "rejected_by_reason": self.rejected.by_reason(),
                "lost": dict(self.lost), "resynced": self.resynced(), "copies": self.copies(),
                "state_frame_age": self.ages.summary()}


@dataclass
class NodeReport:
    """What a run leaves: lifecycle events, rejections, timing. Written to the run's log."""

    transitions: list = field(default_factory=list)   # (tick, lifecycle name, fault name)
    rejected: RejectionCounts = field(default_factory=RejectionCounts)
    lost: dict = field(default_factory=dict)          # frame kind -> frames lost in sequence
    activation_tick: int | None = None
    inputs_tick: int | None = None                    # the first tick with a valid sample of every input
    ticks: int = 0
    commands_sent: int = 0
    ended_by: str = "running"                         # ticks, stop, end_of_run, end_of_recording, peer_limit
    timing: dict | None = None
    realtime_notes: list = field(default_factory=list)
    legs: list = field(default_factory=list)          # a tripod: each leg's (bus's) BusLink.report()
    leg_transitions: list = field(default_factory=list)  # a tripod: (tick, leg, lifecycle name, fault name)
    schedule: dict | None = None                      # a gain schedule's band, latch and counts
    asked: int = 0                                    # lockstep: TickRequests sent (a tick's frames late or corrupt)
    retransmitted: int = 0                            # lockstep: commands sent again (the plant had not taken one)
    copies: int = 0                                   # lockstep: state frames received twice because asked for
    refused_commands: int = 0                         # NodeCommand frames refused as not fresh
    plant: dict = field(default_factory=lambda: {"held_ticks": 0, "command_timeouts": 0})  # what PlantStatus said
    lander: dict | None = None                        # the lander and gains files flown, with their CRCs

    def as_dict(self) -> dict:
        out = {
            "ticks": self.ticks,
            "commands_sent": self.commands_sent,
            "activation_tick": self.activation_tick,
            "inputs_tick": self.inputs_tick,
            "transitions": self.transitions,
            "rejected": self.rejected.by_frame(),
            "rejected_by_reason": self.rejected.by_reason(),
            "lost": dict(self.lost),
            "ended_by": self.ended_by,
            "timing": self.timing,
            "realtime_notes": self.realtime_notes,
            "asked": self.asked,
            "retransmitted": self.retransmitted,
            "copies": self.copies,
            "refused_commands": self.refused_commands,
            "plant": dict(self.plant),
        }
        if self.lander is not None:
            out["flies"] = self.lander
        if self.legs:
            out["legs"] = self.legs
            out["leg_transitions"] = self.leg_transitions
        if self.schedule is not None:
            out["schedule"] = self.schedule
        return out


class ControllerNode:
    """The node's logic, without transport or clock: frames in, commands out.

    ``legs=1``: one leg on one bus, its lifecycle ``lrt_supervisor_step``. ``legs=3``: a tripod,
    leg i on bus i, the lander's lifecycle ``lrt_tripod_lifecycle_step`` over the three laws
    (the lander file's ``tripod_lifecycle.leg_fault_policy`` unless ``policy`` is given).
    """

    def __init__(self, controller: Controller, protocol: Protocol, settings: NodeSettings = NodeSettings(),
                 armed: bool = False, legs: int = 1, policy: str | None = None, schedule=None):
        if legs not in (1, TripodLifecycle.legs):
            raise ValueError(f"legs = {legs!r}: a node serves one leg or a tripod's {TripodLifecycle.legs}")
        self.controller = controller
        self.protocol = protocol
        self.settings = settings
        self.legs = legs
        supervision = settings.supervision(controller.lander)
        self.stale_budget_ticks = supervision.stale_budget_ticks
        if legs == 1:
            self.supervisor = Supervisor(supervision, controller, armed)
        else:
            lifecycle = controller.lander.tripod_lifecycle
            if policy is not None:
                lifecycle = config.parse(config.TripodLifecycleSettings, {**lifecycle.model_dump(),
                                                                          "leg_fault_policy": policy},
                                         "the node's --leg-fault-policy")
            self.supervisor = TripodLifecycle(supervision, lifecycle, controller, armed)
        self.report = NodeReport()
        self.links = [BusLink(protocol, bus, self.stale_budget_ticks,
                              self.report.rejected if legs == 1 else RejectionCounts(self.report.rejected),
                              self.report.lost if legs == 1 else {}) for bus in range(legs)]
        self._force_kinds = tuple(link.kinds["FootForce"] for link in self.links)  # a schedule's sensed force, per tick
        self._state_ids = {protocol[name].frame_id: name for name in STATE_FRAMES}
        self._own_ids = {m.frame_id: name for name, m in protocol.messages.items() if m.senders == ("Controller",)}
        self._command_codec = protocol["TorqueCommand"]
        self._status_codec = protocol["ControllerStatus"]
        self._node_command_id = protocol["NodeCommand"].frame_id
        self._plant_status_id = protocol["PlantStatus"].frame_id
        self._imu_ids = {protocol[name].frame_id: name for name in IMU_FRAMES}
        self._plant_status_fields = [s.name for s in protocol["PlantStatus"].signals]
        self._nav_id = protocol[NAV_FRAME].frame_id
        # A gain schedule (lander_rt.schedule.LoadedSchedule): its selector and latch, stepped before the laws.
        self.scheduler = GainScheduler(controller.lander, schedule) if schedule is not None else None
        if self.scheduler is not None and len(schedule.gains) > NODE_MAX_BANDS:
            raise SchedulerTooLarge(f"{len(schedule.gains)} bands; ControllerStatus carries the band in two bits: "
                                    f"at most {NODE_MAX_BANDS}")
        self._nav_value = 0.0             # m/s: the newest valid estimate
        self._nav_valid_flag = False
        self._nav_tick: int | None = None  # the tick it was taken
        self._nav_fresh = False
        self._pending = Request.NONE
        self.peer_ended = False       # the plant's PlantStatus said EndOfRun
        self.end_tick: int | None = None  # ... the Tick it said then (mod 2^24)
        self.peer_diverged = False    # ... and Diverged
        self.lockstep = False         # run_lockstep sets it: state frames are taken by the tick key
        self.out_of_step = False      # lockstep: the plant said it is a tick ahead (it took a forged command)
        self.second_plant = False     # lockstep: SECOND_SENDER_TICKS ticks in a row brought conflicting state frames
        self.wrong_mode = False       # the plant runs in the other mode (PlantStatus Mode): the run cannot go on
        self.plant_heard = False      # a valid frame of the plant's was taken (the lockstep driver resets it)
        self._plant_timed_out = False
        self._tick_request = protocol["TickRequest"]
        self._challenge_id = protocol["NodeChallenge"].frame_id
        self._challenge_codec = protocol["NodeChallenge"]
        self.challenge = secrets.randbits(32)  # what the next NodeCommand must carry
        self._challenge_due = True    # sent at the next send phase (and with every status)
        self.report.transitions.append((0, self.state.name, self.fault.name))
        self._state_key = self.supervisor.state_key()

    @property
    def state(self) -> Lifecycle:
        return self.supervisor.lifecycle

    @property
    def fault(self) -> Fault:
        return self.supervisor.fault

    @property
    def kinds(self) -> dict:
        """The single leg's state kinds (its one bus's)."""
        return self.links[0].kinds

    @property
    def peer_seen_ns(self) -> int | None:
        """The last valid state frame on any bus (monotonic ns), None before the first."""
        seen = [link.peer_seen_ns for link in self.links if link.peer_seen_ns is not None]
        return max(seen) if seen else None

    # ------------------------------------------------------------------ frames in
    def ingest(self, frame_id: int, data: bytes, tick: int, rx_wall_s: float | None = None,
               deadline_wall_s: float | None = None, bus: int = 0) -> str | None:
        """Take one frame received on ``bus`` at node tick ``tick``. Returns the state kind updated, or None.

        In real time, a frame received longer than the stale budget before the tick's
        deadline (rx_wall_s against deadline_wall_s) is late: rejected, never acted on.
        """
        link = self.links[bus]
        name = self._state_ids.get(frame_id)
        if name is None:
            if frame_id == self._node_command_id:
                values = link.requests.accept_unsequenced(data)  # fresh by its challenge, not its counter
                if values is not None:
                    self._node_command(link, int(values[0]), int(values[1]))
            elif frame_id == self._plant_status_id:
                values = link.plant_status.accept(data)
                if values is not None:
                    self._plant_status(link, dict(zip(self._plant_status_fields, values)), tick)
            elif frame_id == self._nav_id:
                if link.nav is None:  # the DBC does not put it on this bus
                    link.rejected.count(NAV_FRAME, Rejection.UNKNOWN_ID)
                elif (values := link.nav.accept(data)) is not None:
                    self._nav_valid_flag, self._nav_value = bool(values[0]), values[1]
                    self._nav_tick = tick
                    self._nav_fresh = True
            elif frame_id in self._imu_ids:
                imu = link.imu.get(self._imu_ids[frame_id])
                if imu is None:  # an IMU frame on a bus the DBC does not put it on
                    link.rejected.count(self._imu_ids[frame_id], Rejection.UNKNOWN_ID)
                elif (values := imu.accept(data)) is not None:
                    link.imu_values[self._imu_ids[frame_id]] = values
            elif frame_id in self._own_ids:  # a bus never gives a sender its own frames: another node's
                link.rejected.count(self._own_ids[frame_id], Rejection.FOREIGN)
            elif frame_id not in self.protocol.by_id or frame_id < 0:
                link.rejected.count(UNKNOWN_FRAME, Rejection.UNKNOWN_ID)
            return None
        kind = link.kinds[name]
        if self.lockstep:
            age_s = None
            values = kind.acceptance.accept_tick(data, tick, ready=link.ready(kind, tick))
            if kind.acceptance.last_reason == Rejection.CONFLICTING and link.conflict_tick != tick:
                link.conflict_ticks = link.conflict_ticks + 1 if link.conflict_tick == tick - 1 else 1
                link.conflict_tick = tick
                self.second_plant = self.second_plant or link.conflict_ticks >= SECOND_SENDER_TICKS
        else:
            age_s = None if rx_wall_s is None or deadline_wall_s is None else deadline_wall_s - rx_wall_s
            late = age_s is not None and age_s > self.stale_budget_ticks * self.settings.period_s
            values = kind.acceptance.accept(data, late)
        if values is None:
            link.refused_since_valid += 1
            return None
        link.refused_since_valid = 0
        link.peer_seen_ns = monotonic_ns()
        self.plant_heard = True
        if not values[2]:  # Valid = 0: the sensor has no reading; the frame is the plant's, its values are not
            link.rejected.count(name, Rejection.NOT_VALID)
            return name
        kind.values = values[:2]
        kind.fresh_tick = tick
        kind.seen = True
        if age_s is not None:
            link.ages.record(age_s)
        return name

    def maybe_corrupted(self, bus: int, frame) -> bool:
        """Lockstep: whether a state frame just rejected may be the tick's own, corrupted (any reason but
        ``repeated``, ``conflicting`` and ``order``: another frame of a tick already taken, or one that came
        ahead of the kinds before it, says nothing of the one awaited)."""
        kind = self.links[bus].kinds.get(self._state_ids.get(frame.frame_id))
        return kind is not None and kind.acceptance.last_reason not in (Rejection.REPEATED, Rejection.CONFLICTING,
                                                                          Rejection.ORDER)

    def _node_command(self, link: BusLink, request: int, challenge: int) -> None:
        """A NodeCommand that passed E2E: acted on only with the current challenge (fresh), which is then
        replaced; else refused and counted (a replay, or a command from another run)."""
        if challenge != self.challenge:
            link.rejected.count("NodeCommand", Rejection.NOT_FRESH)
            self.report.refused_commands += 1
            return
        self.request(NODE_COMMAND_REQUESTS[request])
        self.challenge = secrets.randbits(32)
        self._challenge_due = True

    def _plant_status(self, link: BusLink, status: dict, tick: int) -> None:
        """A PlantStatus that passed E2E: its Tick must not fall back (a replayed one does; in lockstep it is
        the tick's or the one before), then what it says is taken."""
        link.mode_votes = link.mode_votes + 1 if bool(status["Mode"]) != self.lockstep else 0
        self.wrong_mode = self.wrong_mode or link.mode_votes >= PLANT_STATUS_CONFIRM  # (its ticks say nothing then)
        plant_tick = int(status["Tick"])
        ahead = None if link.plant_tick is None else (plant_tick - link.plant_tick) % PLANT_TICK_MODULO
        behind = (tick - plant_tick) % PLANT_TICK_MODULO  # lockstep: 0, or 1 when it has not taken the last command
        if ahead is not None and not 0 <= ahead < PLANT_TICK_MODULO // 2 or (self.lockstep and behind > 1):
            link.rejected.count("PlantStatus", Rejection.NOT_FRESH)
            if self.lockstep and behind == PLANT_TICK_MODULO - 1:
                self.out_of_step = True  # the plant is a tick ahead: it took a command this node did not send
            return
        link.plant_tick = plant_tick
        link.plant_behind = self.lockstep and behind == 1
        self.plant_heard = True
        # The run's end and a diverged plant, taken from two PlantStatus in a row that say so: a babbled
        # frame that passes E2E (one in 256 of the CRC, inside the counter's window) is one, not two.
        link.end_votes = link.end_votes + 1 if status["EndOfRun"] else 0
        link.diverged_votes = link.diverged_votes + 1 if status["Diverged"] else 0
        if not self.peer_ended and link.end_votes >= PLANT_STATUS_CONFIRM:
            self.peer_ended, self.end_tick = True, plant_tick
        self.peer_diverged = self.peer_diverged or link.diverged_votes >= PLANT_STATUS_CONFIRM
        self.report.plant["held_ticks"] += int(status["HeldTicks"])
        timed_out = bool(status["CommandTimeout"])
        if timed_out and not self._plant_timed_out:
            self.report.plant["command_timeouts"] += 1
        self._plant_timed_out = timed_out

    def request(self, request: Request) -> None:
        """Arm, disarm, or reset a latched fault (to INACTIVE: arming is needed again); applied at
        the next update, in the order reset, disarm, arm. A reset of a latched fault restarts the
        inputs at once: frames from here on start them afresh. A tripod's requests are the lander's."""
        self._pending |= request
        if request & Request.RESET:
            for leg, link in enumerate(self.links):  # each leg in FAULT (a tripod's lander may be DEGRADED)
                if self.supervisor.leg_lifecycle(leg) == Lifecycle.FAULT:
                    link.restart()

    # ------------------------------------------------------------------ one tick
    def update(self, tick: int, now_ns: int | None = None, peer_alive: bool | None = None) -> tuple[float, ...]:
        """The laws and the lifecycle for one tick: the torques (N m) the command frames will carry,
        (hip, knee) for one leg, (hip 0, knee 0, hip 1, ... knee 2) for a tripod.

        ``peer_alive``: given by the lockstep driver; else each bus's real-time watchdog decides.
        """
        if peer_alive is None:
            now_ns = monotonic_ns() if now_ns is None else now_ns
            limit = self.settings.watchdog_s * 1e9
            alive = [link.peer_seen_ns is None or now_ns - link.peer_seen_ns <= limit for link in self.links]
        else:
            alive = [peer_alive] * self.legs
        laws: list[TorqueResult | None] = []
        qs = []
        torque = self.controller.torque if self.scheduler is None else self._scheduled_law(tick).torque
        for link in self.links:
            inputs = link.law_inputs()
            if inputs is None:
                laws.append(None)
                qs.append((0.0, 0.0))
                link.law_status = 0
                continue
            law = torque(*inputs)
            laws.append(law)
            qs.append(inputs[:2])  # (q1, q2)
            link.law_status = law.status
            link.status_union |= law.status
        if self.report.inputs_tick is None and all(law is not None for law in laws):
            self.report.inputs_tick = tick  # arming takes effect arm_fresh_ticks - 1 later (docs/supervisor.md)
        tau = self.supervisor.step_legs(laws, qs, [link.input_ages(tick) for link in self.links], alive,
                                        int(self._pending))
        self._pending = Request.NONE
        self.report.ticks = tick + 1
        key = self.supervisor.state_key()
        if key != self._state_key:  # names only on a change: enums cost on the 1 kHz path
            self._report_transitions(tick, self._state_key, key)
            self._state_key = key
        return tau

    def _scheduled_law(self, tick: int) -> Controller:
        """The schedule's step on this tick's estimate and the largest sensed normal force of the
        legs (a tripod: one lander-wide selection, airborne while every foot is off): the law of the
        band in use."""
        f_normal = max((k.values[0] for k in self._force_kinds if k.seen), default=0.0)
        valid = (self._nav_tick is not None and self._nav_valid_flag
                 and tick - self._nav_tick <= NAV_STALE_TICKS)
        band = self.scheduler.step(f_normal, valid, self._nav_fresh, self._nav_value)  # the core: fresh and valid
        self._nav_fresh = False
        return self.scheduler.controllers[band]

    def _report_transitions(self, tick: int, before: tuple[int, ...], now: tuple[int, ...]) -> None:
        """The lander's transition (lifecycle, fault) and, for a tripod, each leg's that changed."""
        state, fault = self.state, self.fault
        if (state.name, fault.name) != self.report.transitions[-1][1:]:
            self.report.transitions.append((tick, state.name, fault.name))
            if state == Lifecycle.ACTIVE and self.report.activation_tick is None:
                self.report.activation_tick = tick
        if self.legs > 1:
            for leg in range(self.legs):
                if before[1 + 2 * leg:3 + 2 * leg] != now[1 + 2 * leg:3 + 2 * leg]:
                    self.report.leg_transitions.append((tick, leg, self.supervisor.leg_lifecycle(leg).name,
                                                        self.supervisor.leg_fault(leg).name))

    # ------------------------------------------------------------------ frames out
    def command_frame(self, tau: tuple[float, ...], bus: int = 0, tick: int | None = None) -> bytes:
        """The TorqueCommand frame of the leg on ``bus`` (tau: update()'s torques), with this tick's
        status bits; zero torque unless that leg's law is commanded. In lockstep it carries the tick key
        (``tick``'s counter, its CRC over the tick's epoch)."""
        link = self.links[bus]
        leg_tau = (tau[2 * bus], tau[2 * bus + 1]) if self.supervisor.commanding(bus) else (0.0, 0.0)
        codec = self._command_codec
        bits = tuple(1.0 if link.law_status & b else 0.0 for b in COMMAND_STATUS_BITS)
        if self.lockstep:
            frame = codec.encode(codec.saturate((*leg_tau, *bits)), tick, e2e.tick_epoch(tick))
        else:
            frame = codec.encode(codec.saturate((*leg_tau, *bits)), link.command_counter)
        link.command_counter = (link.command_counter + 1) % e2e.COUNTER_MODULO
        link.last_command = frame
        self.report.commands_sent += 1
        return frame

    def challenge_frame(self, bus: int = 0) -> bytes:
        """NodeChallenge on ``bus``: the challenge the next NodeCommand must carry, the refusals so far."""
        link = self.links[bus]
        frame = self._challenge_codec.encode((self.challenge, min(self.report.refused_commands, 65535)),
                                             link.challenge_counter)
        link.challenge_counter = (link.challenge_counter + 1) % e2e.COUNTER_MODULO
        return frame

    def status_frame(self, misses: int = 0, bus: int = 0) -> bytes:
        """ControllerStatus on ``bus``: the lander's lifecycle, that bus's leg's fault, its rejections,
        the loop's misses, the union of that leg's status bits since the last one."""
        link = self.links[bus]
        rejected = min(link.rejected.total, 65535)
        band = self.scheduler.band if self.scheduler is not None else 0
        frame = self._status_codec.encode((int(self.state), int(self.supervisor.leg_fault(bus)), rejected, min(misses, 65535),
                                           link.status_union & 0xFF, band), link.status_counter)
        link.status_counter = (link.status_counter + 1) % e2e.COUNTER_MODULO
        link.status_union = 0
        return frame

    def send_tick(self, io, tick: int, tau: tuple[float, ...], status: bool, misses: int = 0) -> None:
        """This tick's frames out on every bus: the command, the status if it is due, and the
        challenge with the status or when it has changed."""
        cmd_id, status_id = self._command_codec.frame_id, self._status_codec.frame_id
        challenge = status or self._challenge_due
        self._challenge_due = False
        for bus in range(self.legs):
            io.send_on(bus, cmd_id, self.command_frame(tau, bus, tick))
            if status:
                io.send_on(bus, status_id, self.status_frame(misses, bus))
            if challenge:
                io.send_on(bus, self._challenge_id, self.challenge_frame(bus))

    def send_status(self, io) -> None:
        """ControllerStatus and NodeChallenge on every bus (lockstep: the node says it is here)."""
        self._challenge_due = False
        for bus in range(self.legs):
            io.send_on(bus, self._status_codec.frame_id, self.status_frame(0, bus))
            io.send_on(bus, self._challenge_id, self.challenge_frame(bus))

    def ask_again(self, io, bus: int, tick: int) -> None:
        """Lockstep: ask the plant on ``bus`` for tick ``tick``'s frames again (TickRequest); it answers
        with PlantStatus and its frames of its tick."""
        link = self.links[bus]
        self._send_tick_request(io, bus, tick, ended=False)
        link.expect_copies(tick)
        self.report.asked += 1

    def say_ended(self, io) -> None:
        """Lockstep, once the plant's EndOfRun is taken: TickRequest Ended (with the EndOfRun's tick) on
        every bus, ENDED_FRAMES times: the plant, answering a node that might still ask, may stop."""
        for _ in range(ENDED_FRAMES):
            for bus in range(self.legs):
                self._send_tick_request(io, bus, self.end_tick, ended=True)

    def _send_tick_request(self, io, bus: int, tick: int, ended: bool) -> None:
        link = self.links[bus]
        io.send_on(bus, self._tick_request.frame_id,
                   self._tick_request.encode((tick % PLANT_TICK_MODULO, int(ended)), link.request_counter))
        link.request_counter = (link.request_counter + 1) % e2e.COUNTER_MODULO

    def say_here_again(self, io, tick: int) -> None:
        """Lockstep, before the plant is heard: ControllerStatus again; a plant that had published its
        first tick publishes it again (copies asked for, on every bus)."""
        self.send_status(io)
        for link in self.links:
            link.expect_copies(tick)

    def resend_command(self, io, bus: int) -> None:
        """Lockstep: the last TorqueCommand on ``bus`` again, byte for byte (the plant said it has not taken it)."""
        io.send_on(bus, self._command_codec.frame_id, self.links[bus].last_command)
        self.report.retransmitted += 1

    def finish_report(self) -> None:
        """A tripod's per-leg reports, and a schedule's, once a run ends."""
        if self.scheduler is not None:
            self.report.schedule = {"band": self.scheduler.band, "latched": self.scheduler.latched,
                                    **self.scheduler.counts}
        self.report.copies = sum(link.copies() for link in self.links)
        if self.legs > 1:
            self.report.legs = [link.report() for link in self.links]
            self.report.lost.clear()
            self.report.lost.update(total_lost(link.lost for link in self.links))


def replay_io(path, protocol: Protocol, lockstep: bool, record: str | None = None, realtime: bool = True):
    """A recording replayed into a node (lander_rt.bus.ReplayFrameIO): the node's own frames in it are
    not given back; in lockstep each recorded TorqueCommand holds back what follows it until the node
    has answered (or asked for more), so the node takes each tick as the recorded node did."""
    from lander_rt.bus import ReplayFrameIO

    own = frozenset(m.frame_id for m in protocol.messages.values() if m.senders == ("Controller",))
    command = frozenset({protocol["TorqueCommand"].frame_id}) if lockstep else frozenset()
    ask = frozenset({protocol["TickRequest"].frame_id}) if lockstep else frozenset()
    return ReplayFrameIO(str(path), record=record, realtime=realtime, own_ids=own, barrier_ids=command,
                         release_ids=ask)


# ---------------------------------------------------------------------- drivers
# Both drivers take a FrameIO (one bus) or a MultiFrameIO (leg i on bus i): recv_any() gives
# (bus, frame), send_on() sends on one bus.
def _peer_lost(node: ControllerNode, since_ns: int | None, now_ns: int) -> bool:
    return since_ns is not None and now_ns - since_ns > node.settings.peer_limit_s * 1e9


def run_realtime(node: ControllerNode, io, n_ticks: int | None = None, stop=lambda: False,
                 loop: PeriodicLoop | None = None) -> NodeReport:
    """The node at a fixed rate on absolute deadlines: drain frames, update, send. Ends after
    n_ticks, on stop(), on the plant's EndOfRun, at the end of a replayed recording, or when the
    peer is silent for peer_limit_s."""
    loop = loop or PeriodicLoop(node.settings.period_s, capacity=min(n_ticks or STATS_CAPACITY, STATS_CAPACITY))
    offset_wall = time.time() - monotonic_ns() / 1e9  # deadlines are monotonic; frame times wall
    every = node.settings.status_every_ticks
    ended = []

    def read(tick, deadline_ns):
        deadline_wall = deadline_ns / 1e9 + offset_wall
        while (got := io.recv_any(0.0)) is not None:
            bus, frame = got
            node.ingest(frame.frame_id, frame.data, tick, frame.timestamp, deadline_wall, bus)

    def update(tick, deadline_ns, _):
        return node.update(tick, deadline_ns)

    def write(tick, tau):
        node.send_tick(io, tick, tau, tick % every == 0, loop.stats.misses)
        if node.peer_ended:
            ended.append("end_of_run")
        elif node.wrong_mode:
            ended.append("plant_mode")
        elif getattr(io, "exhausted", False):  # a replayed recording has ended
            ended.append("end_of_recording")
        elif _peer_lost(node, node.peer_seen_ns, monotonic_ns()):
            ended.append("peer_limit")

    stats = loop.run(read, update, write, n_ticks, lambda: bool(ended) or stop())
    node.report.ended_by = ended[0] if ended else ("ticks" if n_ticks is not None and stats.ticks >= n_ticks
                                                   else "stop")
    node.report.timing = stats.summary()
    node.finish_report()
    return node.report


def run_lockstep(node: ControllerNode, io, n_ticks: int, stop=lambda: False, poll_s: float = 0.2) -> NodeReport:
    """The node driven by the plant. The node says it is here (ControllerStatus on every bus,
    repeated until the plant is heard) and the plant publishes its first tick once it hears that.

    Tick k is closed by the tick key: of each state kind on every bus, the first frame accepted with
    tick k's alive counter and epoch (``Acceptance.accept_tick``); nothing else closes a tick, and no
    timeout does. Whatever has already arrived when the tick closes is counted against tick k (it
    cannot answer the command not yet sent); then the node answers with one command on each bus.

    A frame of tick k that does not come is asked for: on each bus still missing one, a TickRequest
    after ``retransmit_s``, or at once when a frame of a kind still missing there was rejected. The
    plant answers with PlantStatus (its tick) and its frames of its tick again; if that PlantStatus
    says tick k - 1, the plant never took the node's last command there, and the node sends it again,
    byte for byte. So the only TorqueCommand frames the node sends are each tick's command and, after
    the plant said it lacks it, that command again: babble or a replay that follows one of them
    reaches a plant still waiting for it, which takes the command first. What is computed stays the
    same; asks and resends are counted (``asked``, ``retransmitted``). A PlantStatus a tick ahead
    means the plant took a command this node did not send: the run ends (``out_of_step``). So does a bus
    that brings, SECOND_SENDER_TICKS ticks in a row, a valid state frame of the tick already taken with
    other contents (``conflicting``): a second plant on it, or a recording of several buses replayed as
    one (``second_plant``); the node cannot tell which plant is its own.

    Before the plant is first heard the node waits (while its frames come and are all refused, for
    peer_limit_s from the first: a plant stepping with another node); once heard, a silence of peer_limit_s latches
    FAULT PEER_TIMEOUT, sends that tick's zero-torque commands and ends the run (``ended_by``
    "peer_limit"). The plant's EndOfRun ends it too, and so does the end of a replayed recording."""
    node.lockstep = True
    stats = TimingStats(min(n_ticks, STATS_CAPACITY))
    state_ids = {node.protocol[n].frame_id for n in STATE_FRAMES}
    closing = {(bus, i) for bus in range(node.legs) for i in state_ids}
    every = node.settings.status_every_ticks
    retransmit_ns = int(node.settings.retransmit_s * 1e9)
    poll_ns = int(poll_s * 1e9)
    plant_ids = state_ids | {node.protocol["PlantStatus"].frame_id}
    heard_ns: int | None = None
    refused_from_ns: int | None = None  # before the plant is heard: the first of its frames refused
    tick = 0
    node.report.ended_by = "ticks"
    node.send_status(io)  # here: the plant waits for this before its first tick
    while tick < n_ticks:
        arrived: set[tuple[int, int]] = set()
        asked: set[int] = set()    # buses asked this tick
        resent: set[int] = set()   # buses whose command was sent again this tick
        read_ns = 0
        peer_alive = True
        waited_from = monotonic_ns()
        backoff_ns = retransmit_ns  # doubled after each ask of this tick, up to poll_s: a slow plant is not flooded
        while arrived != closing and not node.peer_ended:  # (an EndOfRun may have come after the last tick)
            if stop():
                node.report.ended_by = "stop"
                break
            now = monotonic_ns()
            period_ns = poll_ns if heard_ns is None else backoff_ns
            if now - waited_from >= period_ns:
                if heard_ns is None:  # the plant publishes its first tick once it hears the node
                    node.say_here_again(io, tick)
                else:  # the tick's frames are late: ask where they are missing
                    for bus in _missing_buses(arrived, closing, node.legs):
                        node.ask_again(io, bus, tick)
                        asked.add(bus)
                        resent.discard(bus)  # a new round: its answer may call for the command again
                    backoff_ns = min(2 * backoff_ns, poll_ns)
                waited_from = now
            if _peer_lost(node, heard_ns if heard_ns is not None else refused_from_ns, now):
                peer_alive = False
                break
            got = io.recv_any(min(poll_s, max(0.0, (waited_from + period_ns - now) / 1e9)))
            now = monotonic_ns()
            if got is None:
                if getattr(io, "exhausted", False):  # a replayed recording has ended
                    node.report.ended_by = "end_of_recording"
                    break
                continue
            bus, frame = got
            node.plant_heard = False
            name = node.ingest(frame.frame_id, frame.data, tick, bus=bus)
            if node.plant_heard and (name is not None or heard_ns is None):
                heard_ns = now  # alive: the tick goes on (a plant that only answers, never sends the tick, is not)
            elif heard_ns is None and refused_from_ns is None and frame.frame_id in plant_ids:
                refused_from_ns = now  # a plant is there, none of its frames taken: the peer limit runs from here
            link = node.links[bus]
            if name is not None:
                arrived.add((bus, frame.frame_id))
            elif link.plant_behind:  # the plant said it has not taken the last command on this bus
                link.plant_behind = False
                if bus in asked and bus not in resent and tick > 0:
                    node.resend_command(io, bus)
                    resent.add(bus)
            elif (bus, frame.frame_id) in closing - arrived and bus not in asked and node.maybe_corrupted(bus, frame):
                node.ask_again(io, bus, tick)  # the tick's frame may be the one rejected: ask at once
                asked.add(bus)
                waited_from = now
            read_ns += monotonic_ns() - now
            if node.peer_ended or node.out_of_step or node.wrong_mode or node.second_plant:
                break
        if node.report.ended_by in ("stop", "end_of_recording"):
            break
        if node.wrong_mode:
            node.report.ended_by = "plant_mode"
            break
        if node.out_of_step:
            node.report.ended_by = "out_of_step"
            break
        if node.second_plant:
            node.report.ended_by = "second_plant"
            break
        if node.peer_ended and arrived != closing:
            node.report.ended_by = "end_of_run"
            node.say_ended(io)
            break
        t1 = monotonic_ns()
        while peer_alive and (got := io.recv_any(0.0)) is not None:  # already here: not an answer to this tick
            node.ingest(got[1].frame_id, got[1].data, tick, bus=got[0])
        for link in node.links:
            link.plant_behind = False
        tau = node.update(tick, peer_alive=peer_alive)
        t2 = monotonic_ns()
        node.send_tick(io, tick, tau, tick % every == 0 or not peer_alive)
        stats.record(0, read_ns, t2 - t1, monotonic_ns() - t2)
        tick += 1
        if not peer_alive:
            node.report.ended_by = "peer_limit"
            break
    node.report.timing = stats.summary()
    node.finish_report()
    return node.report


def _missing_buses(arrived: set[tuple[int, int]], closing: set[tuple[int, int]], legs: int) -> list[int]:
    missing = closing - arrived
    return [bus for bus in range(legs) if any(b == bus for b, _ in missing)]
