"""The Section 4 parameter search: admissible impedance gains against descent velocity.

A sweep (configs/sweeps/*.yaml) names a base scenario (lander, gains, ground, gravity,
contact law, pose), the impedance parameters to explore (any gain of the schema: fixed, or a
range sampled on a grid, at random or by Latin hypercube; a gain not named keeps the base
scenario's value), the descent velocities, and the admissibility criteria.

Each landing is released just above contact with the velocity that reaches the descent
velocity at touchdown (the paper's Gazebo drop) and runs in the same C loop as ``lander-rt
simulate``, without a log and with early verdicts, each exact: at a liftoff the whole
system's CoM is ballistic, so escape follows from its velocity then; in a flight below
escape a bounce is certain once the foot lift or body rise passes its threshold; a landing
settled for a hold time ends. Landings run in chunks on all cores (or on a Dask cluster),
are appended to a table as they finish, and an interrupted sweep resumes where it stopped.
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import pathlib
from dataclasses import dataclass
from typing import Annotated, Callable, Literal

import numpy as np
from pydantic import AfterValidator, Field, model_validator

from firmware_sim.studies import budget

from firmware_sim.studies import engine
from firmware_sim.studies.landing_table import GAIN_KEYS, RESULT_COLUMNS
from firmware_sim.leg.scenario import LoadedScenario, load_named, load_scenario, names_top_level_key
from firmware_sim.leg.simulate import EarlyVerdict, LockstepRun
from lander_rt import config
from lander_rt.errors import CommandError
from lander_rt.config import Schema, quantity
from lander_rt.loop import PERIOD_S



class ParameterRange(Schema):
    """A swept impedance parameter: min..max, on a linear or log scale; num points for a grid."""

    min: float = quantity("-", "lowest value", ge=0.0, le=1e9)
    max: float = quantity("-", "highest value", ge=0.0, le=1e9)
    num: int = quantity("1", "grid points (grid mode)", default=5, ge=1, le=10_000)
    scale: Literal["linear", "log"] = Field("log", description="spacing of grid points and samples")

    @model_validator(mode="after")
    def _ordered(self) -> "ParameterRange":
        if not self.min <= self.max:
            raise ValueError(f"min = {self.min} must not exceed max = {self.max}")
        if self.scale == "log" and self.min <= 0.0:
            raise ValueError(f"a log scale needs min > 0, got {self.min}")
        if self.min == self.max and self.num > 1:
            raise ValueError(f"min = max = {self.min} with num = {self.num}: {self.num} identical points; give num: 1 "
                             f"(or the value alone)")
        return self


DESCENT_BOUNDS = {"ge": -20.0, "le": -1e-3}  # a descent velocity at touchdown, m/s (negative: down)


class VelocityRange(Schema):
    start_mps: float = quantity("m/s", "first descent velocity (negative: down)", **DESCENT_BOUNDS)
    stop_mps: float = quantity("m/s", "last descent velocity, inclusive", **DESCENT_BOUNDS)
    step_mps: float = quantity("m/s", "spacing (it divides stop - start: stop is flown)", gt=0.0, le=20.0)

    @model_validator(mode="after")
    def _stop_is_flown(self) -> "VelocityRange":
        span = abs(self.stop_mps - self.start_mps)
        steps = span / self.step_mps
        if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
            last = self.start_mps + math.copysign(math.floor(steps + 1e-6) * self.step_mps,
                                                  self.stop_mps - self.start_mps)
            raise ValueError(f"step_mps = {self.step_mps:g} does not divide the {span:g} m/s from start_mps = "
                             f"{self.start_mps:g} to stop_mps = {self.stop_mps:g}, so the last velocity flown would "
                             f"be {last:.6g}, not stop_mps (inclusive); give a step that divides it or stop_mps = "
                             f"{last:.6g}")
        return self


def _form(mapping_form: str, other_form: str):
    """``either``'s chooser: a mapping takes the range form, anything else the other."""
    return lambda v: mapping_form if isinstance(v, (dict, Schema)) else other_form


