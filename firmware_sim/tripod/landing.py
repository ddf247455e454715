"""A tripod landing in lockstep: a tripod scenario in, a time series, a summary and a verdict out.

The whole tick loop (the tripod plant, each leg's sensors and law, the lander's lifecycle,
logging, metrics) runs in C (firmware_sim/csrc/lrt_tripod_sim.c); :class:`TripodRun` hands it
preallocated arrays a chunk of ticks at a time, ``simulate_tripod`` makes a whole run a
:class:`~firmware_sim.leg.landing.Landing`, and an envelope sweep runs the same loop without a log and
with early verdicts.

Verdicts, in order of precedence (docs/tripod.md, "Verdicts"): *diverged* (the integration left
lrt_tripod_state_valid: not a landing), *no_touchdown*, *escape* (while every foot was off the
ground after a touchdown, the whole CoM rose faster than the escape velocity), *tip_over* (the
body axis beyond tip_angle_deg from the ground normal, or the CoM's projection along gravity
outside the feet's triangle for longer than tip_time_s while a foot was down), *bounce*, *soft*
(the body never struck the ground, the CoM never rose more than max_com_rise_m above its height
at the first touchdown, no foot
lifted more than max_foot_lift_m after its own first touchdown, and at the end every foot is
down, |v_CoM| < settle_speed_mps and |omega| < settle_rate_radps).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_sim import runs, verdicts
from firmware_sim.leg.landing import ENGINE_TOLERANCES, Landing, allocate_series, summaries_disagree
from firmware_sim.plant import ffi, lib
from firmware_sim.plant.sensors import sensor_struct_values
from firmware_sim.leg.simulate import CLoopRun, navigation_summary, set_navigation
from firmware_sim.plant.tripod import LEGS, TripodPlant
from firmware_sim.tripod.scenario import LoadedTripodScenario
from lander_rt import config
from lander_rt.core import LEG_FAULT_POLICIES, Controller, Fault, Lifecycle, supervisor_struct_values
from lander_rt.loop import PERIOD_S

VERDICTS = verdicts.TRIPOD  # in order of precedence (firmware_sim/verdicts.py)
STOPS = {lib.LRT_STOP_NONE: "end", lib.LRT_STOP_ESCAPE: "escape", lib.LRT_TRIPOD_STOP_TIP_OVER: "tip_over",
         lib.LRT_STOP_SETTLED: "settled", lib.LRT_STOP_DIVERGED: "diverged"}
TIP_OVER_RULES = {0: None, 1: "tilt", 2: "outside_triangle"}

# The series' public column names (series.csv) and their LRT_TRIPOD_LOG_* index; leg i's block
# is named leg<i>_<name>.
BODY_COLUMNS = (
    ("t_s", lib.LRT_TRIPOD_LOG_T),
    ("body_x_m", lib.LRT_TRIPOD_LOG_BODY_X), ("body_y_m", lib.LRT_TRIPOD_LOG_BODY_Y),
    ("body_z_m", lib.LRT_TRIPOD_LOG_BODY_Z),
    ("attitude_w", lib.LRT_TRIPOD_LOG_QW), ("attitude_x", lib.LRT_TRIPOD_LOG_QX),
    ("attitude_y", lib.LRT_TRIPOD_LOG_QY), ("attitude_z", lib.LRT_TRIPOD_LOG_QZ),
    ("rate_x_radps", lib.LRT_TRIPOD_LOG_RATE_X), ("rate_y_radps", lib.LRT_TRIPOD_LOG_RATE_Y),
    ("rate_z_radps", lib.LRT_TRIPOD_LOG_RATE_Z),
    ("tilt_rad", lib.LRT_TRIPOD_LOG_TILT),
    ("com_x_m", lib.LRT_TRIPOD_LOG_COM_X), ("com_y_m", lib.LRT_TRIPOD_LOG_COM_Y), ("com_z_m", lib.LRT_TRIPOD_LOG_COM_Z),
    ("com_vx_mps", lib.LRT_TRIPOD_LOG_COM_VX), ("com_vy_mps", lib.LRT_TRIPOD_LOG_COM_VY),
    ("com_vz_mps", lib.LRT_TRIPOD_LOG_COM_VZ),
    ("lifecycle", lib.LRT_TRIPOD_LOG_LIFECYCLE),
    ("body_ground_force_n", lib.LRT_TRIPOD_LOG_BODY_FORCE), ("body_lowest_m", lib.LRT_TRIPOD_LOG_BODY_LOWEST),
)
LEG_COLUMNS = (
    ("q1_rad", lib.LRT_TRIPOD_LEG_Q1), ("q2_rad", lib.LRT_TRIPOD_LEG_Q2),
    ("dq1_radps", lib.LRT_TRIPOD_LEG_DQ1), ("dq2_radps", lib.LRT_TRIPOD_LEG_DQ2),
    ("foot_x_m", lib.LRT_TRIPOD_LEG_FOOT_X), ("foot_y_m", lib.LRT_TRIPOD_LEG_FOOT_Y),
    ("foot_z_m", lib.LRT_TRIPOD_LEG_FOOT_Z), ("foot_lift_m", lib.LRT_TRIPOD_LEG_FOOT_LIFT),
    ("f_normal_n", lib.LRT_TRIPOD_LEG_F_IMP), ("f_friction_n", lib.LRT_TRIPOD_LEG_F_F),
    ("f_out_of_plane_n", lib.LRT_TRIPOD_LEG_F_OUT),
    ("tau_hip_nm", lib.LRT_TRIPOD_LEG_TAU_HIP), ("tau_knee_nm", lib.LRT_TRIPOD_LEG_TAU_KNEE),
    ("status", lib.LRT_TRIPOD_LEG_STATUS), ("lifecycle", lib.LRT_TRIPOD_LEG_LIFECYCLE),
    ("fault", lib.LRT_TRIPOD_LEG_FAULT),
)
COLUMNS = BODY_COLUMNS + tuple((f"leg{i}_{name}", lib.LRT_TRIPOD_LOG_LEG0 + i * lib.LRT_TRIPOD_LEG_COLUMNS + c)
                               for i in range(LEGS) for name, c in LEG_COLUMNS)
N_COLUMNS = lib.LRT_TRIPOD_LOG_COLUMNS
INTEGER_COLUMNS = {"lifecycle": np.int32, **{f"leg{i}_{n}": t for i in range(LEGS)
                                             for n, t in (("status", np.uint32), ("lifecycle", np.int32),
                                                          ("fault", np.int32))}}
if sorted(c for _, c in COLUMNS) != list(range(N_COLUMNS)):
    raise ImportError("lrt_tripod_sim.h's log columns and tripod_landing.COLUMNS differ")


# Bump when the tripod loop (firmware_sim/csrc/lrt_tripod_sim.c, the plant, the law) or a metric
# changes what a landing gives: an envelope's record is then not reused across the change.
ENGINE_VERSION = 2  # 2: the fast engine (lrt_tripod_params.engine LRT_ENGINE_FAST)


# How far two engines' tripod summaries of one landing may differ: the single leg's
# ENGINE_TOLERANCES, and for the tripod's own units 1e-4 degree (1.7 µrad), 1 µrad/s, and 1e-6 of
# each attitude quaternion's component.
TRIPOD_ENGINE_TOLERANCES = {**ENGINE_TOLERANCES, "_deg": 1e-4, "_radps": 1e-6, "_attitude": 1e-6}


def tripod_summaries_disagree(a: dict, b: dict) -> list[str]:
    """The keys on which two tripod summaries of one landing differ beyond TRIPOD_ENGINE_TOLERANCES
    (firmware_sim.leg.landing.summaries_disagree), a per-foot or per-joint list compared element by
    element (``key[i]``): empty when they agree."""
    def flat(s: dict) -> dict:
        out = {}
        for key, v in s.items():
            if isinstance(v, (list, tuple)):
                out.update({f"{key}[{i}]": x for i, x in enumerate(v)})
            else:
                out[key] = v
        return out

    def unit_last(key: str) -> str:  # "max_foot_lift_m[2]" -> "max_foot_lift[2]_m": the tolerance's unit last
        if key.endswith("]"):
            name, index = key[:key.index("[")], key[key.index("["):]
            stem, _, unit = name.rpartition("_")
            return f"{stem}{index}_{unit}" if stem else key
        return key

    fa, fb = flat(a), flat(b)
    return summaries_disagree({unit_last(k): v for k, v in fa.items()}, {unit_last(k): v for k, v in fb.items()},
                              TRIPOD_ENGINE_TOLERANCES)


@dataclass(frozen=True)
class TripodEarlyVerdict:
    """End an envelope landing once its verdict is certain (lrt_tripod_sim.h says why each is)."""

    settle_hold_s: float


def policy_of(sc: LoadedTripodScenario, policy: str | None) -> str:
    return sc.lander.tripod_lifecycle.leg_fault_policy if policy is None else policy


def release_com_height_m(model, release: dict) -> float:
    """The whole CoM's height (m) at a release (TripodScenario.release) of a model."""
    plant = TripodPlant(model)
    plant.reset(release["position"], release["attitude"], release["velocity"], q=release["q"])
    return float(plant.com()[0][1])


