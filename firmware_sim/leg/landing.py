"""A landing's record and judgement: the time-series columns, the metrics, the verdict, the summary.

The same for every way a landing is flown: in-process (``simulate``), over CAN (the plant
emulator) and in batches (``sweep``). The metrics are accumulated in C, tick by tick, from
each log row (``lrt_sim_metrics_update`` in firmware_sim/csrc/lrt_sim.c); here they become
a verdict and a summary whose keys are public (``summary.json``).

Verdicts (docs/model.md §11), in order of precedence: *diverged*: the integration left the
plant's physical bounds or turned non-finite (lrt_plant_state_valid), so this is not a landing;
*through_ground*: the body ends below the ground (y_b < 0: the leg folded and the body went through,
a lander far heavier than its legs or its ground can hold); *no_touchdown*: the foot never reached
the ground; *escape*, *bounce*, *soft*:
*soft*: after touchdown the foot never lifts more than
``max_foot_lift_m``, the body never rises more than ``max_body_rise_m`` above its touchdown
height, and at the end the foot is down and |dy_b| < ``settle_speed_mps``. *escape*: while
airborne after a touchdown, the whole system's CoM rose faster than the escape velocity
(sqrt(2 g H) by default, H the release height above touchdown). *bounce*: otherwise.
Saturation is a flag (``saturated_ticks``), not a verdict.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from firmware_sim.plant import ffi, lib
from firmware_sim import runs, verdicts
from firmware_sim.leg.scenario import LoadedScenario
from firmware_sim.runs import LoadedLandingScenario
from lander_rt import config
from lander_rt.core import Fault
from lander_rt.loop import PERIOD_S

# The time series' public column names (series.csv), with units, and their LRT_LOG_* index.
COLUMNS = (
    ("t_s", lib.LRT_LOG_T),
    ("y_b_m", lib.LRT_LOG_Y_B),
    ("dy_b_mps", lib.LRT_LOG_DY_B),
    ("q1_rad", lib.LRT_LOG_Q1),
    ("q2_rad", lib.LRT_LOG_Q2),
    ("dq1_radps", lib.LRT_LOG_DQ1),
    ("dq2_radps", lib.LRT_LOG_DQ2),
    ("x_f_m", lib.LRT_LOG_X_F),
    ("y_f_m", lib.LRT_LOG_Y_F),
    ("f_normal_n", lib.LRT_LOG_F_IMP),
    ("f_friction_n", lib.LRT_LOG_F_F),
    ("tau_hip_nm", lib.LRT_LOG_TAU_HIP),
    ("tau_knee_nm", lib.LRT_LOG_TAU_KNEE),
    ("com_velocity_mps", lib.LRT_LOG_COM_VELOCITY),
    ("status", lib.LRT_LOG_STATUS),
    ("lifecycle", lib.LRT_LOG_LIFECYCLE),
    ("fault", lib.LRT_LOG_FAULT),
)
INTEGER_COLUMNS = {"status": np.uint32, "lifecycle": np.int32, "fault": np.int32}
VERDICTS = verdicts.LEG  # in order of precedence (firmware_sim/verdicts.py)
N_COLUMNS = lib.LRT_LOG_COLUMNS
Y_B, DY_B, Y_F, T = lib.LRT_LOG_Y_B, lib.LRT_LOG_DY_B, lib.LRT_LOG_Y_F, lib.LRT_LOG_T


# A flown landing keeps its whole series in memory (and writes it to series.csv): at most this
# much, and at most half the memory free when the run starts. A sweep keeps no series.
LOG_LIMIT_BYTES = 2 << 30


def _free_memory_bytes() -> int | None:
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def allocate_series(path, duration_s: float, n_columns: int) -> np.ndarray:
    """The empty series of a whole flown run (ticks x n_columns) of the scenario at path, or
    ConfigError if it would not fit."""
    n_ticks = int(round(duration_s / PERIOD_S))
    row_bytes = n_columns * 8
    free = _free_memory_bytes()
    limit = LOG_LIMIT_BYTES if free is None else min(LOG_LIMIT_BYTES, free // 2)
    if n_ticks * row_bytes > limit:
        fits_s = limit // row_bytes * PERIOD_S
        raise config.ConfigError(str(path), [
            f"duration_s: {duration_s:g} s would need a {n_ticks * row_bytes / 2**30:.1f} GiB series "
            f"({row_bytes} B per 1 ms tick); at most {fits_s:.0f} s fit here (the smaller of "
            f"{LOG_LIMIT_BYTES >> 30} GiB and half the free memory). Shorten duration_s, or sweep it: a sweep keeps "
            f"no series"])
    return np.zeros((n_ticks, n_columns), dtype=np.float64)


def allocate_log(sc: LoadedScenario) -> np.ndarray:
    """The empty series of a single leg's whole flown run (ticks x N_COLUMNS), or ConfigError."""
    return allocate_series(sc.path, sc.scenario.duration_s, N_COLUMNS)