GainValue = config.either(_form("range", "value"), value=float, range=ParameterRange)
DescentVelocity = Annotated[float, Field(strict=True, allow_inf_nan=False, **DESCENT_BOUNDS)]
DescentVelocities = config.either(_form("range", "list"), range=VelocityRange,
                                  list=Annotated[list[DescentVelocity], Field(min_length=1, max_length=100_000),
                                                 AfterValidator(lambda v: config.distinct(v, "velocity"))])


class Criteria(Schema):
    """Admissible: a soft verdict, torques and settle time within these."""

    max_tau_hip_nm: float = quantity("N m", "peak |tau_1| allowed", default=1e4, gt=0.0, le=1e7)
    max_tau_knee_nm: float = quantity("N m", "peak |tau_2| allowed", default=1e4, gt=0.0, le=1e7)
    max_body_rise_m: float = quantity("m", "largest body rise above its touchdown height", default=0.05, gt=0.0, le=100)
    max_foot_lift_m: float = quantity("m", "largest foot lift after touchdown", default=0.05, gt=0.0, le=100)
    max_settle_time_s: float = quantity("s", "settled within this after touchdown", default=40.0, gt=0.0, le=1e5)


class SweepConfig(Schema):
    """configs/sweeps/*.yaml. Paths are relative to the sweep file."""

    description: str = Field("", description="what the sweep is for")
    scenario: str = Field(..., description="the base scenario (lander, ground, gravity, contact law, pose)")
    mode: Literal["grid", "random", "latin_hypercube"] = Field("grid", description="how gains are chosen")
    samples: int = quantity("1", "gain sets drawn (random, latin_hypercube)", default=100, ge=1, le=10**7)
    seed: int = quantity("1", "random seed of the sampling", default=0, ge=0, le=2**32 - 1)
    gains: dict[str, GainValue] = Field(
        default_factory=dict, description=f"any of {', '.join(GAIN_KEYS)}: a value or a range "
        "(a gain not named keeps the base scenario's value)")
    descent_velocities: DescentVelocities = Field(..., description="velocities at touchdown: a list, or a range "
                                                  "{start_mps, stop_mps, step_mps}; each in [-20, -0.001] m/s (down)")
    release_gap_m: float = quantity("m", "released this far above contact", default=0.01, gt=0.0, le=100.0)
    fall_height_m: float = quantity("m", "H of the escape velocity sqrt(2 g H): the fall the release stands for",
                                    default=10.0, gt=0.0, le=1e7)
    after_touchdown_s: float = quantity("s", "simulated time after touchdown, at most", default=20.0, gt=0.0, le=1e5)
    settle_hold_s: float = quantity("s", "early verdict: settled this long ends a landing", default=2.0, gt=0.0, le=1e4)
    early_verdict: bool = Field(True, description="stop each landing once its verdict is known")
    criteria: Criteria = Field(default_factory=Criteria, description="admissibility")

    @model_validator(mode="after")
    def _known_gains(self) -> "SweepConfig":
        config.require_known_keys(self.gains, GAIN_KEYS, "gains")
        return self


def range_values(start: float, stop: float, step: float) -> list[float]:
    """start, start +- step, ... up to stop inclusive (step > 0, toward stop), rounded to 1e-12."""
    n = budget.range_count(start, stop, step)
    sign = -1.0 if stop < start else 1.0
    return [round(start + sign * i * step, 12) for i in range(n)]


