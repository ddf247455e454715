"""The tripod's robustness: P(soft) of gain sets over three legs, under what the mission does not know.

A tripod robustness file (configs/robustness/tripod_*.yaml) is a single leg's (firmware_sim/studies/robustness.py)
with a base ``tripod_scenario:`` instead of ``scenario:``: the same distributions, draws, common random
numbers, Wilson intervals, McNemar's tests, worst cases, table, figure and resumable engine, over the
tripod's own unknowns. What each draw sets:

- the descent velocity at touchdown (released ``first_foot_clearance_m`` above, as the envelope's
  points), gravity, the release tilt, the sideways velocity, the ground's slope;
- the ground (k_i, b_i, k_fr, b_fr, mu) under every foot that lies on the scenario's ground (a foot
  given another ground file keeps it);
- every leg's sensors (resolution, bias, noise, delay; leg i's noise seed is the draw's + i), the
  actuators' torque limits (every leg's: the lander file's, drawn) and, for a gain schedule, the
  navigation estimate's error (one lander-wide selection, docs/schedule.md, "Three legs").

The verdicts are the tripod's (firmware_sim/tripod/landing.py): soft, bounce, escape, tip-over,
diverged; escape at sqrt(2 g H) with ``fall_height_m``; soft within the settle window, which scales
with gravity as a single leg's does. A study flies as many landings as it asks for, within the one
size budget every study has (firmware_sim/studies/budget.py); before the rest fly it says what they
will cost, from its first landing's time (firmware_sim/studies/engine.py). A settle window is at
most TRIPOD_MAX_WINDOW_S (docs/robustness.md, "Three legs").
A candidate is a gains file (every leg's) or a gain schedule.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import pathlib
from dataclasses import dataclass

from pydantic import Field, create_model

from firmware_sim.studies import engine
from firmware_sim.studies import robustness as rb
from firmware_sim.studies import sweep as gain_sweep
from firmware_sim import verdicts as verdict_registry
from firmware_sim.studies.landing_table import GAIN_KEYS
from firmware_sim.leg.scenario import load_named, names_top_level_key
from firmware_sim.tripod.landing import ENGINE_VERSION, TripodEarlyVerdict, TripodRun
from firmware_sim.tripod.scenario import (LoadedTripodScenario, azimuth_of, checked, is_tripod_scenario,
                                          load_tripod_scenario)
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.loop import PERIOD_S
from lander_rt.schedule import LoadedSchedule

TRIPOD_MAX_WINDOW_S = 60.0   # the settle window's longest (s)

# The single leg's quantities that a tripod draws the same way (not the mass and inertia mismatch: the
# tripod's true body is its tripod file's, its legs the lander file's), then the tripod's own.
SHARED = tuple(k for k in rb.PARAMETERS if k not in ("body_mass_scale", "segment_mass_scale", "inertia_scale"))
TripodUncertainty = create_model(
    "TripodUncertainty", __base__=Schema,
    **{k: (rb.Uncertainty.model_fields[k].annotation, rb.Uncertainty.model_fields[k]) for k in SHARED},
    tilt_deg=(rb.Distribution | None, rb._uncertain("deg", "the body axis's tilt from the vertical at release "
                                                    "(toward the base scenario's tilt_toward)")),
    sideways_velocity_mps=(rb.Distribution | None, rb._uncertain("m/s", "horizontal velocity at release, toward "
                                                                 "sideways_azimuth_deg")),
    slope_deg=(rb.Distribution | None, rb._uncertain("deg", "the ground's slope, descending toward its azimuth")),
    tilt_azimuth_deg=(rb.Distribution | None, rb._uncertain("deg", "the tilt's direction, an azimuth as the hips' "
                                                            "(absent: the base scenario's tilt_toward)")),
    sideways_azimuth_deg=(rb.Distribution | None, rb._uncertain("deg", "the horizontal velocity's direction, an "
                                                                "azimuth as the hips'")),
    slope_azimuth_deg=(rb.Distribution | None, rb._uncertain("deg", "the direction the ground descends toward, an "
                                                             "azimuth as the hips'")),
)
TripodUncertainty.__doc__ = ("What the mission does not know of a tripod's landing: each quantity a Distribution, "
                             "or absent (the base scenario's value).")
PARAMETERS = tuple(TripodUncertainty.model_fields)
RELEASE_KEYS = ("tilt_deg", "sideways_velocity_mps", "sideways_azimuth_deg")
DIRECTION_KEYS = ("tilt_azimuth_deg", "sideways_azimuth_deg", "slope_azimuth_deg")  # drawn from their own stream


class TripodSettleWindow(rb.SettleWindow):
    """A single leg's settle window (rb.SettleWindow), its longest capped for a tripod study."""

    max_s: float = quantity("s", "longest window (a tripod study's cap)", default=TRIPOD_MAX_WINDOW_S, gt=0.0,
                            le=TRIPOD_MAX_WINDOW_S)


