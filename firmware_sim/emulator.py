"""The plant-emulator process: the simulation's plant behind CAN.

Each tick: the newest valid TorqueCommand (or zero torque once commands have stopped
for ``watchdog_s`` of wall clock, like a motor driver's watchdog) -> Plant.advance ->
sensors -> HipState, KneeState, FootForce frames (in that order, one alive counter per
tick). Two modes:

- lockstep: the node drives time. The plant publishes tick k's frames, waits for one
  command (zero-torque commands of an inactive node included), applies it over the tick
  and publishes tick k+1. Deterministic, faster than real time.
- real time: the plant follows the wall clock at 1 kHz on absolute deadlines, publishes
  every tick and applies the newest command; a late wake-up is caught up by stepping the
  missed ticks (counted).

It logs the same rows, and updates the same landing metrics, as the in-process loop
(firmware_sim/csrc/lrt_sim.c), so a run over CAN is compared with ``simulate`` directly.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware_sim.landing import N_COLUMNS, Landing, LandingMetrics, series_of, summarize
from firmware_sim.plant import Plant
from firmware_sim.scenario import LoadedScenario
from firmware_sim.sensors import Sensors
from lander_rt.config import setting
from lander_rt.loop import PERIOD_S, STATUS_EVERY_TICKS, monotonic_ns, no_gc_pauses, sleep_until_ns
from lander_rt.protocol import e2e
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import STATE_FRAMES, Protocol
from lander_rt.protocol.rejection import RejectionCounts

COMMAND = "TorqueCommand"


@dataclass(frozen=True)
class PlantSettings:
    """The emulator's settings; the command line's options and their defaults come from here."""

    watchdog_s: float = setting(0.1, "--watchdog", "no valid command for this long: zero torque, s (wall clock)")
    resend_s: float = setting(0.5, "--resend", "lockstep: repeat tick 0's frames until a command, s")


@dataclass
class PlantReport:
    ticks: int = 0
    commands: int = 0
    rejected: RejectionCounts = field(default_factory=RejectionCounts)
    lost: dict = field(default_factory=dict)   # frame kind -> frames lost in sequence
    command_timeouts: int = 0        # transitions into the watchdog's zero torque
    zero_torque_at_end: bool = False
    caught_up_ticks: int = 0         # real time: ticks stepped to catch up after a late wake
    mode: str = "lockstep"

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
        self.plant = Plant.released(sc)
        self.sensors = Sensors(sc.scenario.sensors)
        self._codecs = [protocol[n] for n in STATE_FRAMES]
        self._command = protocol[COMMAND]
        self._status = protocol["PlantStatus"]
        self.n_ticks = int(round(sc.scenario.duration_s / PERIOD_S))
        self.log = np.zeros((self.n_ticks, N_COLUMNS))
        self.metrics = LandingMetrics(sc.scenario.verdict.settle_speed_mps)
        self.report = PlantReport()
        self._commands = Acceptance(self._command, self.report.rejected, self.report.lost, max_delta=4)
        self._counter = 0
        self._status_counter = 0
        self.tau = (0.0, 0.0)
        self.last_command_ns: int | None = None
        self.timed_out = False

    # ------------------------------------------------------------------ frames
    def publish_state(self) -> None:
        """The sensor frames of the current tick, one alive counter for the three."""
        m = self.sensors.sample(self.plant.sensor_truth())
        values = ((m[0], m[2]), (m[1], m[3]), (m[4], m[5]))  # (q1, dq1), (q2, dq2), (f_imp, f_f)
        for codec, v in zip(self._codecs, values):
            self.io.send(codec.frame_id, codec.encode(codec.saturate(v), self._counter))

    def publish_status(self, lockstep: bool) -> None:
        rejected = min(self.report.rejected.total, 65535)
        frame = self._status.encode((1 if lockstep else 0, 1 if self.timed_out else 0,
                                     self.report.ticks % (1 << 32), rejected), self._status_counter)
        self._status_counter = (self._status_counter + 1) % e2e.COUNTER_MODULO
        self.io.send(self._status.frame_id, frame)

    def take_command(self, frame) -> bool:
        """A valid TorqueCommand becomes the held torque. Returns True if it was one."""
        if frame.frame_id != self._command.frame_id:
            return False
        tau = self._commands.accept(frame.data)
        if tau is None:
            return False
        self.tau = tau
        self.last_command_ns = monotonic_ns()
        self.report.commands += 1
        self.timed_out = False
        return True

    def _watchdog(self, now_ns: int) -> None:
        if self.last_command_ns is not None and not self.timed_out and \
                now_ns - self.last_command_ns > self.settings.watchdog_s * 1e9:
            self.timed_out = True
            self.report.command_timeouts += 1
        if self.timed_out:
            self.tau = (0.0, 0.0)

    # ------------------------------------------------------------------ one tick
    def step(self) -> None:
        """Log this tick's row with the held torque, update the metrics, advance one tick."""
        k = self.report.ticks
        row = self.log[k]
        self.plant.log_row(self.tau[0], self.tau[1], 0, row)  # the plant does not see the law's status
        self.metrics.update(row)
        self.plant.advance(*self.tau)
        self.report.ticks = k + 1
        self._counter = (self._counter + 1) % e2e.COUNTER_MODULO

    # ------------------------------------------------------------------ drivers
    def run_lockstep(self, stop=lambda: False) -> PlantReport:
        self.report.mode = "lockstep"
        resend_ns = self.settings.resend_s * 1e9
        self.publish_state()
        last_publish = monotonic_ns()
        while self.report.ticks < self.n_ticks and not stop():
            frame = self.io.recv(min(self.settings.watchdog_s, self.settings.resend_s))
            now = monotonic_ns()
            if frame is not None and self.take_command(frame):
                self.step()
                if self.report.ticks < self.n_ticks:
                    self.publish_state()
                if self.report.ticks % STATUS_EVERY_TICKS == 0:
                    self.publish_status(True)
                last_publish = now
                continue
            self._watchdog(now)
            # Until the first command, the node may not be listening yet: say tick 0 again.
            if self.last_command_ns is None and now - last_publish > resend_ns:
                self.publish_state()
                last_publish = now
            if self.timed_out and now - last_publish > resend_ns:
                self.publish_status(True)
                last_publish = now
        self.report.zero_torque_at_end = self.tau == (0.0, 0.0)
        return self.report

    def run_realtime(self, stop=lambda: False) -> PlantReport:
        with no_gc_pauses():
            return self._run_realtime(stop)

    def _run_realtime(self, stop) -> PlantReport:
        self.report.mode = "realtime"
        period = int(round(PERIOD_S * 1e9))
        t0 = monotonic_ns()
        next_status = t0
        while self.report.ticks < self.n_ticks and not stop():
            while (frame := self.io.recv(0.0)) is not None:
                self.take_command(frame)
            now = monotonic_ns()
            self._watchdog(now)
            due = min(self.n_ticks, (now - t0) // period + 1)
            if due - self.report.ticks > 1:
                self.report.caught_up_ticks += due - self.report.ticks - 1
            while self.report.ticks < due:
                self.step()
            self.publish_state()
            if now >= next_status:
                self.publish_status(False)
                next_status += STATUS_EVERY_TICKS * period
            sleep_until_ns(t0 + self.report.ticks * period)
        self.report.zero_torque_at_end = self.tau == (0.0, 0.0)
        return self.report

    def landing(self) -> Landing:
        """The run so far as a Landing (series and summary), like ``simulate``'s."""
        n = self.report.ticks
        log = self.log[:n]
        sc = self.sc.with_overrides(duration_s=max(n, 1) * PERIOD_S)
        return Landing(sc, series_of(log), summarize(sc, self.metrics.as_dict(), log[-1] if n else np.zeros(N_COLUMNS)))