@dataclass(frozen=True)
class Sweep:
    path: pathlib.Path
    config: SweepConfig
    base: LoadedScenario

    def counts(self) -> tuple[int, int]:
        """(gain sets, velocities) the sweep makes, counted from the file's numbers (nothing made)."""
        c, v = self.config, self.config.descent_velocities
        velocities = len(v) if isinstance(v, list) else budget.range_count(v.start_mps, v.stop_mps, v.step_mps)
        ranges = [r for r in c.gains.values() if isinstance(r, ParameterRange)]
        if not ranges:
            return 1, velocities
        return (math.prod(r.num for r in ranges) if c.mode == "grid" else c.samples), velocities

    def velocities(self) -> list[float]:
        v = self.config.descent_velocities
        if isinstance(v, list):
            return [float(x) for x in v]
        return range_values(v.start_mps, v.stop_mps, v.step_mps)

    def gain_sets(self) -> list[dict[str, float]]:
        """Every gain set of the sweep: each a value for every key of GAIN_KEYS."""
        c = self.config
        fixed = {**self.base.gains.model_dump(),
                 **{k: float(v) for k, v in c.gains.items() if not isinstance(v, ParameterRange)}}
        ranges = {k: v for k, v in c.gains.items() if isinstance(v, ParameterRange)}
        if not ranges:
            return [dict(fixed)]
        names = [k for k in GAIN_KEYS if k in ranges]
        if c.mode == "grid":
            axes = [_axis(ranges[k]) for k in names]
            return [{**fixed, **dict(zip(names, combo))} for combo in itertools.product(*axes)]
        rng = np.random.default_rng(c.seed)
        if c.mode == "random":
            u = rng.random((c.samples, len(names)))
        else:  # Latin hypercube: one sample per stratum in each dimension
            u = (np.argsort(rng.random((len(names), c.samples)), axis=1).T + rng.random((c.samples, len(names))))
            u /= c.samples
        return [{**fixed, **{k: _from_unit(ranges[k], u[i, j]) for j, k in enumerate(names)}}
                for i in range(c.samples)]

    def points(self) -> list[tuple[int, float, dict[str, float]]]:
        """(index, descent velocity, gains) of every landing, in a fixed order."""
        out = []
        for gi, (gains, v) in enumerate(itertools.product(self.gain_sets(), self.velocities())):
            out.append((gi, v, gains))
        return out


def _axis(r: ParameterRange) -> list[float]:
    if r.num == 1:
        return [r.min]
    if r.scale == "log":
        return [float(x) for x in np.geomspace(r.min, r.max, r.num)]
    return [float(x) for x in np.linspace(r.min, r.max, r.num)]


def _from_unit(r: ParameterRange, u: float) -> float:
    if r.scale == "log":
        return float(math.exp(math.log(r.min) + u * (math.log(r.max) - math.log(r.min))))
    return float(r.min + u * (r.max - r.min))


def load_sweep(path: str | pathlib.Path) -> Sweep:
    """A sweep file and its base scenario, validated: every gain the sweep can reach (each
    fixed value, each range's ends) within the schema's bounds (ConfigError naming the key)."""
    path = pathlib.Path(path)
    if names_top_level_key(path, "tripod_scenario"):  # an envelope's mark (firmware_sim/studies/envelope.py)
        raise config.ConfigError(str(path), ["a tripod envelope (it names tripod_scenario:), not a gain sweep: "
                                             "`lander-rt sweep` flies it, `lander-rt check envelope` checks it"])
    cfg = config.load(SweepConfig, path)
    base = load_named(path, "scenario", cfg.scenario, load_scenario)
    for end in ("min", "max"):
        reached = {k: getattr(v, end) if isinstance(v, ParameterRange) else v for k, v in cfg.gains.items()}
        config.parse(config.GainsConfig, {**base.gains.model_dump(), **reached}, f"{path} (gains, each range at its {end})")
    sweep = Sweep(path, cfg, base)
    gain_sets, velocities = sweep.counts()
    budget.check_landings(path, f"{gain_sets:,} gain sets x {velocities:,} velocities", gain_sets * velocities,
                          "num (grid), samples (random, latin_hypercube), or the velocities (a list, or a larger "
                          "step_mps)")
    g, gap = base.scenario.gravity_mps2, cfg.release_gap_m
    slowest, floor = min(abs(v) for v in sweep.velocities()), math.sqrt(2.0 * g * gap)
    if slowest <= floor:
        raise config.ConfigError(str(path), [
            f"descent_velocities: {-slowest:g} m/s cannot be the touchdown velocity of a release {gap:g} m above "
            f"contact (release_gap_m) under the base scenario's gravity_mps2 {g:g}: a fall from rest there already "
            f"reaches {floor:.4g} m/s; lower release_gap_m or drop the slower velocities"])
    return sweep