class TripodRobustnessConfig(rb.StudySettings):
    """configs/robustness/tripod_*.yaml. Paths are relative to the robustness file."""

    tripod_scenario: str = Field(..., description="the base tripod scenario (lander, ground, tripod, release, "
                                 "sensors); it must release at initial.first_foot_clearance_m")
    candidates: dict[str, str] = Field(..., min_length=1, max_length=64,
                                       description="gain sets to compare: name -> gains file (every leg's), or a "
                                       "gain schedule file (configs/schedules/: one lander-wide selection)")
    samples: int = quantity("1", "Monte Carlo draws; every candidate flies the same ones", default=200, ge=1, le=10**6)
    uncertainty: TripodUncertainty = Field(default_factory=TripodUncertainty, description="the distributions")
    settle_window: TripodSettleWindow = Field(default_factory=lambda: TripodSettleWindow(),
                                              description="time to come to rest after touchdown (at most "
                                              f"{TRIPOD_MAX_WINDOW_S:g} s)")


@dataclass(frozen=True)
class TripodStudy(rb.Study):
    """A tripod's study: the single leg's draws and statistics over the tripod's unknowns and verdicts."""

    base: LoadedTripodScenario
    kind = "tripod"
    late_parameters = DIRECTION_KEYS
    verdicts = verdict_registry.table_order("tripod")
    rise_key = "max_com_rise_m"

    def nominal(self) -> dict[str, float]:
        return nominal_values(self.base)

    def release_gap(self) -> float:
        return self.base.scenario.initial.first_foot_clearance_m


def nominal_values(base: LoadedTripodScenario) -> dict[str, float]:
    """The base scenario's value of every uncertain quantity."""
    s, g, lim, i = base.scenario, base.ground, base.lander.torque_limits, base.scenario.initial
    v2 = i.descent_velocity_mps ** 2 + 2.0 * s.gravity_mps2 * i.first_foot_clearance_m
    return {
        "descent_velocity_mps": -math.sqrt(v2), "gravity_mps2": s.gravity_mps2,
        "ground_stiffness_npm": g.contact.stiffness_npm, "ground_damping_nspm": g.contact.damping_nspm,
        "friction_stiffness_npm": g.friction.stiffness_npm, "friction_damping_nspm": g.friction.damping_nspm,
        "friction_coefficient": g.friction.coefficient,
        **{k: getattr(s.sensors, k) for k in rb.SENSOR_KEYS}, "delay_ticks": float(s.sensors.delay_ticks),
        "hip_torque_limit_nm": lim.hip_nm, "knee_torque_limit_nm": lim.knee_nm, "navigation_error_fraction": 0.0,
        "tilt_deg": i.tilt_deg, "sideways_velocity_mps": i.sideways_velocity_mps, "slope_deg": s.slope_deg,
        "tilt_azimuth_deg": azimuth_of(i.tilt_toward), "sideways_azimuth_deg": i.sideways_azimuth_deg,
        "slope_azimuth_deg": s.slope_azimuth_deg,
    }