def sim_config(sc: LoadedTripodScenario, model, release_com_height: float, early: TripodEarlyVerdict | None = None,
               policy: str | None = None, fused_engine: bool = False):
    """The lrt_tripod_sim_config of a scenario and its model (policy: the lander file's
    leg_fault_policy unless given). ``fused_engine``: the plant integrated by the engine before
    the fast one, bit for bit (lrt_plant.h LRT_ENGINE_FUSED; tests and benchmarks compare them)."""
    s, v = sc.scenario, sc.scenario.verdict
    cfg = ffi.new("lrt_tripod_sim_config *", {
        "plant": model.struct_values(s.substeps_per_tick, PERIOD_S),
        "supervisor": supervisor_struct_values(sc.lander.supervisor),
        "lifecycle": {"leg_fault_policy": LEG_FAULT_POLICIES[policy_of(sc, policy)]},
        "sensors": [sensor_struct_values(s.leg_sensors(i)) for i in range(LEGS)],
        "torque_resolution": s.torque_resolution_nm,
        "arm_tick": s.arm_delay_ticks,
        "settle_speed": v.settle_speed_mps,
        "settle_rate": v.settle_rate_radps,
        "tip_angle": math.radians(v.tip_angle_deg),
        "tip_time": v.tip_time(s.gravity_mps2),
        "release_height": release_com_height,
        "fall_height": math.nan if v.fall_height_m is None else v.fall_height_m,
        "escape_velocity": math.nan if v.escape_velocity_mps is None else v.escape_velocity_mps,
    })
    cfg.plant.engine = lib.LRT_ENGINE_FUSED if fused_engine else lib.LRT_ENGINE_FAST
    if lib.lrt_tripod_lifecycle_check(ffi.addressof(cfg[0], "lifecycle")) != lib.LRT_CONFIG_OK:
        raise config.ConfigError(str(sc.path), ["tripod_lifecycle.leg_fault_policy: refused by the C core"])
    data = Controller(sc.lander, sc.gains).struct_bytes()
    if len(data) != ffi.sizeof("lrt_controller"):
        raise RuntimeError("lrt_controller differs between the core and the plant module")
    ffi.memmove(ffi.addressof(cfg[0], "controller"), data, len(data))
    if sc.schedule is not None:
        set_navigation(cfg.navigation, sc.lander, sc.schedule, s.navigation)
    if early is not None:
        cfg.early_verdict = 1
        cfg.settle_hold_s = early.settle_hold_s
    return cfg