# ---------------------------------------------------------------------- one landing
def release_velocity(v_td: float, g: float, gap: float, source: str) -> tuple[float, float]:
    """The release velocity (m/s) that reaches v_td after falling gap metres under g, and the fall's
    time (s); ConfigError if no release reaches it. Every study releases its landings so."""
    v2 = v_td * v_td - 2.0 * g * gap
    if v2 <= 0.0:
        raise config.ConfigError(source, [f"descent_velocity_mps {v_td:g} m/s cannot be reached from "
                                          f"{gap:g} m above contact under gravity {g:g} m/s^2"])
    v_release = -math.sqrt(v2)
    return v_release, (abs(v_td) - abs(v_release)) / g if g > 0 else gap / abs(v_td)


def landing_scenario(sweep: Sweep, v_td: float, gains: dict[str, float]) -> LoadedScenario:
    """The base scenario released release_gap_m above contact so as to touch down at v_td, with the
    sweep's criteria as its verdict thresholds."""
    c, base = sweep.config, sweep.base
    v_release, t_gap = release_velocity(v_td, base.scenario.gravity_mps2, c.release_gap_m, str(sweep.path))
    duration = math.ceil((t_gap + c.after_touchdown_s) / PERIOD_S) * PERIOD_S
    return base.with_overrides(
        gains=config.GainsConfig(**gains),
        initial={"body_height_m": base.hang_m() + c.release_gap_m, "descent_velocity_mps": v_release},
        duration_s=duration,
        verdict={"fall_height_m": c.fall_height_m, "max_foot_lift_m": c.criteria.max_foot_lift_m,
                 "max_body_rise_m": c.criteria.max_body_rise_m},
    )


def admissible(summary: dict, criteria: Criteria) -> bool:
    settle = summary["settle_time_s"]
    return (summary["verdict"] == "soft" and summary["peak_tau_hip_nm"] <= criteria.max_tau_hip_nm
            and summary["peak_tau_knee_nm"] <= criteria.max_tau_knee_nm
            and summary["max_body_rebound_m"] <= criteria.max_body_rise_m
            and summary["max_foot_lift_m"] <= criteria.max_foot_lift_m
            and settle == settle and settle <= criteria.max_settle_time_s)


def run_landing(sweep: Sweep, index: int, v_td: float, gains: dict[str, float],
                early_verdict: bool | None = None) -> dict:
    """One landing of the sweep, in the C loop, without a log: its table row."""
    c = sweep.config
    sc = landing_scenario(sweep, v_td, gains)
    early = c.early_verdict if early_verdict is None else early_verdict
    run = LockstepRun(sc, EarlyVerdict(c.fall_height_m, c.criteria.max_foot_lift_m, c.criteria.max_body_rise_m,
                                       c.settle_hold_s) if early else None)
    run.run(run.n_ticks)
    summary = run.summary()
    return {
        "index": index, "descent_velocity_mps": v_td, **gains,
        "verdict": summary["verdict"], "admissible": admissible(summary, c.criteria),
        "touchdown_time_s": summary["touchdown_time_s"], "touchdown_velocity_mps": summary["descent_velocity_mps"],
        "max_body_rebound_m": summary["max_body_rebound_m"], "max_foot_lift_m": summary["max_foot_lift_m"],
        "peak_tau_hip_nm": summary["peak_tau_hip_nm"], "peak_tau_knee_nm": summary["peak_tau_knee_nm"],
        "settle_time_s": summary["settle_time_s"],
        "max_airborne_com_velocity_mps": summary["max_airborne_com_velocity_mps"],
        "escape_velocity_mps": summary["escape_velocity_mps"], "predicted_rise_m": run.predicted_rise_m,
        "stop": run.stop, "simulated_s": run.ticks * PERIOD_S,
    }


