"""The tripod's landing envelope: verdicts over two release parameters (configs/sweeps/tripod_*.yaml).

An envelope file names a base tripod scenario and two axes, each one of the release's parameters
(tilt_deg, descent_velocity_mps at touchdown, sideways_velocity_mps), the ground's slope_deg, or a
direction (tilt_azimuth_deg, sideways_azimuth_deg, slope_azimuth_deg), as a list or a range. Every
point is the base scenario with those two values, flown in the tripod's C loop without a log and
with early verdicts (lrt_tripod_sim.h), on all cores or a Dask cluster, resumable and
interruptible exactly as every study is (firmware_sim/studies/engine.py ``fly``). The
table (landings.csv) holds each point's verdict and metrics; the map (envelope.png) is the
tripod's counterpart of the paper's Figure 3.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import pathlib
from dataclasses import dataclass
from typing import Literal

from pydantic import Field, model_validator

from firmware_sim.studies import budget

from firmware_sim.studies import engine
from firmware_sim.studies import sweep as gain_sweep
from firmware_sim.leg.scenario import load_named, names_top_level_key
from firmware_sim.tripod.landing import ENGINE_VERSION, TripodEarlyVerdict, TripodRun
from firmware_sim.tripod.scenario import LoadedTripodScenario, load_tripod_scenario
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.loop import PERIOD_S

AxisKey = Literal["tilt_deg", "descent_velocity_mps", "sideways_velocity_mps", "slope_deg", "tilt_azimuth_deg",
                  "sideways_azimuth_deg", "slope_azimuth_deg"]
AXIS_KEYS = AxisKey.__args__
AXIS_BOUNDS = {"tilt_deg": (0.0, 90.0), "descent_velocity_mps": (-20.0, -1e-3),
               "sideways_velocity_mps": (-100.0, 100.0), "slope_deg": (0.0, 60.0), "tilt_azimuth_deg": (0.0, 360.0),
               "sideways_azimuth_deg": (0.0, 360.0), "slope_azimuth_deg": (0.0, 360.0)}
AXIS_LABELS = {"tilt_deg": "release tilt [deg]", "descent_velocity_mps": "descent velocity at touchdown [m/s]",
               "sideways_velocity_mps": "sideways velocity [m/s]", "slope_deg": "ground slope [deg]",
               "tilt_azimuth_deg": "tilt toward azimuth [deg] (leg i at 120 i)",
               "sideways_azimuth_deg": "sideways velocity's azimuth [deg] (leg i at 120 i)",
               "slope_azimuth_deg": "downhill azimuth [deg] (leg i at 120 i)"}
COLUMNS = (
    "index", "x", "y", "verdict", "stop", "touchdown_time_s", "max_com_rise_m", "max_foot_lift_m", "max_tilt_deg",
    "final_tilt_deg", "max_outside_triangle_s", "peak_tau_hip_nm", "peak_tau_knee_nm", "settle_time_s",
    "max_airborne_com_velocity_mps", "escape_velocity_mps", "max_slip_m", "simulated_s", "landing_key",
)


class Axis(Schema):
    """One axis of the envelope: a release parameter and its values (a list, or start/stop/step)."""

    key: AxisKey = Field(..., description="tilt_deg, descent_velocity_mps (at touchdown), sideways_velocity_mps, "
                                          "slope_deg, or a direction: tilt_azimuth_deg (the tilt toward it), "
                                          "sideways_azimuth_deg, slope_azimuth_deg (azimuths as the hips')")
    values: list[float] | None = Field(None, min_length=1, max_length=10_000, description="the values (or a range)")
    start: float | None = quantity("(key's)", "first value of a range", default=None, ge=-1e5, le=1e5)
    stop: float | None = quantity("(key's)", "last value, inclusive", default=None, ge=-1e5, le=1e5)
    step: float | None = quantity("(key's)", "spacing", default=None, gt=0.0, le=1e5)

    @model_validator(mode="after")
    def _one_form(self) -> "Axis":
        ranged = (self.start, self.stop, self.step)
        if not ((self.values is None and None not in ranged) or (self.values is not None and ranged == (None,) * 3)):
            raise ValueError(f"{self.key}: give either values: [...] or all of start, stop, step (not both)")
        if self.values is not None:
            try:
                config.distinct(self.values, "value")
            except ValueError as err:
                raise ValueError(f"{self.key}: values{err}") from None
        lo, hi = AXIS_BOUNDS[self.key]
        bad = [v for v in self.grid() if not (lo <= v <= hi and math.isfinite(v))]
        if bad:
            raise ValueError(f"{self.key}: {bad[0]!r} is outside [{lo:g}, {hi:g}]")
        return self

    def grid(self) -> list[float]:
        if self.values is not None:
            return [float(v) for v in self.values]
        return gain_sweep.range_values(self.start, self.stop, self.step)

    def count(self) -> int:
        """How many values the axis has (none made)."""
        return len(self.values) if self.values is not None else budget.range_count(self.start, self.stop, self.step)


class EnvelopeConfig(Schema):
    """configs/sweeps/tripod_*.yaml. Paths are relative to the file."""

    description: str = Field("", description="what the envelope is for")
    tripod_scenario: str = Field(..., description="the base tripod scenario (configs/scenarios/tripod_*.yaml)")
    x: Axis = Field(..., description="the map's horizontal axis")
    y: Axis = Field(..., description="the map's vertical axis")
    after_touchdown_s: float = quantity("s", "simulated time after the first touchdown, at most", default=60.0,
                                        gt=0.0, le=1e5)
    settle_hold_s: float = quantity("s", "early verdict: settled this long ends a landing", default=2.0, gt=0.0,
                                    le=1e4)
    early_verdict: bool = Field(True, description="stop each landing once its verdict is certain")

    @model_validator(mode="after")
    def _two_axes(self) -> "EnvelopeConfig":
        if self.x.key == self.y.key:
            raise ValueError(f"x and y are both {self.x.key}: an envelope needs two parameters")
        return self


@dataclass(frozen=True)
class Envelope:
    path: pathlib.Path
    config: EnvelopeConfig
    base: LoadedTripodScenario

    def points(self) -> list[tuple[int, float, float]]:
        return [(i, x, y) for i, (y, x) in enumerate((y, x) for y in self.config.y.grid() for x in self.config.x.grid())]


def load_envelope(path: str | pathlib.Path) -> Envelope:
    """Read an envelope file and its base scenario; every point's scenario is checked (ConfigError)."""
    path = pathlib.Path(path)
    if not is_envelope(path) and names_top_level_key(path, "scenario"):
        raise config.ConfigError(str(path), ["a gain sweep (it names scenario:), not a tripod envelope: "
                                             "`lander-rt check sweep` checks it"])
    cfg = config.load(EnvelopeConfig, path)
    budget.check_landings(path, f"{cfg.x.count():,} x {cfg.y.count():,} points", cfg.x.count() * cfg.y.count(),
                          "the axes' values (a larger step)")
    env = Envelope(path, cfg, load_named(path, "tripod_scenario", cfg.tripod_scenario, load_tripod_scenario))
    if env.base.scenario.initial.body_height_m is not None:
        raise config.ConfigError(str(path), [
            f"tripod_scenario: {cfg.tripod_scenario!r} releases at initial.body_height_m; an envelope's points are "
            f"released at initial.first_foot_clearance_m (their descent velocity is the one at touchdown): take a "
            f"base scenario that gives first_foot_clearance_m"])
    for _, x, y in env.points():
        point_scenario(env, x, y)
    return env


