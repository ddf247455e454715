"""The plant-emulator process: the simulation's plant behind CAN.

Each tick: the command (the newest valid TorqueCommand; a rejected or missing one holds the
last valid command for at most the stale budget, then zero torque, as a motor driver's
watchdog would) -> Plant.advance -> sensors -> HipState, KneeState, FootForce frames (in that
order, one alive counter per tick). Two modes:

- lockstep: the node drives time. The plant publishes its first tick once the node says it is
  here (ControllerStatus), then advances one tick per TorqueCommand frame that arrives, valid or
  not (zero-torque commands of an inactive node included); no timeout advances it.
  Deterministic, faster than real time.
- real time: the plant follows the wall clock at 1 kHz on absolute deadlines, publishes
  every tick and applies the newest command; a late wake-up is caught up by stepping the
  missed ticks (counted).

An input silent from ``sensors.<input>.silent_from_s`` stops its frames (in lockstep they are
sent with a broken CRC, so that the node's tick still closes). A run ends at the scenario's
duration (PlantStatus EndOfRun), when the state diverges (EndOfRun and Diverged), or, once the
node has been heard, after ``peer_limit_s`` without a command (zero torque, ``ended_by``
"peer_limit": no verdict).

It logs the same rows, and updates the same landing metrics, as the in-process loop
(firmware_sim/csrc/lrt_sim.c), so a run over CAN is compared with ``simulate`` directly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware_sim.landing import N_COLUMNS, Landing, LandingMetrics, allocate_log, series_of, summarize
from firmware_sim.plant import Plant
from firmware_sim.scenario import LoadedScenario
from firmware_sim.sensors import Sensors
from lander_rt import config
from lander_rt.config import setting
from lander_rt.loop import PERIOD_S, STATUS_EVERY_TICKS, monotonic_ns, no_gc_pauses, sleep_until_ns
from lander_rt.node import MAX_WAIT_S
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import STATE_FRAMES, Protocol
from lander_rt.protocol.rejection import RejectionCounts

COMMAND = "TorqueCommand"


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
    zero_torque_at_end: bool = False
    caught_up_ticks: int = 0         # real time: ticks stepped to catch up after a late wake
    mode: str = "lockstep"
    ended_by: str = "running"        # end, stop, peer_limit, diverged
    diverged_at_tick: int | None = None

    def as_dict(self) -> dict:
        out = dict(self.__dict__)
        out["rejected"] = self.rejected.by_frame()
        out["rejected_by_reason"] = self.rejected.by_reason()
        return out


class PlantEmulator:
    def __init__(self, sc: LoadedScenario, io, protocol: Protocol, settings: PlantSettings = PlantSettings()):
        self.sc = sc
        self.io = io
        self.protocol = protocol
        self.settings = settings
        self.stale_budget_ticks = settings.budget(sc)
        self.plant = Plant.released(sc)
        self.sensors = Sensors(sc.scenario.sensors)
        self._codecs = [protocol[n] for n in STATE_FRAMES]
        self._command = protocol[COMMAND]
        self._status = protocol["PlantStatus"]
        self.n_ticks = int(round(sc.scenario.duration_s / PERIOD_S))
        self.log = allocate_log(sc)
        self.metrics = LandingMetrics(sc.scenario.verdict.settle_speed_mps)
        self.report = PlantReport()
        self._commands = Acceptance(self._command, self.report.rejected, self.report.lost,
                                    max_delta=self.stale_budget_ticks + 1)
        self._counter = 0
        self._status_counter = 0
        self._newest: tuple[float, float] | None = None  # the newest valid command not yet applied
        self._held = (0.0, 0.0)                          # the last valid command applied
        self._since_valid: int | None = None             # ticks since a valid command was applied
        self.tau = (0.0, 0.0)                            # the torque applied at the last tick
        self.last_heard_ns: int | None = None            # the last TorqueCommand frame, valid or not
        self.timed_out = False

    # ------------------------------------------------------------------ frames
    def publish_state(self, lockstep: bool) -> None:
        """The sensor frames of the current tick, one alive counter for the three; a silent
        input's frame is left out (real time) or sent with a broken CRC (lockstep)."""
        m = self.sensors.sample(self.plant.sensor_truth())
        values = ((m[0], m[2]), (m[1], m[3]), (m[4], m[5]))  # (q1, dq1), (q2, dq2), (f_imp, f_f)
        for i, (codec, v) in enumerate(zip(self._codecs, values)):
            frame = codec.encode(codec.saturate(v), self._counter)
            if self.sensors.silent(i, self.report.ticks):
                if not lockstep:
                    continue
                frame = bytes((frame[0] ^ 0xFF,)) + frame[1:]
            self.io.send(codec.frame_id, frame)

    def publish_status(self, lockstep: bool, end_of_run: bool = False) -> None:
        rejected = min(self.report.rejected.total, 65535)
        frame = self._status.encode((1 if lockstep else 0, 1 if self.timed_out else 0, self.report.ticks % (1 << 32),
                                     rejected, 1 if end_of_run else 0,
                                     1 if self.report.diverged_at_tick is not None else 0), self._status_counter)
        self._status_counter = (self._status_counter + 1) % e2e.COUNTER_MODULO
        self.io.send(self._status.frame_id, frame)

    def take_command(self, frame) -> bool:
        """A TorqueCommand frame, valid or not (in lockstep it closes the tick); a valid one
        becomes the newest command. Returns True if it was a TorqueCommand frame."""
        if frame.frame_id != self._command.frame_id:
            return False
        self.last_heard_ns = monotonic_ns()
        values = self._commands.accept(frame.data)
        if values is not None:
            self._newest = (values[0], values[1])
            self.report.commands += 1
        return True

    def _command_for_tick(self) -> tuple[float, float]:
        """The newest valid command; else the last one for at most the stale budget; else zero."""
        if self._newest is not None:
            self._held, self._newest, self._since_valid = self._newest, None, 0
        elif self._since_valid is not None:
            self._since_valid += 1
        holding = self._since_valid is not None and self._since_valid <= self.stale_budget_ticks
        if not holding and self._since_valid is not None and not self.timed_out:
            self.timed_out = True
            self.report.command_timeouts += 1
        if holding:
            self.timed_out = False
        return self._held if holding else (0.0, 0.0)

    # ------------------------------------------------------------------ one tick
    def step(self) -> bool:
        """Log this tick's row with its command, update the metrics, advance one tick. Returns
        False once the state has diverged (the run ends)."""
        k = self.report.ticks
        self.tau = self._command_for_tick()
        row = self.log[k]
        self.plant.log_row(self.tau[0], self.tau[1], row)
        self.metrics.update(row)
        self.plant.advance(*self.tau)
        self.report.ticks = k + 1
        self._counter = (self._counter + 1) % e2e.COUNTER_MODULO
        if not self.plant.state_valid():
            self.report.diverged_at_tick = k + 1
            return False
        return True

    def _peer_lost(self, now_ns: int) -> bool:
        return self.last_heard_ns is not None and now_ns - self.last_heard_ns > self.settings.peer_limit_s * 1e9

    def _finish(self, lockstep: bool, ended_by: str) -> PlantReport:
        self.report.ended_by = ended_by
        if ended_by == "peer_limit":
            self.tau = (0.0, 0.0)
        if ended_by in ("end", "diverged"):
            self.publish_status(lockstep, end_of_run=True)
        self.report.zero_torque_at_end = self.tau == (0.0, 0.0)
        return self.report

    # ------------------------------------------------------------------ drivers
    def run_lockstep(self, stop=lambda: False, poll_s: float = 0.2) -> PlantReport:
        """One tick per TorqueCommand frame. The first tick is published once the node says it is
        here (its ControllerStatus), so that it is published once, to a node that listens."""
        self.report.mode = "lockstep"
        node_status_id = self.protocol["ControllerStatus"].frame_id
        started = False
        while self.report.ticks < self.n_ticks:
            if stop():
                return self._finish(True, "stop")
            frame = self.io.recv(poll_s)
            if frame is not None and not started and frame.frame_id == node_status_id:
                started = True
                self.publish_state(True)
                continue
            if frame is not None and started and self.take_command(frame):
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
            while (frame := self.io.recv(0.0)) is not None:
                self.take_command(frame)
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

    def landing(self) -> Landing:
        """The run so far as a Landing (series and summary), like ``simulate``'s."""
        n = self.report.ticks
        log = self.log[:n]
        sc = self.sc.with_overrides(duration_s=max(n, 1) * PERIOD_S)
        diverged_at_s = None if self.report.diverged_at_tick is None else self.report.diverged_at_tick * PERIOD_S
        return Landing(sc, series_of(log), summarize(sc, self.metrics.as_dict(), log[-1] if n else np.zeros(N_COLUMNS),
                                                     diverged_at_s))