@dataclass
class Landing:
    """One landing: the scenario, its time series (SI columns) and summary."""

    scenario: LoadedLandingScenario  # a single leg's or a tripod's (firmware_sim.runs)
    series: dict[str, np.ndarray]
    summary: dict = field(default_factory=dict)


def series_of(log: np.ndarray) -> dict[str, np.ndarray]:
    """The time series by public column name, from log rows of N_COLUMNS."""
    return runs.series_of(log, COLUMNS, INTEGER_COLUMNS)


METRIC_FIELDS = ffi.typeof("lrt_sim_metrics").fields  # (name, cffi field), in the struct's order
# The fields of lrt_sim_metrics that are no metric: state the update keeps between ticks (each with
# why; tests/sim/test_landing_metrics.py checks every other field reaches the summary).
INTERNAL_METRICS = {
    "previous": "the log row before, for the crossings",
    "airborne": "whether the foot is off the ground now, for the liftoffs",
    "touchdown_foot_x": "the foot's x at touchdown, for max_slip",
}


def metrics_dict(m) -> dict:
    """An lrt_sim_metrics struct as a dict of its fields (pairs as lists)."""
    return runs.metrics_of(m, METRIC_FIELDS, INTERNAL_METRICS)


class LandingMetrics:
    """The metrics of a landing whose ticks are stepped from Python (the plant emulator)."""

    def __init__(self, settle_speed_mps: float):
        self.settle_speed_mps = settle_speed_mps
        self._m = ffi.new("lrt_sim_metrics *")
        lib.lrt_sim_metrics_reset(self._m)

    def update(self, row: np.ndarray) -> None:
        """Take one tick's log row."""
        lib.lrt_sim_metrics_update(self._m, self.settle_speed_mps, ffi.cast("double *", ffi.from_buffer(row)))

    def as_dict(self) -> dict:
        return metrics_dict(self._m)


def escape_velocity(sc: LoadedScenario, metrics: dict) -> tuple[float, float]:
    """(H, escape velocity), m and m/s: sqrt(2 g H) with H the release height above touchdown,
    unless the scenario's verdict settings name H or the escape velocity itself."""
    s = sc.scenario
    return runs.escape_velocity(s.verdict, s.gravity_mps2, s.initial.body_height_m - metrics["touchdown_body_height"],
                                bool(metrics["touched"]))


def verdict(sc: LoadedScenario, metrics: dict, final_row: np.ndarray, diverged: bool = False) -> str:
    """One of VERDICTS, the first that applies (the module docstring states each)."""
    v = sc.scenario.verdict
    if diverged:
        return "diverged"
    if final_row[Y_B] < 0.0:
        return "through_ground"
    if not metrics["touched"]:
        return "no_touchdown"
    if metrics["liftoffs"] > 0 and metrics["max_airborne_com_velocity"] > escape_velocity(sc, metrics)[1]:
        return "escape"
    foot_down = final_row[Y_F] < 0.0
    if (metrics["max_foot_lift"] <= v.max_foot_lift_m and metrics["max_body_rise"] <= v.max_body_rise_m
            and foot_down and abs(final_row[DY_B]) < v.settle_speed_mps):
        return "soft"
    return "bounce"


