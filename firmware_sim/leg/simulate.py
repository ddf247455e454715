"""The in-process lockstep landing: a scenario in, a time series and a summary out.

The whole tick loop (plant substeps, sensors, the core's law, logging, metrics) runs in C
(firmware_sim/csrc/lrt_sim.c); :class:`LockstepRun` hands it preallocated arrays, a chunk of
ticks at a time, and ``simulate`` turns a whole run into a :class:`~firmware_sim.leg.landing.Landing`.
The sweep runs the same loop without a log and with early verdicts (:class:`EarlyVerdict`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_sim.leg.landing import Landing, allocate_log, metrics_dict, series_of, summarize
from firmware_sim.plant import ffi, lib, plant_struct_values
from firmware_sim.leg.scenario import LoadedScenario
from firmware_sim.plant.sensors import sensor_struct_values
from firmware_sim.runs import LandingRun
from lander_rt import termination
from lander_rt.core import Controller, GainScheduler, supervisor_struct_values
from lander_rt.loop import PERIOD_S
from lander_rt.node import NAV_STALE_TICKS

# Why a run stopped: the names of LRT_STOP_* (an early verdict, or the end of the run).
STOPS = {lib.LRT_STOP_NONE: "end", lib.LRT_STOP_ESCAPE: "escape", lib.LRT_STOP_BOUNCE: "bounce",
         lib.LRT_STOP_SETTLED: "settled", lib.LRT_STOP_DIVERGED: "diverged"}


NAVIGATION_PERIOD_TICKS = 100  # the navigation estimate at 10 Hz, the first at release
NAVIGATION_STALE_TICKS = NAV_STALE_TICKS  # stale after 200 ms, as the node takes it
NAVIGATION_RESOLUTION_MPS = 0.001  # NavEstimate.DescentVelocity's resolution (lander.dbc; a test compares)


@dataclass(frozen=True)
class EarlyVerdict:
    """End a run once its verdict is certain (lrt_sim.h says why each is exact)."""

    fall_height_m: float        # H of the escape velocity sqrt(2 g H)
    max_foot_lift_m: float      # a bounce, once passed while airborne below escape
    max_body_rise_m: float
    settle_hold_s: float        # settled this long ends the run


def set_navigation(nav, lander, schedule, navigation) -> None:
    """Fill an lrt_sim_navigation (a single leg's loop's or a tripod's) with a loaded gain schedule
    and a scenario's navigation settings (error_fraction, delay_ticks)."""
    data = GainScheduler(lander, schedule).struct_bytes()  # checked by the core
    if len(data) != ffi.sizeof("lrt_gain_schedule"):
        raise RuntimeError("lrt_gain_schedule differs between the core and the plant module")
    ffi.memmove(ffi.addressof(nav, "schedule"), data, len(data))
    nav.enabled = 1
    nav.error_fraction = navigation.error_fraction
    nav.delay_ticks = navigation.delay_ticks
    nav.period_ticks = NAVIGATION_PERIOD_TICKS
    nav.stale_ticks = NAVIGATION_STALE_TICKS
    nav.resolution = NAVIGATION_RESOLUTION_MPS


def navigation_summary(file: str, ns, navigation) -> dict:
    """A run's schedule: the band at the latch and when, the band now, its counts (ns: an
    lrt_sim_nav_state), and the estimate's error and delay that decided them (the scenario's navigation:)."""
    return {"file": file, "latched_band": int(ns.latched_band) if ns.latched_band >= 0 else None,
            "latched_time_s": ns.latched_time, "band": int(ns.schedule.band), "refused": int(ns.schedule.refused),
            "switches": int(ns.schedule.switches), "out_of_table": int(ns.schedule.out_of_table),
            "error_fraction": navigation.error_fraction, "delay_ticks": navigation.delay_ticks}


def sim_config(sc: LoadedScenario, early: EarlyVerdict | None = None, fused_engine: bool = False):
    """The lrt_sim_config of a scenario: the true plant, the controller (the core's own
    struct, copied), the sensors and the loop settings. ``fused_engine``: the plant integrated by
    the engine before the fast one, bit for bit (lrt_plant.h LRT_ENGINE_FUSED; tests and benchmarks
    compare the two)."""
    s = sc.scenario
    cfg = ffi.new("lrt_sim_config *", {
        "plant": plant_struct_values(sc.true_leg(), sc.ground, s.contact_law, s.substeps_per_tick, PERIOD_S),
        "supervisor": supervisor_struct_values(sc.lander.supervisor),
        "sensors": sensor_struct_values(s.sensors),
        "torque_resolution": s.torque_resolution_nm,
        "arm_tick": s.arm_delay_ticks,
        "settle_speed": s.verdict.settle_speed_mps,
    })
    cfg.plant.engine = lib.LRT_ENGINE_FUSED if fused_engine else lib.LRT_ENGINE_FAST
    data = Controller(sc.lander, sc.gains).struct_bytes()
    if len(data) != ffi.sizeof("lrt_controller"):
        raise RuntimeError("lrt_controller differs between the core and the plant module")
    ffi.memmove(ffi.addressof(cfg[0], "controller"), data, len(data))
    if sc.schedule is not None:
        set_navigation(cfg.navigation, sc.lander, sc.schedule, s.navigation)
    if early is not None:
        cfg.early_verdict = 1
        cfg.release_height = s.initial.body_height_m
        cfg.fall_height = early.fall_height_m
        cfg.escape_velocity = math.nan
        cfg.max_foot_lift = early.max_foot_lift_m
        cfg.max_body_rise = early.max_body_rise_m
        cfg.settle_hold_s = early.settle_hold_s
    return cfg


class CLoopRun:
    """What a kind's run in its C loop says of its end, from the loop's state: why it stopped (its
    kind's ``STOPS``) and when it diverged. LockstepRun and TripodRun are ones."""

    STOPS: dict[int, str]

    @property
    def stop(self) -> str:
        """Why the run stopped: end, diverged, settled, or the kind's early verdicts."""
        return self.STOPS[self._state.stop_reason]

    @property
    def diverged_at_s(self) -> float | None:
        """The time of the last tick integrated before the state diverged, or None."""
        return self.ticks * PERIOD_S if self._state.stop_reason == lib.LRT_STOP_DIVERGED else None


class LockstepRun(CLoopRun):
    """A scenario's run in the C loop, advanced a chunk of ticks at a time."""

    STOPS = STOPS

    def __init__(self, sc: LoadedScenario, early: EarlyVerdict | None = None, fused_engine: bool = False):
        s = sc.scenario
        self.scenario = sc
        self.n_ticks = int(round(s.duration_s / PERIOD_S))
        self.ticks = 0
        self._cfg = sim_config(sc, early, fused_engine)
        self._state = ffi.new("lrt_sim_state *")
        lib.lrt_sim_init(self._cfg, self._state, s.initial.body_height_m, s.initial.descent_velocity_mps,
                         ffi.new("double[2]", [s.initial.hip_rad, s.initial.knee_rad]))

    def run(self, n_ticks: int, log: np.ndarray | None = None) -> int:
        """Run up to n_ticks; log (n_ticks x N_COLUMNS, C-contiguous), if given, gets their rows.
        Returns the ticks run: fewer once an early verdict stopped the run."""
        out = ffi.NULL if log is None else ffi.cast("double *", ffi.from_buffer(log))
        ran = lib.lrt_sim_run(self._cfg, self._state, n_ticks, out)
        self.ticks += ran
        return ran

    @property
    def predicted_rise_m(self) -> float:
        """v_cm^2 / 2g at the latest liftoff: the CoM's ballistic rise."""
        return self._state.predicted_rise

    def last_row(self) -> np.ndarray:
        """The last tick's log row (kept by the metrics)."""
        return np.frombuffer(ffi.buffer(self._state.metrics.previous), dtype=np.float64).copy()

    @property
    def gain_band(self) -> int | None:
        """The schedule's band in use (None without a schedule)."""
        return int(self._state.nav.schedule.band) if self.scenario.schedule is not None else None

    def schedule_summary(self) -> dict | None:
        """The schedule's band at the latch and when, the band now, its counts (None without one)."""
        if self.scenario.schedule is None:
            return None
        return navigation_summary(self.scenario.scenario.schedule, self._state.nav, self.scenario.scenario.navigation)

    def summary(self) -> dict:
        out = summarize(self.scenario, metrics_dict(self._state.metrics), self.last_row(), self.diverged_at_s)
        if self.scenario.schedule is not None:  # the schedule's bands give the gains, not the gains file
            out["schedule"] = self.schedule_summary()
            out["gains"] = f"the schedule {self.scenario.scenario.schedule} (bands' gains; {out['gains']} unused)"
        return out


def fly_logged(run: LandingRun, log: np.ndarray, name: str, progress: bool = False, chunk_ticks: int = 1000) -> int:
    """Fly any kind's lockstep run (firmware_sim.runs.LandingRun: LockstepRun, TripodRun) to its end
    or its divergence, a chunk at a time, into log; a tqdm bar of simulated seconds when
    progress. Returns the ticks run."""
    bar = None
    if progress:
        from tqdm import tqdm

        from lander_rt.outputs import ProgressStream
        bar = tqdm(total=round(run.n_ticks * PERIOD_S, 3), unit="sim s", desc=name, leave=False,
                   file=ProgressStream())
    while run.ticks < run.n_ticks:
        start = run.ticks
        termination.check()  # a SIGTERM Python swallowed in a callback stops the flying here
        n = run.run(min(chunk_ticks, run.n_ticks - start), log[start:])
        if bar is not None:
            bar.update(n * PERIOD_S)
        if run.stop == "diverged":
            break
    if bar is not None:
        bar.close()
    return run.ticks


def simulate(sc: LoadedScenario, *, progress: bool = False, chunk_ticks: int = 1000) -> Landing:
    """Run a scenario in lockstep, far faster than real time."""
    log = allocate_log(sc)
    run = LockstepRun(sc)
    ticks = fly_logged(run, log, sc.name, progress, chunk_ticks)
    return Landing(sc, series_of(log[:ticks]), run.summary())