# Bump when the loop (firmware_sim/csrc/lrt_sim.c, the core's law) or a metric changes what a
# landing gives: the keys change with it, so no folder's record is reused across the change.
ENGINE_VERSION = 2  # 2: the fast engine (lrt_plant.h LRT_ENGINE_FAST)


def landing_key(sweep: Sweep, v_td: float, gains: dict[str, float]) -> str:
    """A content hash of everything that decides a landing's row but the judging criteria: the whole
    resolved landing (true lander, controller, gains, supervisor, sensors, ground, contact law,
    step, release, thresholds of its verdict), the thresholds that end it early, and the engine's
    version. The criteria that only judge stored metrics (peak torques, settle time) are re-applied
    to a reused row instead (docs/sweeps.md)."""
    sc = landing_scenario(sweep, v_td, gains)
    c = sweep.config
    resolved = {
        "scenario": sc.scenario.model_dump(exclude={"description", "lander", "gains", "ground"}),
        "true_leg": sc.true_leg().model_dump(), "lander": sc.lander.model_dump(), "gains": sc.gains.model_dump(),
        "ground": sc.ground.model_dump(), "velocity": v_td,
        "early": [c.fall_height_m, c.criteria.max_foot_lift_m, c.criteria.max_body_rise_m, c.settle_hold_s]
        if c.early_verdict else None,
        "engine": [ENGINE_VERSION, engine.package_version()],
    }
    text = json.dumps(resolved, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


@functools.lru_cache(maxsize=8)
def _cached_sweep(path: str) -> Sweep:
    return load_sweep(path)


def run_chunk(path: str, points: list[tuple[int, float, dict[str, float]]]) -> list[dict]:
    """A worker's unit: landings of one sweep file (loaded once per worker process)."""
    sweep = _cached_sweep(path)
    return [run_landing(sweep, i, v, g) for i, v, g in points]


# ---------------------------------------------------------------------- running, resuming
def run_sweep(sweep: Sweep, outdir: pathlib.Path, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, chunk_size: int | None = None, report: engine.StudyProgress | None = None,
              finish: Callable[[list[dict]], object] | None = None) -> list[dict]:
    """Fly every landing of the sweep not yet in outdir's record (landing_table.LandingRecord) under
    the same key, append each as it finishes, then write landings.csv: the sweep's points in order,
    judged by its criteria, and call ``finish(rows)`` (the summary, the figures) while the folder is
    still locked, so that no other sweep's table meets this one's summary. An interruption
    (KeyboardInterrupt, SIGTERM) stops the workers and keeps every landing recorded; rerunning resumes."""
    points = sweep.points()
    keys = [landing_key(sweep, v, g) for _, v, g in points]

    def table(known: dict[str, dict]) -> list[dict]:
        return [{**known[k], "index": i, "descent_velocity_mps": v, **g,
                 "admissible": admissible(known[k], sweep.config.criteria)} for (i, v, g), k in zip(points, keys)]

    return engine.fly(outdir, str(sweep.path), points, keys, RESULT_COLUMNS, table, run_chunk, workers=workers,
                      scheduler=scheduler,
               progress=progress, chunk_size=chunk_size, report=report, finish=finish)


# ---------------------------------------------------------------------- queries
def sweep_summary(sweep: Sweep, rows: list[dict], wall_s: float) -> dict:
    """A sweep's summary.json: landings, verdicts, admissible count and velocities, criteria."""
    verdicts: dict[str, int] = {}
    for r in rows:
        verdicts[r["verdict"]] = verdicts.get(r["verdict"], 0) + 1
    return {
        "sweep": str(sweep.path), "landings": len(rows), "admissible": sum(r["admissible"] for r in rows),
        "verdicts": verdicts, "criteria": sweep.config.criteria.model_dump(), "wall_s": wall_s,
        "admissible_velocities": velocity_set_text(soft_velocities(rows), sweep.velocities()),
    }


def soft_velocities(rows: list[dict]) -> list[float]:
    return sorted({r["descent_velocity_mps"] for r in rows if r["admissible"]})


def velocity_set_text(velocities: list[float], all_velocities: list[float]) -> str:
    """Admissible velocities as a union of intervals on the swept grid, e.g. [-1.25, -0.55] U {-0.40}."""
    grid = sorted(all_velocities)
    ok = set(velocities)
    runs, current = [], []
    for v in grid:
        if v in ok:
            current.append(v)
        elif current:
            runs.append(current)
            current = []
    if current:
        runs.append(current)
    parts = [f"[{r[0]:.2f}, {r[-1]:.2f}]" if len(r) > 1 else f"{{{r[0]:.2f}}}" for r in runs]
    return " U ".join(parts) if parts else "(none)"


def check_query_table(rows: list[dict], lo: float, hi: float, path) -> list[float]:
    """The swept velocities in [lo, hi] m/s of a gain sweep's table, if the question can be answered from
    it (CommandError, one line, if not): the interval inside the table's velocities and holding one,
    each landing (gain set, velocity) once, and each row's admissible consistent with its verdict."""
    seen: dict[tuple, int] = {}
    for r in rows:
        key = (*(r[k] for k in GAIN_KEYS), r["descent_velocity_mps"])
        if key in seen:
            raise CommandError(f"{path}: rows {seen[key]} and {r['index']} are the same landing (gains and "
                               f"velocity): not a table a sweep wrote")
        seen[key] = r["index"]
        if r["admissible"] and r["verdict"] != "soft":
            raise CommandError(f"{path}: row {r['index']} is admissible with verdict {r['verdict']!r}: not a table "
                               f"a sweep wrote (only a soft landing can be admissible)")
    velocities = sorted({r["descent_velocity_mps"] for r in rows})
    if not velocities:
        raise CommandError(f"{path}: holds no landing")
    if lo < velocities[0] - 1e-9 or hi > velocities[-1] + 1e-9:
        raise CommandError(f"[{lo:g}, {hi:g}] m/s reaches beyond the velocities the table swept "
                           f"([{velocities[0]:g}, {velocities[-1]:g}] m/s): a gain set is known only where it was "
                           f"flown; give --v-min and --v-max inside them")
    inside = [v for v in velocities if lo - 1e-9 <= v <= hi + 1e-9]
    if not inside:
        raise CommandError(f"[{lo:g}, {hi:g}] m/s holds none of the table's swept velocities "
                           f"({', '.join(f'{v:g}' for v in velocities[:8])}{' ...' if len(velocities) > 8 else ''})")
    return inside


def robust_gains(rows: list[dict], v_min: float, v_max: float, tau_hip_max: float | None = None,
                 tau_knee_max: float | None = None) -> list[dict]:
    """Gain sets admissible at every swept velocity in [v_min, v_max] (optionally under tighter torque
    limits), with their worst-case torques, best first (lowest worst knee torque)."""
    lo, hi = min(v_min, v_max), max(v_min, v_max)
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if lo - 1e-9 <= r["descent_velocity_mps"] <= hi + 1e-9:
            groups.setdefault(tuple(r[k] for k in GAIN_KEYS), []).append(r)
    out = []
    for key, rs in groups.items():
        if not rs:
            continue
        ok = all(r["admissible"] for r in rs)
        if tau_hip_max is not None:
            ok = ok and all(r["peak_tau_hip_nm"] <= tau_hip_max for r in rs)
        if tau_knee_max is not None:
            ok = ok and all(r["peak_tau_knee_nm"] <= tau_knee_max for r in rs)
        if ok:
            out.append({**dict(zip(GAIN_KEYS, key)), "velocities": len(rs),
                        "worst_tau_hip_nm": max(r["peak_tau_hip_nm"] for r in rs),
                        "worst_tau_knee_nm": max(r["peak_tau_knee_nm"] for r in rs),
                        "worst_settle_time_s": max(r["settle_time_s"] for r in rs)})
    return sorted(out, key=lambda g: (g["worst_tau_knee_nm"], g["worst_tau_hip_nm"]))
