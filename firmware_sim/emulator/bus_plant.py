"""The plant-emulator process: the simulation's plant behind CAN.

Each tick: the command (the newest valid TorqueCommand; a rejected or missing one holds the
last valid command for at most the stale budget, then zero torque, as a motor driver's
watchdog would) -> Plant.advance -> sensors -> HipState, KneeState, FootForce frames (in that
order, one alive counter per tick). Two modes:

- lockstep: the node drives time. The plant publishes its first tick once the node says it is
  here (ControllerStatus), then advances tick k once it has taken tick k's TorqueCommand on every
  bus: the first that passes the acceptance rule with the alive counter k mod 15 (the tick key;
  zero-torque commands of an inactive node included). Nothing else advances it, no timeout does:
  a duplicate, babble, a replay or a corrupt frame is counted and advances nothing, and what has
  already arrived when the tick advances is counted against it before the next tick's frames go
  out. The node's last command again (it did not get this tick's frames) is answered with them
  again, byte for byte. Deterministic, faster than real time.
- real time: the plant follows the wall clock at 1 kHz on absolute deadlines, publishes
  every tick and applies the newest command; a late wake-up is caught up by stepping the
  missed ticks (counted).

An input silent from ``sensors.<input>.silent_from_s`` stops its frames (in lockstep they are
sent with Valid = 0: the sensor has no reading, and the node's tick still closes). A run ends at the scenario's
duration (PlantStatus EndOfRun), when the state diverges (EndOfRun and Diverged), or, once the
node has been heard, after ``peer_limit_s`` without a command (zero torque, ``ended_by``
"peer_limit": no verdict).

It logs the same rows, and updates the same landing metrics, as the in-process loop
(firmware_sim/csrc/lrt_sim.c), so a run over CAN is compared with ``simulate`` directly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware_sim.leg.landing import N_COLUMNS, Landing, LandingMetrics, allocate_log, series_of, summarize
from firmware_sim.leg.scenario import LoadedScenario
from firmware_sim.plant.sensors import Sensors
from firmware_sim.leg.simulate import NAVIGATION_PERIOD_TICKS
from lander_rt import config
from lander_rt.config import setting
from lander_rt.loop import PERIOD_S, STATUS_EVERY_TICKS, monotonic_ns, no_gc_pauses, sleep_until_ns
from lander_rt.node import MAX_WAIT_S, PLANT_TICK_MODULO
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance, total_lost
from lander_rt.protocol.codec import NAV_FRAME, STATE_FRAMES, Protocol
from lander_rt.protocol.rejection import Rejection, RejectionCounts

COMMAND = "TorqueCommand"
END_OF_RUN_FRAMES = 2  # PlantStatus EndOfRun frames at a run's end: the node ends on two in a row
LINGER_S = 1.0  # lockstep: after EndOfRun, how long a quiet bus means the node has it or has gone (without
                # its TickRequest Ended): five of the node's longest waits between asks (0.2 s)


@dataclass(frozen=True)
class PlantSettings:
    """The emulator's settings; the command line's options and their defaults come from here."""

    stale_budget_ticks: int | None = setting(
        None, "--stale-budget", "a rejected or missing command holds the last valid one for at most this many "
        "ticks, then zero torque (default: the lander file's supervisor.stale_budget_ticks)", int)
    peer_limit_s: float = setting(30.0, "--peer-limit", "no command for this long, s, once the node was heard: "
                                                        "zero torque, the run ends with exit code 4")

    def __post_init__(self):
        for name in ("peer_limit_s",):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 < v <= MAX_WAIT_S):
                raise ValueError(f"{name} = {v!r} s must be in (0, {MAX_WAIT_S:g}] s")

    def budget(self, sc: LoadedScenario) -> int:
        if self.stale_budget_ticks is None:
            return sc.lander.supervisor.stale_budget_ticks
        data = {**sc.lander.supervisor.model_dump(), "stale_budget_ticks": self.stale_budget_ticks}
        return config.parse(config.SupervisorSettings, data, "the plant's options").stale_budget_ticks


@dataclass
class PlantReport:
    ticks: int = 0
    commands: int = 0                # valid commands taken
    rejected: RejectionCounts = field(default_factory=RejectionCounts)
    lost: dict = field(default_factory=dict)   # frame kind -> frames lost in sequence
    command_timeouts: int = 0        # transitions into zero torque after the commands stopped or went bad
    held_ticks: int = 0              # ticks a held command was applied (no valid new one; real time)
    republished: int = 0             # lockstep: ticks' frames sent again (the node asked)
    saturated_commands: int = 0      # ticks whose command was beyond the lander's torque limits (applied at them)
    copies: int = 0                  # lockstep: commands received twice because the plant said it lacked one
    zero_torque_at_end: bool = False
    node_said_ended: bool = False    # lockstep: the node said on every bus that it took the EndOfRun
    caught_up_ticks: int = 0         # real time: ticks stepped to catch up after a late wake
    mode: str = "lockstep"
    ended_by: str = "running"        # end, stop, peer_limit, diverged
    diverged_at_tick: int | None = None
    legs: list = field(default_factory=list)  # a tripod: each leg's (bus's) commands, timeouts, rejections

    def as_dict(self) -> dict:
        out = dict(self.__dict__)
        if not self.legs:
            del out["legs"]
        out["rejected"] = self.rejected.by_frame()
        out["rejected_by_reason"] = self.rejected.by_reason()
        return out


NO_READING = (0.0, 0.0, 0.0)  # a state frame's values with Valid = 0


def send_state_frames(io, bus: int, codecs, m, tick: int, silent, lockstep: bool) -> list[tuple[int, bytes]]:
    """One leg's sensor frames of a tick on its bus from a sample m in a LegSample's order (q1, q2, dq1,
    dq2, f_imp, f_f: lander_rt.core.LegSample), one alive counter for the three (the tick's; in lockstep the CRC covers the tick's epoch: the
    tick key); a silent input's frame is left out (real time) or sent with Valid = 0 (lockstep: no
    reading, and the node's tick still closes). Returns the frames sent."""
    values = ((m[0], m[2], 1.0), (m[1], m[3], 1.0), (m[4], m[5], 1.0))  # (q1, dq1), (q2, dq2), (f_imp, f_f)
    epoch = e2e.tick_epoch(tick) if lockstep else None
    sent = []
    for codec, v, quiet in zip(codecs, values, silent):
        if quiet:
            if not lockstep:
                continue
            frame = codec.encode(NO_READING, tick, epoch)
        else:
            frame = codec.encode(codec.saturate(v), tick, epoch)
        io.send_on(bus, codec.frame_id, frame)
        sent.append((codec.frame_id, frame))
    return sent