class TripodRun(CLoopRun):
    """A tripod scenario's run in the C loop, advanced a chunk of ticks at a time."""

    STOPS = STOPS

    def __init__(self, sc: LoadedTripodScenario, early: TripodEarlyVerdict | None = None, policy: str | None = None,
                 fused_engine: bool = False):
        self.scenario = sc
        self.policy = policy_of(sc, policy)
        self.n_ticks = int(round(sc.scenario.duration_s / PERIOD_S))
        self.ticks = 0
        model = sc.model()
        r = self.release = sc.release(model)
        self.release_com_height_m = release_com_height_m(model, r)
        self._cfg = sim_config(sc, model, self.release_com_height_m, early, policy, fused_engine)
        self._state = ffi.new("lrt_tripod_sim_state *")
        lib.lrt_tripod_sim_init(self._cfg, self._state, list(r["position"]), list(r["attitude"]),
                                list(r["velocity"]), list(r["rate"]), list(r["q"]))
        self._meas = ffi.new(f"double[{LEGS}][6]")
        self._tau = ffi.new("double[6]")
        self._status = ffi.new("uint32_t[3]")
        self._lifecycle = ffi.new("int32_t[7]")

    def run(self, n_ticks: int, log: np.ndarray | None = None) -> int:
        """Run up to n_ticks; log (n_ticks x N_COLUMNS, C-contiguous), if given, gets their rows."""
        if log is not None and not (log.dtype == np.float64 and log.flags.c_contiguous and log.ndim == 2
                                    and log.shape[1] == N_COLUMNS and log.shape[0] >= n_ticks):
            raise ValueError(f"log must be a C-contiguous float64 array of at least {n_ticks} x {N_COLUMNS}, "
                             f"got {log.dtype} {log.shape}")
        out = ffi.NULL if log is None else ffi.cast("double *", ffi.from_buffer(log))
        ran = lib.lrt_tripod_sim_run(self._cfg, self._state, n_ticks, out)
        self.ticks += ran
        return ran

    # The plant's side of a tick for a controller elsewhere (the plant emulator): sense, then apply.
    def sense(self) -> list[tuple[float, ...]]:
        """Each leg's sensor sample at this tick: [q1, q2, dq1, dq2, f_imp, f_f] (rad, rad/s, N)."""
        lib.lrt_tripod_sim_sense(self._cfg, self._state, self._meas)
        return [tuple(self._meas[i]) for i in range(LEGS)]

    def body(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The body's attitude [w, x, y, z] (body to world) and rate (rad/s, body axes) now: what an IMU gives."""
        p = self._state.plant
        return tuple(p.attitude), tuple(p.rate)

    def apply(self, tau: list[float], status: list[int], lifecycle: list[int], row: np.ndarray) -> bool:
        """Log this tick's row with the commands tau (6, N m), each leg's law status and the
        controller's lifecycle as heard ([lander, then each leg's lifecycle and fault]); update the
        metrics; advance one tick. False once the state has diverged."""
        self._tau[0:6] = tau
        self._status[0:3] = status
        self._lifecycle[0:7] = lifecycle
        ok = lib.lrt_tripod_sim_apply(self._cfg, self._state, self._tau, self._status, self._lifecycle,
                                      ffi.cast("double *", ffi.from_buffer(row)))
        self.ticks += 1
        return bool(ok)

    def last_row(self) -> np.ndarray:
        return np.frombuffer(ffi.buffer(self._state.last_row), dtype=np.float64).copy()

    def metrics(self) -> dict:
        return metrics_dict(self._state.metrics)

    @property
    def gain_band(self) -> int | None:
        """The schedule's band in use (None without a schedule)."""
        return int(self._state.nav.schedule.band) if self.scenario.schedule is not None else None

    def descent_velocity_mps(self) -> float:
        """The whole CoM's vertical velocity now (m/s): what the navigation estimate measures."""
        com, com_v = ffi.new("double[3]"), ffi.new("double[3]")
        lib.lrt_tripod_com(ffi.addressof(self._cfg[0], "plant"), ffi.addressof(self._state[0], "plant"), com, com_v)
        return com_v[1]

    def summary(self) -> dict:
        out = summarize(self.scenario, self.metrics(), self.last_row(), self.policy, self.release["position"][1],
                        self.release_com_height_m, self.diverged_at_s)
        if self.scenario.schedule is not None:  # the schedule's bands give the gains, not the gains file
            out["schedule"] = navigation_summary(self.scenario.scenario.schedule, self._state.nav,
                                                 self.scenario.scenario.navigation)
            out["gains"] = f"the schedule {self.scenario.scenario.schedule} (bands' gains; {out['gains']} unused)"
        return out


METRIC_FIELDS = ffi.typeof("lrt_tripod_metrics").fields  # (name, cffi field), in the struct's order
# The fields of lrt_tripod_metrics that are no metric: state the update keeps between ticks (each with
# why; tests/sim/test_landing_metrics.py checks every other field reaches the summary).
INTERNAL_METRICS = {
    "foot_touched": "whether each foot has touched down yet, for foot_touchdown_time",
    "feet_down": "the feet on the ground now, for the flights",
    "airborne_after_touchdown": "every foot off the ground after a touchdown now, for the flights",
    "outside_time": "how long the CoM has been outside the feet's triangle now, for the tip-over rule",
    "touchdown_foot": "each foot's position at its touchdown, for max_slip",
}


def metrics_dict(m) -> dict:
    """An lrt_tripod_metrics struct as a dict (arrays as lists)."""
    return runs.metrics_of(m, METRIC_FIELDS, INTERNAL_METRICS)


def series_of(log: np.ndarray) -> dict[str, np.ndarray]:
    """The time series by public column name, from log rows of N_COLUMNS."""
    return runs.series_of(log, COLUMNS, INTEGER_COLUMNS)


def escape_velocity(sc: LoadedTripodScenario, m: dict, release_com_height: float) -> tuple[float, float]:
    """(H, escape velocity): sqrt(2 g H), H the CoM's release height above its first-touchdown height,
    unless the verdict settings name H or the escape velocity."""
    s = sc.scenario
    return runs.escape_velocity(s.verdict, s.gravity_mps2, release_com_height - m["touchdown_com_height"],
                                bool(m["touched"]))


def _final(row: np.ndarray) -> dict:
    col = dict(COLUMNS)
    q = row[[col["attitude_w"], col["attitude_x"], col["attitude_y"], col["attitude_z"]]]
    w, x, y, z = q / np.linalg.norm(q)
    axis_up = 1.0 - 2.0 * (x * x + z * z)  # the body axis's world-y component
    return {
        "lifts": [float(row[col[f"leg{i}_foot_lift_m"]]) for i in range(LEGS)],
        "com_speed": float(np.linalg.norm(row[[col["com_vx_mps"], col["com_vy_mps"], col["com_vz_mps"]]])),
        "rate": float(np.linalg.norm(row[[col["rate_x_radps"], col["rate_y_radps"], col["rate_z_radps"]]])),
        "tilt_deg": math.degrees(float(row[col["tilt_rad"]])),
        "tilt_from_vertical_deg": math.degrees(math.acos(max(-1.0, min(1.0, axis_up)))),
        "attitude": [float(v) for v in q],
        "body_height": float(row[col["body_y_m"]]),
        "com_height": float(row[col["com_y_m"]]),
        "lifecycle": int(row[col["lifecycle"]]),
    }


def verdict(sc: LoadedTripodScenario, m: dict, final_row: np.ndarray, release_com_height: float,
            diverged: bool = False) -> str:
    """One of VERDICTS, the first that applies (the module docstring states each)."""
    v = sc.scenario.verdict
    if diverged:
        return "diverged"
    if not m["touched"]:
        return "no_touchdown"
    if m["flights"] > 0 and m["max_airborne_com_velocity"] > escape_velocity(sc, m, release_com_height)[1]:
        return "escape"
    if m["tip_over_rule"]:
        return "tip_over"
    end = _final(final_row)
    if (math.isnan(m["body_strike_time"]) and m["max_com_rise"] <= v.max_com_rise_m and max(m["max_foot_lift"]) <= v.max_foot_lift_m
            and all(lift < 0.0 for lift in end["lifts"]) and end["com_speed"] < v.settle_speed_mps
            and end["rate"] < v.settle_rate_radps):
        return "soft"
    return "bounce"


def not_soft_because(sc: LoadedTripodScenario, m: dict, final_row: np.ndarray) -> list[str]:
    """Which of the soft verdict's conditions failed, each with its value and bound (empty: all held)."""
    v, end, out = sc.scenario.verdict, _final(final_row), []
    if not math.isnan(m["body_strike_time"]):
        out.append(f"the body struck the ground at {m['body_strike_time']:.3f} s (up to {m['peak_body_force']:.0f} N)")
    if m["max_com_rise"] > v.max_com_rise_m:
        out.append(f"the CoM rose {m['max_com_rise'] * 1e3:.1f} mm above its touchdown height "
                   f"(max_com_rise_m {v.max_com_rise_m:g} m)")
    for i, lift in enumerate(m["max_foot_lift"]):
        if lift > v.max_foot_lift_m:
            out.append(f"foot {i} lifted {lift * 1e3:.1f} mm after its touchdown (max_foot_lift_m {v.max_foot_lift_m:g} m)")
    up = [i for i, lift in enumerate(end["lifts"]) if not lift < 0.0]
    if up:
        out.append(f"at the end foot {', '.join(map(str, up))} {'is' if len(up) == 1 else 'are'} off the ground")
    if not end["com_speed"] < v.settle_speed_mps:
        out.append(f"at the end |v_CoM| = {end['com_speed']:.3g} m/s (settle_speed_mps {v.settle_speed_mps:g})"
                   + (f": still sliding, foot slip up to {max(m['max_slip']):.2f} m" if not up else ""))
    if not end["rate"] < v.settle_rate_radps:
        out.append(f"at the end |omega| = {end['rate']:.3g} rad/s (settle_rate_radps {v.settle_rate_radps:g})")
    return out


def _nan(v: float) -> float:
    return v if math.isfinite(v) else math.nan


def summarize(sc: LoadedTripodScenario, m: dict, final_row: np.ndarray, policy: str, release_body_height: float,
              release_com_height: float, diverged_at_s: float | None = None) -> dict:
    """The summary of a tripod landing (summary.json's keys)."""
    s, i = sc.scenario, sc.scenario.initial
    h0 = release_com_height
    fall_height, v_escape = escape_velocity(sc, m, h0)
    end = _final(final_row)
    t_end = float(final_row[0])
    settled = bool(m["touched"]) and m["last_unsettled_time"] < t_end
    fault_leg = m["first_fault_leg"]
    return {
        "scenario": sc.name,
        "kind": "tripod",
        "gains": s.gains,
        "contact_law": s.contact_law,
        "leg_fault_policy": policy,
        "controller_body_mass_kg": sc.lander.leg.body_mass_kg,       # each leg's model: m_b
        "true_body_mass_per_leg_kg": sc.tripod.body.mass_kg / 3.0,   # m_l / 3: equal unless a mismatch is meant
        "release_body_height_m": release_body_height,
        "release_com_height_m": h0,
        "release_velocity_mps": list(sc.release_velocity()),
        "release_tilt_deg": i.tilt_deg,
        "release_tilt_toward": i.tilt_toward,
        "slope_deg": s.slope_deg,
        "slope_azimuth_deg": s.slope_azimuth_deg,
        "touchdown_time_s": m["touchdown_time"],
        "first_leg_down": m["first_leg"],
        "foot_touchdown_time_s": m["foot_touchdown_time"],
        "descent_velocity_mps": m["touchdown_com_velocity"],
        "touchdown_com_height_m": m["touchdown_com_height"],
        "max_com_rise_m": m["max_com_rise"],
        "max_foot_lift_m": [_nan(v) for v in m["max_foot_lift"]],
        "liftoffs": m["liftoffs"],
        "flights": m["flights"],
        "max_airborne_com_velocity_mps": m["max_airborne_com_velocity"] if m["flights"] else math.nan,
        "max_airborne_com_velocity_time_s": m["max_airborne_com_velocity_time"],
        "fall_height_m": fall_height,
        "escape_velocity_mps": v_escape,
        "max_tilt_deg": math.degrees(m["max_tilt"]),
        "max_tilt_time_s": m["max_tilt_time"],
        "max_outside_triangle_s": m["max_outside_time"],
        "tip_over_rule": TIP_OVER_RULES[m["tip_over_rule"]],
        "tip_over_time_s": m["tip_over_time"],
        "max_slip_m": m["max_slip"],
        "peak_tau_hip_nm": m["peak_torque"][0::2],
        "peak_tau_knee_nm": m["peak_torque"][1::2],
        "peak_tau_hip_time_s": m["peak_torque_time"][0::2],
        "peak_tau_knee_time_s": m["peak_torque_time"][1::2],
        "peak_normal_force_n": m["peak_f_imp"],
        "peak_normal_force_time_s": m["peak_f_imp_time"],
        "min_normal_force_n": m["min_f_imp"],
        "settle_time_s": m["last_unsettled_time"] + PERIOD_S - m["touchdown_time"] if settled else math.nan,
        "final_feet_down": [lift < 0.0 for lift in end["lifts"]],
        "final_com_speed_mps": end["com_speed"],
        "final_rate_radps": end["rate"],
        "final_tilt_deg": end["tilt_deg"],
        "final_tilt_from_vertical_deg": end["tilt_from_vertical_deg"],
        "final_attitude": end["attitude"],
        "final_body_height_m": end["body_height"],
        "final_com_height_m": end["com_height"],
        "final_lifecycle": Lifecycle(end["lifecycle"]).name,
        "body_strike_time_s": m["body_strike_time"],
        "peak_body_ground_force_n": m["peak_body_force"],
        "saturated_ticks": m["saturated_ticks"],
        "activation_time_s": m["activation_time"],
        "degraded_time_s": m["degraded_time"],
        "first_fault_time_s": m["first_fault_time"],
        "first_fault_leg": None if fault_leg < 0 else fault_leg,
        "first_fault": Fault(m["first_fault"]).name,
        "status_union": m["status_union"],
        "duration_s": round(round(s.duration_s / PERIOD_S) * PERIOD_S, 9),  # what was flown: whole ticks
        "diverged_at_s": math.nan if diverged_at_s is None else diverged_at_s,
        "verdict": verdict(sc, m, final_row, h0, diverged_at_s is not None),
        "not_soft_because": not_soft_because(sc, m, final_row) if m["touched"] else ["no foot touched down"],
    }


def simulate_tripod(sc: LoadedTripodScenario, *, policy: str | None = None, progress: bool = False,
                    chunk_ticks: int = 1000) -> Landing:
    """Run a tripod scenario in lockstep, far faster than real time."""
    from firmware_sim.leg.simulate import fly_logged

    log = allocate_series(sc.path, sc.scenario.duration_s, N_COLUMNS)
    run = TripodRun(sc, policy=policy)
    ticks = fly_logged(run, log, sc.name, progress, chunk_ticks)
    return Landing(sc, series_of(log[:ticks]), run.summary())