def is_envelope(path: str | pathlib.Path) -> bool:
    return names_top_level_key(path, "tripod_scenario")


def point_scenario(env: Envelope, x: float, y: float) -> LoadedTripodScenario:
    """The base scenario with the point's two values; a descent velocity is the one at touchdown
    (released first_foot_clearance_m above, the release velocity is what reaches it)."""
    base = env.base
    s = base.scenario
    data = s.model_dump()
    values = {env.config.x.key: x, env.config.y.key: y}
    for key, v in values.items():
        if key in ("slope_deg", "slope_azimuth_deg"):
            data[key] = v
        elif key == "tilt_azimuth_deg":
            data["initial"]["tilt_toward"] = v
        elif key == "descent_velocity_mps":
            v2 = v * v - 2.0 * s.gravity_mps2 * s.initial.first_foot_clearance_m
            if v2 <= 0.0:
                raise config.ConfigError(str(env.path), [
                    f"{key}: {v:g} m/s cannot be reached {s.initial.first_foot_clearance_m:g} m above contact"])
            data["initial"]["descent_velocity_mps"] = -math.sqrt(v2)
        else:
            data["initial"][key] = v
    fall = s.initial.first_foot_clearance_m / max(abs(data["initial"]["descent_velocity_mps"]), 1e-6)
    data["duration_s"] = math.ceil((fall + env.config.after_touchdown_s) / PERIOD_S) * PERIOD_S
    scenario = config.parse(type(s), data, f"{env.path} (x {x:g}, y {y:g})")
    from firmware_sim.tripod.scenario import checked

    return checked(LoadedTripodScenario(base.path, scenario, base.lander, base.gains, base.ground, base.tripod,
                                        base.foot_grounds, base.schedule))


