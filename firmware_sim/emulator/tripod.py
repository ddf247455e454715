"""The tripod's plant-emulator process: the tripod plant behind three CAN buses, leg i on bus i.

Each tick: each leg's command (the newest valid TorqueCommand on its bus; a rejected or
missing one holds that leg's last valid command for at most the stale budget, then zero
torque: the single leg's rule, leg by leg) -> the tripod plant advances -> each leg's sensors
-> HipState, KneeState, FootForce on that leg's bus (one alive counter per tick); every
IMU_EVERY_TICKS ticks the body's ImuAttitude and ImuRate on the buses lander.dbc puts them on
(bus 0); PlantStatus every 100 ms on every bus; with a gain schedule, NavEstimate (the whole CoM's
vertical velocity) at 10 Hz on every bus, as the in-process loop samples it. The drivers are the single leg's
(firmware_sim/emulator/bus_plant.py, ``BusPlant``):

- lockstep: the plant publishes its first tick once the node says it is here (ControllerStatus
  on any bus), then advances a tick once that tick's TorqueCommand has arrived on every bus,
  valid or not; no timeout advances it;
- real time: 1 kHz on absolute deadlines, the newest command of each leg applied.

It runs the in-process loop's own plant and sensors (``TripodRun.sense``/``apply``, in C), so its
rows' physical columns and the metrics taken from them are the in-process simulation's, and a
run over CAN is compared with ``simulate`` directly. The plant does not run the controller's
lifecycle: its log's lifecycle and fault columns are the newest ControllerStatus heard on each
bus (the lander's lifecycle and that leg's fault, 10 Hz, from the row after the tick it was sent
with), its status columns the bits each leg's command frame carried; the metrics taken from those
(activation, degraded and first-fault times, saturated ticks) are as heard, and the summary's
leg_fault_policy is null (the node's, which the plant does not know).
"""
from __future__ import annotations

from firmware_sim.emulator.bus_plant import BusPlant, PlantSettings, send_state_frames
from firmware_sim.leg.landing import Landing, allocate_series
from firmware_sim.plant.sensors import INPUTS
from firmware_sim.plant.tripod import LEGS
from firmware_sim.tripod.landing import N_COLUMNS, TripodRun, series_of
from firmware_sim.tripod.scenario import LoadedTripodScenario
from lander_rt.core import Fault, Lifecycle
from lander_rt.loop import PERIOD_S
from lander_rt.node import COMMAND_STATUS_BITS
from lander_rt.protocol import e2e
from lander_rt.protocol.codec import STATE_FRAMES, Protocol
from lander_rt.protocol.imu import attitude_signals

IMU_EVERY_TICKS = 10  # ImuAttitude and ImuRate at 100 Hz (lander.dbc's 10 ms)


class TripodPlantEmulator(BusPlant):
    legs = LEGS

    def __init__(self, sc: LoadedTripodScenario, io, protocol: Protocol, settings: PlantSettings = PlantSettings()):
        super().__init__(sc.lander, io, protocol, settings, settings.budget(sc))
        self.sc = sc
        self.run = TripodRun(sc)
        self.n_ticks = self.run.n_ticks
        self.log = allocate_series(sc.path, sc.scenario.duration_s, N_COLUMNS)
        self._codecs = [protocol[n] for n in STATE_FRAMES]
        self._silent_from = [sc.scenario.leg_sensors(i).silent_from_ticks() for i in range(LEGS)]
        self._imu = [(protocol[name], protocol[name].buses) for name in ("ImuAttitude", "ImuRate")]
        self._imu_counter = 0
        # The controller's lifecycle as heard: [lander, leg 0 lifecycle, leg 0 fault, ... leg 2 fault].
        self.heard_lifecycle = [int(Lifecycle.INACTIVE)] + [int(Lifecycle.INACTIVE), int(Fault.NONE)] * LEGS
        self._heard_pending: list[tuple[int, int] | None] = [None] * LEGS
        self.init_navigation(sc)

    def true_descent_velocity(self) -> float:
        """The whole CoM's vertical velocity (m/s), as the in-process loop's estimate."""
        return self.run.descent_velocity_mps()

    def heard(self, values: tuple, bus: int) -> None:
        """A ControllerStatus on a leg's bus (the lander's lifecycle, that leg's fault), kept until the
        next command taken on that bus: a status the node sends with tick k's command then shows in
        row k + 1 whatever order the buses' frames are read in, so lockstep logs it deterministically."""
        self._heard_pending[bus] = (int(values[0]), int(values[1]))

    def take_command(self, frame, bus: int = 0) -> bool:
        is_command = super().take_command(frame, bus)
        if is_command:
            self._apply_heard(bus)
        return is_command

    def take_tick_command(self, frame, bus: int) -> bool:
        taken = super().take_tick_command(frame, bus)
        if taken:
            self._apply_heard(bus)
        return taken

    def _apply_heard(self, bus: int) -> None:
        if self._heard_pending[bus] is not None:
            (lander, fault), self._heard_pending[bus] = self._heard_pending[bus], None
            h = self.heard_lifecycle
            h[0] = lander
            # Leg i's lifecycle as ControllerStatus tells it: FAULT with a fault, else on while the
            # lander is ACTIVE or DEGRADED (an approximation where a DEGRADED lander has a leg INACTIVE).
            h[1 + 2 * bus] = int(Lifecycle.FAULT) if fault != Fault.NONE else (
                int(Lifecycle.ACTIVE) if lander in (Lifecycle.ACTIVE, Lifecycle.DEGRADED) else int(Lifecycle.INACTIVE))
            h[2 + 2 * bus] = fault

    def publish_state(self, lockstep: bool) -> None:
        k = self.report.ticks
        self.publish_navigation()  # a scheduled scenario's, before the state frames
        for leg, m in enumerate(self.run.sense()):
            silent = [k >= self._silent_from[leg][i] for i in range(len(INPUTS))]
            self.published[leg] = send_state_frames(self.io, leg, self._codecs, m, k, silent, lockstep)
        if k % IMU_EVERY_TICKS == 0:
            attitude, rate = self.run.body()
            for (codec, buses), values in zip(self._imu, (attitude_signals(attitude), rate)):
                frame = codec.encode(codec.saturate(values), self._imu_counter)
                for bus in buses:
                    self.io.send_on(bus, codec.frame_id, frame)
            self._imu_counter = (self._imu_counter + 1) % e2e.COUNTER_MODULO

    def advance(self, tick: int) -> bool:
        status = [sum(b for b, on in zip(COMMAND_STATUS_BITS, h.status_bits) if on) for h in self._holds]
        return self.run.apply(list(self.tau), status, self.heard_lifecycle, self.log[tick])

    def landing(self) -> Landing:
        """The run so far as a Landing (series and summary), like ``simulate``'s."""
        n = self.report.ticks
        sc = self.sc.with_duration(max(n, 1) * PERIOD_S)
        summary = self.run.summary()
        summary["leg_fault_policy"] = None  # the node's: the plant does not know it
        return Landing(sc, series_of(self.log[:n]), summary)