def summarize(sc: LoadedScenario, metrics: dict, final_row: np.ndarray, diverged_at_s: float | None = None) -> dict:
    """The summary of a landing (summary.json's keys) from the loop's metrics and its last row;
    diverged_at_s: the time the integration diverged, if it did."""
    s = sc.scenario
    t_end = float(final_row[T])
    touched = bool(metrics["touched"])
    fall_height, v_escape = escape_velocity(sc, metrics)
    settled = touched and metrics["last_unsettled_time"] < t_end
    return {
        "scenario": sc.name,
        "gains": s.gains,
        "contact_law": s.contact_law,
        "release_height_m": s.initial.body_height_m,
        "release_velocity_mps": s.initial.descent_velocity_mps,
        "touchdown_time_s": metrics["touchdown_time"],
        "touchdown_tick_time_s": metrics["touchdown_tick_time"],
        "descent_velocity_mps": metrics["touchdown_body_velocity"],
        "touchdown_body_height_m": metrics["touchdown_body_height"],
        "max_body_rebound_m": metrics["max_body_rise"],
        "max_foot_lift_m": metrics["max_foot_lift"],
        "max_slip_m": metrics["max_slip"],
        "peak_tau_hip_nm": metrics["peak_torque"][0],
        "peak_tau_hip_time_s": metrics["peak_torque_time"][0],
        "peak_tau_knee_nm": metrics["peak_torque"][1],
        "peak_tau_knee_time_s": metrics["peak_torque_time"][1],
        "peak_normal_force_n": metrics["peak_f_imp"],
        "peak_normal_force_time_s": metrics["peak_f_imp_time"],
        "min_normal_force_n": metrics["min_f_imp"],
        "liftoffs": metrics["liftoffs"],
        "first_liftoff_time_s": metrics["first_liftoff_time"],
        "last_touchdown_time_s": metrics["last_touchdown_time"],
        "max_airborne_com_velocity_mps": metrics["max_airborne_com_velocity"] if metrics["liftoffs"] else math.nan,
        "max_airborne_com_velocity_time_s": metrics["max_airborne_com_velocity_time"],
        "fall_height_m": fall_height,
        "escape_velocity_mps": v_escape,
        "settle_time_s": (metrics["last_unsettled_time"] + PERIOD_S - metrics["touchdown_tick_time"]
                          if settled else math.nan),
        "final_foot_down": bool(final_row[Y_F] < 0.0),
        "final_body_speed_mps": abs(float(final_row[DY_B])),
        "final_body_height_m": float(final_row[Y_B]),
        "saturated_ticks": metrics["saturated_ticks"],
        "activation_time_s": metrics["activation_time"],
        "first_fault_time_s": metrics["first_fault_time"],
        "first_fault": Fault(metrics["first_fault"]).name,
        "status_union": metrics["status_union"],
        "duration_s": round(round(s.duration_s / PERIOD_S) * PERIOD_S, 9),  # what was flown: whole ticks
        "diverged_at_s": math.nan if diverged_at_s is None else diverged_at_s,
        "verdict": verdict(sc, metrics, final_row, diverged_at_s is not None),
    }


# How far two engines' summaries of one landing may differ (issue 14: every verdict identical, every
# metric within 1 µm and 0.01 N·m), by the unit that ends a key's name; any other value must be equal.
ENGINE_TOLERANCES = {"_m": 1e-6, "_nm": 0.01, "_n": 0.01, "_mps": 1e-6, "_s": 1e-6}


def summaries_disagree(a: dict, b: dict, tolerances: dict[str, float] = ENGINE_TOLERANCES) -> list[str]:
    """The keys on which two summaries of one landing differ beyond the tolerances (by the unit that
    ends a key's name; ENGINE_TOLERANCES unless given), each with both values: empty when they agree."""
    out = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        tol = next((t for unit, t in tolerances.items() if key.endswith(unit)), None)
        numeric = isinstance(x, float) and isinstance(y, float)
        if numeric and tol is not None:
            same = (math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= tol
        else:
            same = x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))
        if not same:
            out.append(f"{key}: {x!r} against {y!r}")
    return out