class CommandHold:
    """One leg's torque command as the plant's motor driver takes it: the newest valid
    TorqueCommand; after a rejected or missing one, the last valid command held for at most the
    stale budget, then zero torque (as a motor driver's watchdog would)."""

    def __init__(self, codec, stale_budget_ticks: int, rejected: RejectionCounts, lost: dict):
        self.stale_budget_ticks = stale_budget_ticks
        self.acceptance = Acceptance(codec, rejected, lost, max_delta=stale_budget_ticks + 1)
        self.newest: tuple[float, ...] | None = None  # the newest valid command's values, not yet applied
        self.held = (0.0, 0.0)                        # the last valid command applied
        self.status_bits = (0.0, 0.0, 0.0, 0.0)       # its status bits (lander.dbc's order)
        self.since_valid: int | None = None           # ticks since a valid command was applied
        self.timed_out = False
        self.timeouts = 0                             # transitions into zero torque
        self.commands = 0                             # valid commands taken
        self.held_ticks = 0                           # ticks a held command was applied (not a new one)

    def take(self, data: bytes) -> None:
        """Real time: a TorqueCommand frame, taken if it is accepted."""
        values = self.acceptance.accept(data)
        if values is not None:
            self.newest = values
            self.commands += 1

    def take_tick(self, data: bytes, tick: int) -> bool:
        """Lockstep: a TorqueCommand frame, taken if it is tick ``tick``'s (the tick key). True if taken."""
        values = self.acceptance.accept_tick(data, tick)
        if values is None:
            return False
        self.newest = values
        self.commands += 1
        return True

    def for_tick(self) -> tuple[float, float]:
        """The newest valid command; else the last one for at most the stale budget; else zero."""
        if self.newest is not None:
            self.held, self.status_bits = (self.newest[0], self.newest[1]), tuple(self.newest[2:])
            self.newest, self.since_valid = None, 0
        elif self.since_valid is not None:
            self.since_valid += 1
        holding = self.since_valid is not None and self.since_valid <= self.stale_budget_ticks
        if holding and self.since_valid > 0:
            self.held_ticks += 1
        if not holding and self.since_valid is not None and not self.timed_out:
            self.timed_out = True
            self.timeouts += 1
        if holding:
            self.timed_out = False
        return self.held if holding else (0.0, 0.0)