def landing_key(env: Envelope, x: float, y: float) -> str:
    """A content hash of everything that decides a point's row (docs/sweeps.md, "What a rerun reuses")."""
    sc = point_scenario(env, x, y)
    c = env.config
    resolved = {
        "scenario": sc.scenario.model_dump(exclude={"description", "lander", "gains", "ground", "tripod"}),
        "lander": sc.lander.model_dump(), "gains": sc.gains.model_dump(), "ground": sc.ground.model_dump(),
        "feet": [g.model_dump() for g in sc.foot_grounds], "tripod": sc.tripod.model_dump(),
        "schedule": None if sc.schedule is None else sc.schedule.record(),
        "point": [c.x.key, x, c.y.key, y], "early": c.settle_hold_s if c.early_verdict else None,
        "engine": [ENGINE_VERSION, engine.package_version()],
    }
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=repr).encode()).hexdigest()[:20]


def run_point(env: Envelope, index: int, x: float, y: float) -> dict:
    """One point, in the C loop, without a log: its table row."""
    c = env.config
    run = TripodRun(point_scenario(env, x, y), TripodEarlyVerdict(c.settle_hold_s) if c.early_verdict else None)
    run.run(run.n_ticks)
    s = run.summary()
    return {
        "index": index, "x": x, "y": y, "verdict": s["verdict"], "stop": run.stop,
        "touchdown_time_s": s["touchdown_time_s"], "max_com_rise_m": s["max_com_rise_m"],
        "max_foot_lift_m": max(s["max_foot_lift_m"]), "max_tilt_deg": s["max_tilt_deg"],
        "final_tilt_deg": s["final_tilt_deg"], "max_outside_triangle_s": s["max_outside_triangle_s"],
        "peak_tau_hip_nm": max(s["peak_tau_hip_nm"]), "peak_tau_knee_nm": max(s["peak_tau_knee_nm"]),
        "settle_time_s": s["settle_time_s"], "max_airborne_com_velocity_mps": s["max_airborne_com_velocity_mps"],
        "escape_velocity_mps": s["escape_velocity_mps"], "max_slip_m": max(s["max_slip_m"]),
        "simulated_s": run.ticks * PERIOD_S,
    }


@functools.lru_cache(maxsize=8)
def _cached(path: str) -> Envelope:
    return load_envelope(path)


def run_chunk(path: str, points: list[tuple[int, float, float]]) -> list[dict]:
    """A worker's unit: points of one envelope file (loaded once per worker process)."""
    env = _cached(path)
    return [run_point(env, i, x, y) for i, x, y in points]


def run_envelope(env: Envelope, outdir: pathlib.Path, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = True, report: engine.StudyProgress | None = None, finish=None) -> list[dict]:
    """Fly every point not yet in outdir's record, then write landings.csv (and ``finish(rows)``) under
    the folder's lock: resumable and interruptible as firmware_sim/studies/sweep.py ``fly`` says."""
    points = env.points()
    keys = [landing_key(env, x, y) for _, x, y in points]

    def table(known: dict[str, dict]) -> list[dict]:
        return [{**known[k], "index": i, "x": x, "y": y} for (i, x, y), k in zip(points, keys)]

    return engine.fly(outdir, str(env.path), points, keys, COLUMNS, table, run=run_chunk, workers=workers,
                          scheduler=scheduler, progress=progress, report=report, finish=finish)


def envelope_summary(env: Envelope, rows: list[dict], wall_s: float) -> dict:
    """summary.json: the verdicts, and for each x the y values that land softly."""
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["verdict"]] = counts.get(r["verdict"], 0) + 1
    soft = {}
    for x in env.config.x.grid():
        ys = [r["y"] for r in rows if r["x"] == x and r["verdict"] == "soft"]
        soft[f"{x:g}"] = ys
    return {"envelope": env.path.name, "x": env.config.x.key, "y": env.config.y.key, "landings": len(rows),
            "verdicts": counts, "soft_y_by_x": soft, "wall_s": wall_s,
            "simulated_s": sum(r["simulated_s"] for r in rows)}