def landing_scenario(study: TripodStudy, p: dict[str, float], gains: config.GainsConfig | LoadedSchedule,
                     sensor_seed: int, source: str = "") -> LoadedTripodScenario:
    """The base tripod scenario under one draw p, flying these gains on every leg (or this schedule,
    reading the navigation estimate with p's error): its first foot touching down at p's descent
    velocity, run for the settle window after touchdown."""
    c, base = study.config, study.base
    schedule = gains if isinstance(gains, LoadedSchedule) else None
    gains = base.gains if schedule is not None else gains
    s = base.scenario
    source = source or f"{study.path} (a draw)"
    g = p["gravity_mps2"]
    ground, lander = rb.drawn_ground(p, source), rb.drawn_lander(base.lander, p, source)
    feet = tuple(ground if f.ground is None else own for f, own in zip(s.feet, base.foot_grounds))
    v_release, t_gap = gain_sweep.release_velocity(p["descent_velocity_mps"], g, s.initial.first_foot_clearance_m, source)
    data = s.model_dump()
    data.update(gravity_mps2=g, slope_deg=p["slope_deg"], slope_azimuth_deg=p["slope_azimuth_deg"],
                duration_s=math.ceil((t_gap + c.settle_window.seconds(g)) / PERIOD_S) * PERIOD_S)
    data["initial"] = {**data["initial"], "descent_velocity_mps": v_release, **{k: p[k] for k in RELEASE_KEYS}}
    if c.uncertainty.tilt_azimuth_deg is not None:  # drawn: the tilt toward the drawn azimuth (else the base's)
        data["initial"]["tilt_toward"] = p["tilt_azimuth_deg"]
    rb.drawn_settings(data, c, p, sensor_seed, schedule)
    scenario = config.parse(type(s), data, source)
    sc = LoadedTripodScenario(base.path, scenario, lander, gains, ground, base.tripod, feet, schedule)
    try:
        return checked(sc)
    except config.ConfigError as err:
        raise config.ConfigError(source, err.problems) from None


def load_study(path: str | pathlib.Path) -> TripodStudy:
    """A tripod robustness file, its base scenario and candidates, validated (ConfigError naming the
    key, its value and the problem), within the cap."""
    path = pathlib.Path(path)
    if not is_tripod_study(path) and names_top_level_key(path, "scenario"):
        raise config.ConfigError(str(path), ["a single leg's study (it names scenario:), not a tripod's: "
                                             "`lander-rt check robustness` checks it"])
    cfg = config.load(TripodRobustnessConfig, path)
    def load_base(scenario_path: pathlib.Path) -> LoadedTripodScenario:
        if not is_tripod_scenario(scenario_path):
            raise config.ConfigError(str(path), [
                f"tripod_scenario: {cfg.tripod_scenario!r} is a single leg's scenario (it names no tripod:); a tripod "
                "study needs a tripod scenario (configs/scenarios/tripod_*.yaml); a single leg's study names scenario:"])
        return load_tripod_scenario(scenario_path)

    base = load_named(path, "tripod_scenario", cfg.tripod_scenario, load_base)
    if base.scenario.initial.body_height_m is not None:
        raise config.ConfigError(str(path), [
            f"tripod_scenario: {cfg.tripod_scenario!r} releases at initial.body_height_m; a study's landings are "
            "released at initial.first_foot_clearance_m (their descent velocity is the one at touchdown)"])
    candidates = {name: load_named(path, f"candidates.{name}", f, rb.load_candidate) for name, f in cfg.candidates.items()}
    study = TripodStudy(path, cfg, base, candidates)
    study.check_size()
    rb.check_supports(study, landing_scenario)
    return study


def is_tripod_study(path: str | pathlib.Path) -> bool:
    return names_top_level_key(path, "tripod_scenario")