class BusPlant:
    """What every plant emulator does on its buses (one leg on bus 0, or a tripod's leg i on bus i),
    whatever its plant: command holds, the PlantStatus heartbeat, the lockstep and real-time
    drivers. A subclass gives ``publish_state`` (this tick's sensor frames) and ``advance`` (log
    this tick's row with the torques, advance one tick; False once diverged), and sets n_ticks.
    ``io``: a FrameIO (one bus) or a MultiFrameIO: ``send_on`` and ``recv_any`` either way."""

    legs = 1
    n_ticks: int

    def __init__(self, lander: config.LanderConfig, io, protocol: Protocol, settings: PlantSettings, budget: int):
        self.io = io
        self.protocol = protocol
        self.settings = settings
        self.stale_budget_ticks = budget
        limits = lander.torque_limits
        self._tau_max = (limits.hip_nm, limits.knee_nm) * self.legs  # N m: what the motor drivers can give
        self._command = protocol[COMMAND]
        self._status = protocol["PlantStatus"]
        self._status_buses = [b for b in protocol["PlantStatus"].buses if b < self.legs]
        self.report = PlantReport()
        self._holds = [CommandHold(self._command, budget, self.report.rejected if self.legs == 1
                                   else RejectionCounts(self.report.rejected), self.report.lost if self.legs == 1 else {})
                       for _ in range(self.legs)]
        self._status_counter = 0
        self.tau: tuple[float, ...] = (0.0,) * (2 * self.legs)  # the torques applied at the last tick
        self.last_heard_ns: int | None = None            # the node's last valid frame
        self._nav_codec = None  # init_navigation: a scheduled scenario's estimate
        node_status = protocol["ControllerStatus"]
        self._node_status_id = node_status.frame_id
        self._node_status = [Acceptance(node_status, self.report.rejected if self.legs == 1
                                        else self._holds[bus].acceptance.rejected, {}, e2e.COUNTER_MODULO - 1)
                             for bus in range(self.legs)]
        self.published: list[list[tuple[int, bytes]]] = [[] for _ in range(self.legs)]  # this tick's state frames
        self._hellos = [0] * self.legs  # lockstep: the node's ControllerStatus before its first command, per bus
        self._taken: set[int] = set()   # lockstep: the buses whose command of this tick has been taken
        self._started = False           # lockstep: the first tick published
        request = protocol["TickRequest"]
        self._tick_request_id = request.frame_id
        self._requests = [Acceptance(request, self.report.rejected if self.legs == 1
                                     else self._holds[bus].acceptance.rejected, {}, e2e.COUNTER_MODULO - 1)
                          for bus in range(self.legs)]
        self._held_reported = 0  # held ticks already said in a PlantStatus

    def init_navigation(self, sc) -> None:
        """The navigation estimate, sent only where the scenario's controller reads one (a schedule)."""
        self._nav_codec = self.protocol[NAV_FRAME] if sc.schedule is not None else None
        self._nav_settings = sc.scenario.navigation
        self._nav_sample: tuple[float, int] | None = None
        self._nav_counter = 0

    def true_descent_velocity(self) -> float:
        """What the navigation estimate measures now (m/s): a subclass's."""
        raise NotImplementedError

    def publish_navigation(self) -> None:
        """With a gain schedule: the navigation estimate, the true descent velocity x (1 + error),
        sampled at release and every 100 ticks, sent delay_ticks later on every leg's bus, before that
        tick's state frames (the in-process loops' rule, lrt_sim.c lrt_sim_nav_step)."""
        if self._nav_codec is None:
            return
        k = self.report.ticks
        nav = self._nav_settings
        if k % NAVIGATION_PERIOD_TICKS == 0:
            self._nav_sample = (self.true_descent_velocity() * (1.0 + nav.error_fraction), k)
        if self._nav_sample is not None and k == self._nav_sample[1] + nav.delay_ticks:
            codec = self._nav_codec
            frame = codec.encode(codec.saturate((1.0, self._nav_sample[0])), self._nav_counter)
            self._nav_counter = (self._nav_counter + 1) % e2e.COUNTER_MODULO
            self._nav_sample = None
            for bus in codec.buses[:self.legs]:
                self.io.send_on(bus, codec.frame_id, frame)

    @property
    def timed_out(self) -> bool:
        """Whether some leg's command has timed out (its torque is zero)."""
        return any(h.timed_out for h in self._holds)

    # ------------------------------------------------------------------ frames
    def publish_status(self, lockstep: bool, end_of_run: bool = False, buses=None) -> None:
        rejected = min(self.report.rejected.total, 65535)
        held = sum(h.held_ticks for h in self._holds)
        frame = self._status.encode((1 if lockstep else 0, 1 if self.timed_out else 0,
                                     self.report.ticks % PLANT_TICK_MODULO, rejected, 1 if end_of_run else 0,
                                     1 if self.report.diverged_at_tick is not None else 0,
                                     min(held - self._held_reported, 255)), self._status_counter)
        self._held_reported = held
        self._status_counter = (self._status_counter + 1) % e2e.COUNTER_MODULO
        for bus in self._status_buses if buses is None else buses:
            self.io.send_on(bus, self._status.frame_id, frame)

    def take_command(self, frame, bus: int = 0) -> bool:
        """Real time: a frame from ``bus``; a valid TorqueCommand becomes that leg's newest command.
        Returns True if it was a TorqueCommand frame."""
        if frame.frame_id != self._command.frame_id:
            self.take_other(frame, bus)
            return False
        hold = self._holds[bus]
        before = hold.commands
        hold.take(frame.data)
        if hold.commands != before:
            self.last_heard_ns = monotonic_ns()
        self.report.commands = sum(h.commands for h in self._holds)
        return True

    def lockstep_frame(self, frame, bus: int) -> bool:
        """Lockstep: each frame received, in order; True if it is this tick's command on its bus. Before
        the first tick is published there is no tick to take a command for: a valid ControllerStatus
        (the node says it is here) publishes it."""
        if not self._started:
            if frame.frame_id != self._command.frame_id and self.take_other(frame, bus):
                self._started = True
                self._hellos[bus] += 1
                self.publish_state(True)
            return False
        return self.take_tick_command(frame, bus)

    def take_tick_command(self, frame, bus: int) -> bool:
        """Lockstep: a frame from ``bus``; True if it is this tick's TorqueCommand there (the tick key).
        A TickRequest for this tick (or the next: the node's command for this one is lost) is answered
        on that bus with PlantStatus and this tick's state frames again; before the first command, so
        is the ControllerStatus that says the node is here."""
        if frame.frame_id != self._command.frame_id:
            if frame.frame_id == self._tick_request_id:
                self._tick_request(frame.data, bus)
            elif self.take_other(frame, bus, alive=self._holds[bus].commands == 0) and self._holds[bus].commands == 0:
                self._hellos[bus] += 1
                if self._hellos[bus] > 1:  # the node says it is here again: it has not got the first tick
                    self.publish_status(True, buses=(bus,))
                    self.republish(bus)
            return False
        hold = self._holds[bus]
        if hold.take_tick(frame.data, self.report.ticks):
            self.last_heard_ns = monotonic_ns()
            self.report.commands = sum(h.commands for h in self._holds)
            return True
        return False

    def _tick_request(self, data: bytes, bus: int) -> None:
        values = self._requests[bus].accept(data)
        if values is None:
            return
        asked = (int(values[0]) - self.report.ticks) % PLANT_TICK_MODULO
        if asked > 1 or values[1]:  # an old request (a duplicate, a replay, another node's; an Ended before
            # the run's end): not this run's node asking
            self._requests[bus].rejected.count("TickRequest", Rejection.NOT_FRESH)
            return
        self.last_heard_ns = monotonic_ns()
        if asked == 0:  # the node lacks this tick's frames here: its tick (PlantStatus) and the frames again
            self.publish_status(True, buses=(bus,))
            self.republish(bus)
        elif bus not in self._taken:  # it waits for the next tick: this bus's command did not come; say so
            self.publish_status(True, buses=(bus,))
            self._holds[bus].acceptance.expect_copy(self.report.ticks)  # the node sends it again

    def take_other(self, frame, bus: int, alive: bool = True) -> bool:
        """Another of the node's frames; True if it is a valid ControllerStatus (a tripod logs it:
        ``heard``). ``alive``: whether it shows the node alive (lockstep, once commands flow, only the
        tick's command or an ask for it does: a status from a node that lost its place, or a second
        node's, would keep a plant waiting for ever)."""
        if frame.frame_id != self._node_status_id:
            return False
        values = self._node_status[bus].accept(frame.data)
        if values is None:
            return False
        if alive:
            self.last_heard_ns = monotonic_ns()
        self.heard(values, bus)
        return True

    def republish(self, bus: int) -> None:
        """This tick's state frames on ``bus`` again, byte for byte."""
        for frame_id, data in self.published[bus]:
            self.io.send_on(bus, frame_id, data)
        self.report.republished += 1

    def heard(self, values: tuple, bus: int) -> None:
        """A valid ControllerStatus's values (a tripod logs the lifecycle it says)."""

    # ------------------------------------------------------------------ one tick
    def step(self) -> bool:
        """Each leg's command for this tick, then ``advance``. Returns False once the state has diverged."""
        k = self.report.ticks
        taus = [h.for_tick() for h in self._holds]
        tau = tuple(v for t in taus for v in t)
        self.tau = tuple(min(m, max(-m, v)) for v, m in zip(tau, self._tau_max))  # the drivers' current limit
        if self.tau != tau:
            self.report.saturated_commands += 1
        self.report.command_timeouts = sum(h.timeouts for h in self._holds)
        self.report.held_ticks = sum(h.held_ticks for h in self._holds)
        ok = self.advance(k)
        self.report.ticks = k + 1
        if not ok:
            self.report.diverged_at_tick = k + 1
        return ok

    def publish_state(self, lockstep: bool) -> None:
        raise NotImplementedError

    def advance(self, tick: int) -> bool:
        raise NotImplementedError

    def _peer_lost(self, now_ns: int) -> bool:
        return self.last_heard_ns is not None and now_ns - self.last_heard_ns > self.settings.peer_limit_s * 1e9

    def _finish(self, lockstep: bool, ended_by: str) -> PlantReport:
        self.report.ended_by = ended_by
        if ended_by == "peer_limit":
            self.tau = (0.0,) * (2 * self.legs)
        if ended_by in ("end", "diverged", "stop"):  # stopped too: the node ends now, not at its peer limit
            for _ in range(END_OF_RUN_FRAMES):  # the node ends on two in a row (one could be a babbled frame)
                self.publish_status(lockstep, end_of_run=True)
            if lockstep and ended_by != "stop":
                self._linger()
        self.report.zero_torque_at_end = not any(self.tau)
        self.report.copies = sum(h.acceptance.copies for h in self._holds)
        if self.legs > 1:
            self.report.lost = total_lost(h.acceptance.lost for h in self._holds)
            self.report.legs = [{"bus": bus, "commands": h.commands, "command_timeouts": h.timeouts,
                                 "rejected": h.acceptance.rejected.by_frame(), "lost": dict(h.acceptance.lost),
                                 "copies": h.acceptance.copies,
                                 "zero_torque_at_end": not any(self.tau[2 * bus:2 * bus + 2])}
                                for bus, h in enumerate(self._holds)]
        return self.report

    def _linger(self, quiet_s: float = LINGER_S) -> None:
        """Lockstep, once the run has ended: until the node says on every bus that it has taken the
        EndOfRun (TickRequest Ended, with the EndOfRun's tick), a node still asking for a tick (the
        EndOfRun lost on the way) is answered with END_OF_RUN_FRAMES EndOfRun again; ``quiet_s``
        without a frame (the node's Ended lost, or a node that ended on its own) ends it too."""
        request = self.protocol["TickRequest"].frame_id
        final = self.report.ticks % PLANT_TICK_MODULO
        waiting = set(range(self.legs))
        while waiting and (got := self.io.recv_any(quiet_s)) is not None:
            bus, frame = got
            values = self._requests[bus].accept(frame.data) if frame.frame_id == request else None
            if values is None:
                continue
            if values[1]:
                if int(values[0]) == final:
                    waiting.discard(bus)
                continue
            for _ in range(END_OF_RUN_FRAMES):
                self.publish_status(True, end_of_run=True, buses=(bus,))
        self.report.node_said_ended = not waiting

    # ------------------------------------------------------------------ drivers
    def run_lockstep(self, stop=lambda: False, poll_s: float = 0.2) -> PlantReport:
        """Tick k once its TorqueCommand has been taken on every bus (the tick key), then what has
        already arrived counted against tick k, then tick k + 1's frames. The first tick is published
        once the node says it is here (a valid ControllerStatus, on any bus), so that it is published
        to a node that listens; a ControllerStatus again before the first command is the node asking
        for it again."""
        self.report.mode = "lockstep"
        taken = self._taken
        while self.report.ticks < self.n_ticks:
            if stop():
                return self._finish(True, "stop")
            got = self.io.recv_any(poll_s)
            if got is not None:
                bus, frame = got
                if self.lockstep_frame(frame, bus):
                    taken.add(bus)
                    if len(taken) < self.legs:
                        continue
                    taken.clear()
                    while (late := self.io.recv_any(0.0)) is not None:  # already here: not tick k + 1's
                        self.lockstep_frame(late[1], late[0])
                    if not self.step():
                        return self._finish(True, "diverged")
                    if self.report.ticks < self.n_ticks:
                        self.publish_state(True)
                    if self.report.ticks % STATUS_EVERY_TICKS == 0:
                        self.publish_status(True)
                    continue
            if self._peer_lost(monotonic_ns()):
                return self._finish(True, "peer_limit")
        return self._finish(True, "end")

    def run_realtime(self, stop=lambda: False) -> PlantReport:
        with no_gc_pauses():
            return self._run_realtime(stop)

    def _run_realtime(self, stop) -> PlantReport:
        self.report.mode = "realtime"
        period = int(round(PERIOD_S * 1e9))
        t0 = monotonic_ns()
        next_status = t0
        while self.report.ticks < self.n_ticks:
            if stop():
                return self._finish(False, "stop")
            while (got := self.io.recv_any(0.0)) is not None:
                self.take_command(got[1], got[0])
            now = monotonic_ns()
            if self._peer_lost(now):
                return self._finish(False, "peer_limit")
            due = min(self.n_ticks, (now - t0) // period + 1)
            if due - self.report.ticks > 1:
                self.report.caught_up_ticks += due - self.report.ticks - 1
            while self.report.ticks < due:
                if not self.step():
                    return self._finish(False, "diverged")
            self.publish_state(False)
            if now >= next_status:
                self.publish_status(False)
                next_status += STATUS_EVERY_TICKS * period
            sleep_until_ns(t0 + self.report.ticks * period)
        return self._finish(False, "end")


class PlantEmulator(BusPlant):
    """The single leg's plant (firmware_sim/plant/__init__.py) behind one bus."""

    def __init__(self, sc: LoadedScenario, io, protocol: Protocol, settings: PlantSettings = PlantSettings()):
        super().__init__(sc.lander, io, protocol, settings, settings.budget(sc))
        self.sc = sc
        self.plant = sc.released_plant()
        self.sensors = Sensors(sc.scenario.sensors)
        self._codecs = [protocol[n] for n in STATE_FRAMES]
        self.n_ticks = int(round(sc.scenario.duration_s / PERIOD_S))
        self.log = allocate_log(sc)
        self.metrics = LandingMetrics(sc.scenario.verdict.settle_speed_mps)
        self.init_navigation(sc)

    def true_descent_velocity(self) -> float:
        """The body's vertical velocity dy_b (m/s)."""
        return self.plant.dq[0]

    def publish_state(self, lockstep: bool) -> None:
        """The sensor frames of the current tick, one alive counter for the three; a silent
        input's frame is left out (real time) or sent with a broken CRC (lockstep). With a gain
        schedule, the navigation estimate first when one is due."""
        self.publish_navigation()
        m = self.sensors.sample(self.plant.sensor_truth())
        self.published[0] = send_state_frames(self.io, 0, self._codecs, m, self.report.ticks,
                                              self.silent_inputs(self.report.ticks), lockstep)

    def silent_inputs(self, tick: int) -> list[bool]:
        """Which inputs (hip, knee, foot force) have no reading at this tick (the scenario's sensors)."""
        return [self.sensors.silent(i, tick) for i in range(len(self._codecs))]

    def advance(self, tick: int) -> bool:
        """Log this tick's row with its command, update the metrics, advance one tick."""
        row = self.log[tick]
        self.plant.log_row(self.tau[0], self.tau[1], row)
        self.metrics.update(row)
        self.plant.advance(*self.tau)
        return self.plant.state_valid()

    def landing(self) -> Landing:
        """The run so far as a Landing (series and summary), like ``simulate``'s."""
        n = self.report.ticks
        log = self.log[:n]
        sc = self.sc.with_overrides(duration_s=max(n, 1) * PERIOD_S)
        diverged_at_s = None if self.report.diverged_at_tick is None else self.report.diverged_at_tick * PERIOD_S
        return Landing(sc, series_of(log), summarize(sc, self.metrics.as_dict(), log[-1] if n else np.zeros(N_COLUMNS),
                                                     diverged_at_s))