# ---------------------------------------------------------------------- one landing
RESULT_COLUMNS = (
    "index", "draw", "candidate", *PARAMETERS, *GAIN_KEYS, "gain_band", "verdict", "soft", "saturated",
    "touchdown_velocity_mps",
    "max_com_rise_m", "max_foot_lift_m", "max_tilt_deg", "final_tilt_deg", "peak_tau_hip_nm", "peak_tau_knee_nm",
    "settle_time_s", "settle_window_s", "max_airborne_com_velocity_mps", "escape_velocity_mps", "stop", "simulated_s",
    "landing_key",
)


def run_draw(study: TripodStudy, index: int, draw: int, candidate: str) -> dict:
    """One tripod landing of the study, in the C loop, without a log: its table row."""
    p = study.sample(draw)
    cand = study.candidates[candidate]
    run = TripodRun(landing_scenario(study, p, cand, int(study.sensor_seeds[draw])),
                    TripodEarlyVerdict(study.config.settle_hold_s))
    run.run(run.n_ticks)
    s = run.summary()
    gains, band = rb.flown_gains(cand, s.get("schedule"))
    return {
        "index": index, "draw": draw, "candidate": candidate, **p, **gains, "gain_band": band,
        "verdict": s["verdict"], "soft": s["verdict"] == "soft", "saturated": s["saturated_ticks"] > 0,
        "touchdown_velocity_mps": s["descent_velocity_mps"], "max_com_rise_m": s["max_com_rise_m"],
        "max_foot_lift_m": max(s["max_foot_lift_m"]), "max_tilt_deg": s["max_tilt_deg"],
        "final_tilt_deg": s["final_tilt_deg"], "peak_tau_hip_nm": max(s["peak_tau_hip_nm"]),
        "peak_tau_knee_nm": max(s["peak_tau_knee_nm"]), "settle_time_s": s["settle_time_s"],
        "settle_window_s": study.config.settle_window.seconds(p["gravity_mps2"]),
        "max_airborne_com_velocity_mps": s["max_airborne_com_velocity_mps"],
        "escape_velocity_mps": s["escape_velocity_mps"], "stop": run.stop, "simulated_s": run.ticks * PERIOD_S,
    }


def landing_key(study: TripodStudy, draw: int, candidate: str) -> str:
    """A content hash of everything that decides a landing's row (as the single leg's landing_key)."""
    c, base = study.config, study.base
    resolved = {
        "base": base.scenario.model_dump(exclude={"description", "lander", "gains", "ground", "tripod"}),
        "lander": base.lander.model_dump(), "ground": base.ground.model_dump(), "tripod": base.tripod.model_dump(),
        "feet": [g.model_dump() for g in base.foot_grounds], "gains": rb.candidate_record(study.candidates[candidate]),
        "draw": study.sample(draw), "sensor_seed": int(study.sensor_seeds[draw]),
        "settings": [c.settle_window.model_dump(), c.fall_height_m, c.settle_hold_s],
        "engine": ["tripod", ENGINE_VERSION, engine.package_version()],
    }
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=repr).encode()).hexdigest()[:20]


@functools.lru_cache(maxsize=8)
def _cached(path: str, extra: str) -> TripodStudy:
    return rb.study_as_run(load_study, path, extra)


def run_chunk(path: str, points: list[tuple]) -> list[dict]:
    """A worker's unit: landings of one study (loaded once per worker process, as run)."""
    return [run_draw(_cached(path, extra), index, draw, candidate) for index, draw, candidate, extra in points]


def run_study(study: TripodStudy, outdir: pathlib.Path, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, report: engine.StudyProgress | None = None, finish=None) -> list[dict]:
    """Fly every landing not yet in outdir's record, then write landings.csv (and ``finish(rows)``):
    resumable and interruptible as firmware_sim/studies/sweep.py ``fly`` says (robustness.run_study)."""
    return rb.run_study(study, outdir, workers, scheduler, progress, report, finish, key=landing_key,
                        columns=RESULT_COLUMNS, run=run_chunk, chunk_size=2)
