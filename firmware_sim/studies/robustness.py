"""Robustness: the probability that a gain set lands softly under everything the mission does not know.

A robustness file (configs/robustness/*.yaml) names a base scenario (the lander, its ground, the
contact law, the pose), the candidate gain sets, and a distribution for each uncertain quantity:
the descent velocity at touchdown, the true gravity, the ground's contact and friction, the true
lander against the controller's model, the sensors, the actuators' torque limits and the
navigation estimate's error. ``samples`` draws of them are made once, from ``seed``, and every
candidate flies the same draws (common random numbers): a difference between two candidates is
then one of gains, not of luck, and McNemar's test on the paired verdicts says whether it is real.

Each landing is the sweep's (firmware_sim/studies/sweep.py): released ``release_gap_m`` above contact so as
to touch down at the drawn velocity, in the same C loop with the same early verdicts, judged by the
scenario's verdicts. The settle window, the time after touchdown a landing has to come to rest,
scales with gravity (``SettleWindow``): a weaker gravity settles more slowly. Escape is sqrt(2 g H)
with ``fall_height_m``. A diverged integration is a failure; a saturated command is a flag counted
apart, not a verdict. Landings run on the studies' engine (``engine.fly``): on all cores or a Dask
cluster, recorded as they finish, resumed where an interruption stopped them.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import pathlib
import re
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from firmware_sim.studies import budget

from firmware_sim.studies import engine
from firmware_sim import verdicts as verdict_registry
from firmware_sim.studies import sweep as gain_sweep
from firmware_sim.studies.landing_table import GAIN_KEYS
from firmware_sim.leg.scenario import LoadedScenario, checked, load_named, load_scenario, names_top_level_key
from firmware_sim.leg.simulate import EarlyVerdict, LockstepRun
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.loop import PERIOD_S
from lander_rt.schedule import LoadedSchedule, load_schedule

FAMILIES = ("fixed", "uniform", "log_uniform", "normal", "integer_uniform")


class Distribution(Schema):
    """One uncertain quantity: fixed {value}; uniform, log_uniform or integer_uniform {low, high};
    normal {mean, std, low, high}, truncated to [low, high] (every draw a value the scenario takes)."""

    family: Literal["fixed", "uniform", "log_uniform", "normal", "integer_uniform"] = Field(
        ..., description="fixed, uniform, log_uniform (uniform in log), normal (truncated), integer_uniform")
    value: float | None = Field(None, description="fixed: the value")
    low: float | None = Field(None, description="uniform, log_uniform, integer_uniform: lowest; normal: truncated below")
    high: float | None = Field(None, description="highest (inclusive for integer_uniform); normal: truncated above")
    mean: float | None = Field(None, description="normal: mean before truncation")
    std: float | None = Field(None, description="normal: standard deviation before truncation (> 0)")

    @model_validator(mode="after")
    def _complete(self) -> "Distribution":
        need = {"fixed": ("value",), "uniform": ("low", "high"), "log_uniform": ("low", "high"),
                "integer_uniform": ("low", "high"), "normal": ("mean", "std", "low", "high")}[self.family]
        given = [k for k in ("value", "low", "high", "mean", "std") if getattr(self, k) is not None]
        missing = [k for k in need if k not in given]
        extra = [k for k in given if k not in need]
        if missing or extra:
            raise ValueError(f"{self.family} takes {', '.join(need)}" + (f"; missing {', '.join(missing)}" if missing
                             else "") + (f"; {', '.join(extra)} not used by {self.family}" if extra else ""))
        if self.family != "fixed" and not self.low <= self.high:
            raise ValueError(f"low = {self.low:g} must not exceed high = {self.high:g}")
        if self.family == "log_uniform" and self.low <= 0.0:
            raise ValueError(f"log_uniform needs low > 0, got {self.low:g}")
        if self.family == "integer_uniform" and (self.low != int(self.low) or self.high != int(self.high)):
            raise ValueError(f"integer_uniform needs whole low and high, got {self.low:g}, {self.high:g}")
        if self.family == "normal" and not self.std > 0.0:
            raise ValueError(f"normal needs std > 0, got {self.std:g}")
        if self.family == "normal" and not self.low <= self.mean <= self.high:
            raise ValueError(f"normal: mean {self.mean:g} must lie in [low, high] = [{self.low:g}, {self.high:g}]")
        return self

    def support(self) -> tuple[float, float]:
        """The lowest and highest value a draw can take."""
        return (self.value, self.value) if self.family == "fixed" else (self.low, self.high)

    def draw(self, u: np.ndarray) -> np.ndarray:
        """Values from uniform numbers u in [0, 1) by the inverse of the distribution function."""
        if self.family == "fixed":
            return np.full_like(u, self.value)
        # Clipped to the support: exp(log(x)) is not always x in binary64.
        if self.family == "uniform":
            return np.clip(self.low + u * (self.high - self.low), self.low, self.high)
        if self.family == "log_uniform":
            return np.clip(np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))),
                           self.low, self.high)
        if self.family == "integer_uniform":
            return np.minimum(self.low + np.floor(u * (self.high - self.low + 1.0)), self.high)
        from scipy.stats import norm

        a, b = norm.cdf((self.low - self.mean) / self.std), norm.cdf((self.high - self.mean) / self.std)
        return np.clip(self.mean + self.std * norm.ppf(a + u * (b - a)), self.low, self.high)


def _uncertain(unit: str, meaning: str):
    return Field(None, description=f"{meaning} [{unit}] (default: the base scenario's value, not drawn)")


class Uncertainty(Schema):
    """What the mission does not know: each quantity a Distribution, or absent (the base scenario's value)."""

    descent_velocity_mps: Distribution | None = _uncertain("m/s", "descent velocity at touchdown (negative: down)")
    gravity_mps2: Distribution | None = _uncertain("m/s^2", "true gravity (the controller's model keeps its own)")
    ground_stiffness_npm: Distribution | None = _uncertain("N/m", "the ground's k_i")
    ground_damping_nspm: Distribution | None = _uncertain("N s/m", "the ground's b_i")
    friction_stiffness_npm: Distribution | None = _uncertain("N/m", "the ground's tangential k_fr")
    friction_damping_nspm: Distribution | None = _uncertain("N s/m", "the ground's tangential b_fr")
    friction_coefficient: Distribution | None = _uncertain("1", "the ground's mu")
    body_mass_scale: Distribution | None = _uncertain("1", "true m_b / model m_b")
    segment_mass_scale: Distribution | None = _uncertain("1", "true m_i / model m_i")
    inertia_scale: Distribution | None = _uncertain("1", "true I_i / model I_i")
    angle_resolution_rad: Distribution | None = _uncertain("rad", "encoder resolution")
    rate_resolution_radps: Distribution | None = _uncertain("rad/s", "joint rate resolution")
    force_resolution_n: Distribution | None = _uncertain("N", "force sensor resolution")
    normal_bias_n: Distribution | None = _uncertain("N", "force sensor bias on f_imp")
    friction_bias_n: Distribution | None = _uncertain("N", "force sensor bias on f_f")
    normal_noise_std_n: Distribution | None = _uncertain("N", "force noise on f_imp, standard deviation")
    friction_noise_std_n: Distribution | None = _uncertain("N", "force noise on f_f, standard deviation")
    delay_ticks: Distribution | None = _uncertain("tick", "sensor delay (integer_uniform or fixed)")
    hip_torque_limit_nm: Distribution | None = _uncertain("N m", "the hip actuator's capability |tau_1|")
    knee_torque_limit_nm: Distribution | None = _uncertain("N m", "the knee actuator's capability |tau_2|")
    navigation_error_fraction: Distribution | None = _uncertain(
        "1", "the navigation estimate's relative error (estimate = true velocity x (1 + e)); used by a schedule")


# Every uncertain quantity, in a fixed order: column j of the draws' uniform numbers is always
# quantity j's, so adding or removing one distribution leaves every other quantity's draws as they were.
PARAMETERS = tuple(Uncertainty.model_fields)


class SettleWindow(Schema):
    """The time after touchdown a landing has to come to rest: reference_s x reference_gravity / g,
    bounded to [min_s, max_s] (a weaker gravity settles more slowly)."""

    reference_s: float = quantity("s", "window at the reference gravity", default=30.0, gt=0.0, le=1e5)
    reference_gravity_mps2: float = quantity("m/s^2", "the reference gravity", default=1e-3, gt=0.0, le=100.0)
    min_s: float = quantity("s", "shortest window", default=2.0, gt=0.0, le=1e5)
    max_s: float = quantity("s", "longest window", default=120.0, gt=0.0, le=1e5)

    @model_validator(mode="after")
    def _ordered(self) -> "SettleWindow":
        if not self.min_s <= self.max_s:
            raise ValueError(f"min_s = {self.min_s:g} must not exceed max_s = {self.max_s:g}")
        return self

    def seconds(self, gravity_mps2: float) -> float:
        scaled = self.reference_s * self.reference_gravity_mps2 / max(gravity_mps2, 1e-12)
        return min(max(scaled, self.min_s), self.max_s)


NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")


class StudySettings(Schema):
    """What every study file (a single leg's, a tripod's) sets beside its base scenario, candidates,
    draws and distributions."""

    description: str = Field("", description="what the study is for")
    seed: int = quantity("1", "seed of the draws (and of each draw's sensor noise)", default=0, ge=0, le=2**32 - 1)
    fall_height_m: float = quantity("m", "H of the escape velocity sqrt(2 g H)", default=10.0, gt=0.0, le=1e7)
    settle_hold_s: float = quantity("s", "early verdict: settled this long ends a landing", default=2.0, gt=0.0, le=1e4)
    worst_cases: int = quantity("1", "failed landings listed per candidate", default=5, ge=0, le=1000)

    @model_validator(mode="after")
    def _whole_delay(self):
        d = self.uncertainty.delay_ticks
        if d is not None and not (d.family == "integer_uniform" or (d.family == "fixed" and d.value == int(d.value))):
            raise ValueError(f"uncertainty.delay_ticks: a delay is a whole number of ticks: integer_uniform, or fixed "
                             f"at a whole value (got {d.family}{' ' + format(d.value, 'g') if d.value is not None else ''})")
        return self

    @field_validator("candidates", check_fields=False)
    @classmethod
    def _names(cls, v: dict[str, str]) -> dict[str, str]:
        return candidate_names(v)


class RobustnessConfig(StudySettings):
    """configs/robustness/*.yaml. Paths are relative to the robustness file."""

    scenario: str = Field(..., description="the base scenario (lander, ground, contact law, pose, sensors)")
    candidates: dict[str, str] = Field(..., min_length=1, max_length=64,
                                       description="gain sets to compare: name -> gains file, or a gain schedule "
                                       "file (configs/schedules/: its gains picked from the navigation estimate)")
    samples: int = quantity("1", "Monte Carlo draws; every candidate flies the same ones", default=2000, ge=1, le=10**6)
    uncertainty: Uncertainty = Field(default_factory=Uncertainty, description="the distributions")
    settle_window: SettleWindow = Field(default_factory=SettleWindow, description="time to come to rest after touchdown")
    release_gap_m: float = quantity("m", "released this far above contact", default=0.01, gt=0.0, le=100.0)


def candidate_names(v: dict[str, str]) -> dict[str, str]:
    """The candidates' names, each a letter, then letters, digits or _ (ValueError otherwise)."""
    bad = [k for k in v if not NAME.match(k)]
    if bad:
        raise ValueError(f"candidate name(s) {', '.join(map(repr, bad))}: a letter, then letters, digits or _ "
                         "(at most 32)")
    return v


@dataclass(frozen=True)
class Study:
    """A single leg's study (a tripod's: firmware_sim/studies/tripod_robustness.py, the same draws and statistics)."""

    path: pathlib.Path
    config: RobustnessConfig
    base: LoadedScenario
    candidates: dict[str, config.GainsConfig | LoadedSchedule]   # a gain set, or a schedule
    kind = "single_leg"
    # Quantities added after a kind's draws were fixed: drawn from a stream of their own, so that
    # adding them left every earlier study's draws as they were.
    late_parameters: ClassVar[tuple[str, ...]] = ()
    verdicts = verdict_registry.table_order("leg")   # the table's, in its order
    rise_key = "max_body_rebound_m"   # a row's rise after touchdown (m): how the worst cases are ordered

    @property
    def parameters(self) -> tuple[str, ...]:
        """The uncertain quantities this kind of study can draw, in the draws' fixed column order."""
        return tuple(type(self.config.uncertainty).model_fields)

    def drawn(self) -> list[str]:
        """The quantities this study draws (the others keep the base scenario's value)."""
        return [k for k in self.parameters if getattr(self.config.uncertainty, k) is not None]

    def nominal(self) -> dict[str, float]:
        return nominal_values(self.base)

    def release_gap(self) -> float:
        """How far above contact (m) a landing is released."""
        return self.config.release_gap_m

    def check_size(self) -> None:
        """ConfigError if the study is larger than the budget (firmware_sim/studies/budget.py) or its kind allows."""
        budget.check_landings(self.path, f"{self.config.samples:,} draws x {len(self.candidates)} candidates",
                              self.config.samples * len(self.candidates), "samples (or --samples)")

    @functools.cached_property
    def draws(self) -> dict[str, np.ndarray]:
        """Every drawn quantity: name -> samples values (the base's value where not drawn)."""
        c = self.config
        early = [k for k in self.parameters if k not in self.late_parameters]
        late = [k for k in self.parameters if k in self.late_parameters]
        u = np.random.default_rng(c.seed).random((c.samples, len(early)))
        u_late = np.random.default_rng([c.seed, 2]).random((c.samples, len(late)))  # (its own stream)
        columns = {**{k: u[:, j] for j, k in enumerate(early)}, **{k: u_late[:, j] for j, k in enumerate(late)}}
        nominal = self.nominal()
        out = {}
        for name in self.parameters:
            dist = getattr(c.uncertainty, name)
            out[name] = dist.draw(columns[name]) if dist is not None else np.full(c.samples, nominal[name])
        return out

    @functools.cached_property
    def sensor_seeds(self) -> np.ndarray:
        """Each draw's sensor noise seed (the same for every candidate)."""
        return np.random.default_rng([self.config.seed, 1]).integers(0, 2**62, self.config.samples)

    def sample(self, i: int) -> dict[str, float]:
        return {name: float(v[i]) for name, v in self.draws.items()}

    def points(self) -> list[tuple[int, int, str]]:
        """(index, draw, candidate) of every landing: each candidate's draws in turn."""
        n = self.config.samples
        return [(ci * n + i, i, name) for ci, name in enumerate(self.candidates) for i in range(n)]

    def with_candidates(self, extra: dict[str, config.GainsConfig | LoadedSchedule]) -> "Study":
        return dataclasses.replace(self, candidates={**self.candidates, **extra})

    def with_draws(self, samples: int | None = None, seed: int | None = None) -> "Study":
        update = {k: v for k, v in (("samples", samples), ("seed", seed)) if v is not None}
        cfg = config.parse(type(self.config), {**self.config.model_dump(), **update}, f"{self.path} (overridden)")
        return dataclasses.replace(self, config=cfg)


def nominal_values(base: LoadedScenario) -> dict[str, float]:
    """The base scenario's value of every uncertain quantity."""
    s, g, lim = base.scenario, base.ground, base.lander.torque_limits
    return {
        "descent_velocity_mps": s.initial.descent_velocity_mps, "gravity_mps2": s.gravity_mps2,
        "ground_stiffness_npm": g.contact.stiffness_npm, "ground_damping_nspm": g.contact.damping_nspm,
        "friction_stiffness_npm": g.friction.stiffness_npm, "friction_damping_nspm": g.friction.damping_nspm,
        "friction_coefficient": g.friction.coefficient, "body_mass_scale": s.plant.body_mass_scale,
        "segment_mass_scale": s.plant.segment_mass_scale, "inertia_scale": s.plant.inertia_scale,
        "angle_resolution_rad": s.sensors.angle_resolution_rad, "rate_resolution_radps": s.sensors.rate_resolution_radps,
        "force_resolution_n": s.sensors.force_resolution_n, "normal_bias_n": s.sensors.normal_bias_n,
        "friction_bias_n": s.sensors.friction_bias_n, "normal_noise_std_n": s.sensors.normal_noise_std_n,
        "friction_noise_std_n": s.sensors.friction_noise_std_n, "delay_ticks": float(s.sensors.delay_ticks),
        "hip_torque_limit_nm": lim.hip_nm, "knee_torque_limit_nm": lim.knee_nm, "navigation_error_fraction": 0.0,
    }


def landing_scenario(study: Study, p: dict[str, float], gains: config.GainsConfig | LoadedSchedule, sensor_seed: int,
                     source: str = "") -> LoadedScenario:
    """The base scenario under one draw p, flying these gains (or this schedule, reading the
    navigation estimate with p's error): touching down at p's descent velocity from release_gap_m
    above contact, run for the settle window after touchdown."""
    c, base = study.config, study.base
    schedule = gains if isinstance(gains, LoadedSchedule) else None
    gains = base.gains if schedule is not None else gains
    s = base.scenario
    source = source or f"{study.path} (a draw)"
    g = p["gravity_mps2"]
    ground, lander = drawn_ground(p, source), drawn_lander(base.lander, p, source)
    v_release, t_gap = gain_sweep.release_velocity(p["descent_velocity_mps"], g, c.release_gap_m, source)
    data = s.model_dump()
    data.update(gravity_mps2=g, duration_s=math.ceil((t_gap + c.settle_window.seconds(g)) / PERIOD_S) * PERIOD_S)
    data["initial"] = {**data["initial"], "body_height_m": base.hang_m() + c.release_gap_m,
                       "descent_velocity_mps": v_release}
    data["plant"] = {"body_mass_scale": p["body_mass_scale"], "segment_mass_scale": p["segment_mass_scale"],
                     "inertia_scale": p["inertia_scale"]}
    drawn_settings(data, c, p, sensor_seed, schedule)
    scenario = config.parse(type(s), data, source)
    return checked(LoadedScenario(base.path, scenario, lander, gains, ground, schedule), source)


SENSOR_KEYS = ("angle_resolution_rad", "rate_resolution_radps", "force_resolution_n", "normal_bias_n",
               "friction_bias_n", "normal_noise_std_n", "friction_noise_std_n")


def drawn_ground(p: dict[str, float], source: str) -> config.GroundConfig:
    """The ground of a draw: its k_i, b_i, k_fr, b_fr and mu."""
    return config.parse(config.GroundConfig, {
        "contact": {"stiffness_npm": p["ground_stiffness_npm"], "damping_nspm": p["ground_damping_nspm"]},
        "friction": {"coefficient": p["friction_coefficient"], "stiffness_npm": p["friction_stiffness_npm"],
                     "damping_nspm": p["friction_damping_nspm"]}}, source)


def drawn_lander(lander: config.LanderConfig, p: dict[str, float], source: str) -> config.LanderConfig:
    """The lander file with a draw's torque limits (the actuators' capability)."""
    data = lander.model_dump()
    data["torque_limits"] = {"hip_nm": p["hip_torque_limit_nm"], "knee_nm": p["knee_torque_limit_nm"]}
    return config.parse(config.LanderConfig, data, source)


def drawn_settings(data: dict, c, p: dict[str, float], sensor_seed: int, schedule: LoadedSchedule | None) -> None:
    """Into a scenario's data (a single leg's or a tripod's): a draw's sensors and seed, the study's
    escape height, the navigation error and the schedule flown."""
    data["sensors"] = {**data["sensors"], **{k: p[k] for k in SENSOR_KEYS}, "delay_ticks": int(round(p["delay_ticks"])),
                       "seed": int(sensor_seed)}
    data["verdict"] = {**data["verdict"], "fall_height_m": c.fall_height_m, "escape_velocity_mps": None}
    data["navigation"] = {**data["navigation"], "error_fraction": p["navigation_error_fraction"]}
    data["schedule"] = None if schedule is None else str(schedule.path)


def load_study(path: str | pathlib.Path) -> Study:
    """A robustness file, its base scenario and candidates, validated: every distribution's ends are
    values the scenario accepts (ConfigError naming the uncertainty key, its value and the problem)."""
    path = pathlib.Path(path)
    if names_top_level_key(path, "tripod_scenario"):
        raise config.ConfigError(str(path), ["a tripod's study (it names tripod_scenario:), not a single leg's: "
                                             "`lander-rt check tripod-robustness` checks it"])
    cfg = config.load(RobustnessConfig, path)
    budget.check_landings(path, f"{cfg.samples:,} draws x {len(cfg.candidates)} candidates",
                          cfg.samples * len(cfg.candidates), "samples")
    base = load_named(path, "scenario", cfg.scenario, load_scenario)
    candidates = {name: load_named(path, f"candidates.{name}", f, load_candidate) for name, f in cfg.candidates.items()}
    study = Study(path, cfg, base, candidates)
    check_supports(study)
    return study


def load_candidate(path: pathlib.Path) -> config.GainsConfig | LoadedSchedule:
    """A gains file, or a gain schedule (a file that names bands:)."""
    return load_schedule(path) if names_top_level_key(path, "bands") else config.load_gains(path)


def candidate_record(candidate: config.GainsConfig | LoadedSchedule) -> dict:
    """What decides a candidate's landings, for its landing key."""
    return candidate.record() if isinstance(candidate, LoadedSchedule) else candidate.model_dump()


def check_supports(study: Study, make=None) -> None:
    """Each distribution at each end of its support, the others at the base's value, must make a
    landing the scenario accepts (``make``: the kind's landing_scenario, this module's by default); the
    slowest descent must be reachable under the strongest gravity."""
    c = study.config
    make = make or landing_scenario
    nominal = study.nominal()
    gains = next(iter(study.candidates.values()))
    gap = study.release_gap()
    problems = []
    for name in study.drawn():
        dist = getattr(c.uncertainty, name)
        for end, value in zip(("low", "high"), dist.support()):
            try:
                make(study, {**nominal, name: value}, gains, 0, f"uncertainty.{name}")
            except config.ConfigError as err:
                detail = "; ".join(err.problems)
                problems.append(f"uncertainty.{name}: {dist.family} reaches {value:g} (its {end} end), which the "
                                f"landing does not accept: {detail}")
                break
    v, g = c.uncertainty.descent_velocity_mps, c.uncertainty.gravity_mps2
    slowest = min(abs(x) for x in (v.support() if v else (nominal["descent_velocity_mps"],)))
    strongest = max(g.support()) if g else nominal["gravity_mps2"]
    if not problems and slowest * slowest <= 2.0 * strongest * gap:
        problems.append(f"uncertainty.descent_velocity_mps: {-slowest:g} m/s cannot be the touchdown velocity of a "
                        f"release {gap:g} m above contact under gravity {strongest:g} m/s^2; lower "
                        "the release's gap or the slowest velocity")
    if v is not None and max(v.support()) >= 0.0:
        problems.append(f"uncertainty.descent_velocity_mps: reaches {max(v.support()):g} m/s; a descent is negative")
    if problems:
        raise config.ConfigError(str(study.path), problems)


# ---------------------------------------------------------------------- one landing
# Bump with the sweep's ENGINE_VERSION or when what a robustness row holds changes.
ENGINE_VERSION = 1

RESULT_COLUMNS = (
    "index", "draw", "candidate", *PARAMETERS, *GAIN_KEYS, "gain_band", "verdict", "soft", "saturated", "touchdown_velocity_mps",
    "max_body_rebound_m", "max_foot_lift_m", "peak_tau_hip_nm", "peak_tau_knee_nm", "settle_time_s",
    "settle_window_s", "max_airborne_com_velocity_mps", "escape_velocity_mps", "stop", "simulated_s", "landing_key",
)


def run_draw(study: Study, index: int, draw: int, candidate: str) -> dict:
    """One landing of the study, in the C loop, without a log: its table row."""
    c = study.config
    p = study.sample(draw)
    cand = study.candidates[candidate]
    sc = landing_scenario(study, p, cand, int(study.sensor_seeds[draw]))
    s = sc.scenario
    run = LockstepRun(sc, EarlyVerdict(c.fall_height_m, s.verdict.max_foot_lift_m, s.verdict.max_body_rise_m,
                                       c.settle_hold_s))
    run.run(run.n_ticks)
    summary = run.summary()
    gains, band = flown_gains(cand, summary.get("schedule"))
    return {
        "index": index, "draw": draw, "candidate": candidate, **p, **gains, "gain_band": band,
        "verdict": summary["verdict"], "soft": summary["verdict"] == "soft",
        "saturated": summary["saturated_ticks"] > 0,
        "touchdown_velocity_mps": summary["descent_velocity_mps"],
        "max_body_rebound_m": summary["max_body_rebound_m"], "max_foot_lift_m": summary["max_foot_lift_m"],
        "peak_tau_hip_nm": summary["peak_tau_hip_nm"], "peak_tau_knee_nm": summary["peak_tau_knee_nm"],
        "settle_time_s": summary["settle_time_s"], "settle_window_s": c.settle_window.seconds(p["gravity_mps2"]),
        "max_airborne_com_velocity_mps": summary["max_airborne_com_velocity_mps"],
        "escape_velocity_mps": summary["escape_velocity_mps"], "stop": run.stop, "simulated_s": run.ticks * PERIOD_S,
    }


def flown_gains(candidate: config.GainsConfig | LoadedSchedule, schedule: dict | None) -> tuple[dict, float]:
    """A row's gains and gain band: a gain set's own (band NaN), or the band a schedule latched at
    touchdown and its gains (NaN: never latched); schedule: the landing summary's."""
    if schedule is None:
        return candidate.model_dump(), math.nan
    band = schedule["latched_band"]
    if band is None:
        return {k: math.nan for k in GAIN_KEYS}, math.nan
    return candidate.gains[band].model_dump(), float(band)


def candidates_as_run(spec: dict) -> dict[str, config.GainsConfig | LoadedSchedule]:
    """The extra candidates of as_run's JSON (parsed), loaded again in a worker."""
    return {k: load_schedule(v["schedule"]) if "schedule" in v else config.GainsConfig(**v["gains"])
            for k, v in spec["candidates"].items()}


def landing_key(study: Study, draw: int, candidate: str) -> str:
    """A content hash of everything that decides a landing's row: the base scenario and the files it
    names, the draw's values and sensor seed, the gains, the settings that shape a landing, the engine."""
    c, base = study.config, study.base
    resolved = {
        "base": base.scenario.model_dump(exclude={"description", "lander", "gains", "ground"}),
        "lander": base.lander.model_dump(), "ground": base.ground.model_dump(),
        "gains": candidate_record(study.candidates[candidate]), "draw": study.sample(draw),
        "sensor_seed": int(study.sensor_seeds[draw]),
        "settings": [c.settle_window.model_dump(), c.release_gap_m, c.fall_height_m, c.settle_hold_s],
        "engine": [ENGINE_VERSION, gain_sweep.ENGINE_VERSION, engine.package_version()],
    }
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=repr).encode()).hexdigest()[:20]


def study_as_run(load, path: str, extra: str) -> Study:
    """The study a worker flies: the file loaded (``load``: its kind's load_study), then as_run's
    configuration and extra candidates."""
    spec = json.loads(extra)
    study = load(path)
    study = dataclasses.replace(study, config=config.parse(type(study.config), spec["config"], f"{path} (as run)"))
    return study.with_candidates(candidates_as_run(spec))


@functools.lru_cache(maxsize=8)
def _cached(path: str, extra: str) -> Study:
    return study_as_run(load_study, path, extra)


def run_chunk(path: str, points: list[tuple]) -> list[dict]:
    """A worker's unit: landings of one study (loaded once per worker process). Each point carries
    the study's configuration as run (--samples, --seed, an optimiser's distributions) and its extra
    candidates, so that a worker rebuilds the same study."""
    out = []
    for index, draw, candidate, extra in points:
        out.append(run_draw(_cached(path, extra), index, draw, candidate))
    return out


def run_study(study: Study, outdir: pathlib.Path, workers: int | None = None, scheduler: str | None = None,
              progress: bool = True, report: engine.StudyProgress | None = None, finish=None, *,
              key=None, columns: tuple[str, ...] = RESULT_COLUMNS, run=None, chunk_size: int = 8) -> list[dict]:
    """Fly every landing not yet in outdir's record under the same key, then write landings.csv (and
    ``finish(rows)``) under the folder's lock: resumable and interruptible as ``engine.fly`` says.
    key, columns, run, chunk_size: the kind's (a tripod's: firmware_sim/studies/tripod_robustness.py)."""
    study.check_size()
    key = key or landing_key
    extra = as_run(study)
    points = [(i, d, name, extra) for i, d, name in study.points()]
    keys = [key(study, d, name) for _, d, name, _ in points]

    def table(known: dict[str, dict]) -> list[dict]:
        return [{**known[k], "index": i, "draw": d, "candidate": name} for (i, d, name, _), k in zip(points, keys)]

    return engine.fly(outdir, str(study.path), points, keys, columns, table, run=run or run_chunk,
                          workers=workers, scheduler=scheduler, progress=progress, report=report, finish=finish,
                          chunk_size=chunk_size)


def as_run(study: Study) -> str:
    """The study as this process runs it (its draws' settings, overridden distributions, extra
    candidates), as JSON: so that a worker that loads the file again flies the same landings."""
    base_candidates = set(study.config.candidates)
    return json.dumps({"config": study.config.model_dump(),
                       "candidates": {k: {"schedule": str(g.path.resolve())} if isinstance(g, LoadedSchedule)
                                      else {"gains": g.model_dump()} for k, g in study.candidates.items()
                                      if k not in base_candidates}}, sort_keys=True)


# ---------------------------------------------------------------------- the statistics


def wilson_interval(soft: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a proportion (scipy's binomtest)."""
    from scipy.stats import binomtest

    if n == 0:
        return (0.0, 1.0)
    ci = binomtest(soft, n).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def mcnemar(first_soft: np.ndarray, second_soft: np.ndarray) -> dict:
    """McNemar's exact test on paired verdicts (the same draws): the discordant counts and the two-sided
    p-value of the binomial test that either is as likely as the other."""
    from scipy.stats import binomtest

    a, b = np.asarray(first_soft, bool), np.asarray(second_soft, bool)
    only_first, only_second = int(np.sum(a & ~b)), int(np.sum(~a & b))
    n = only_first + only_second
    p = 1.0 if n == 0 else float(binomtest(only_first, n, 0.5).pvalue)
    return {"only_first_soft": only_first, "only_second_soft": only_second, "p_value": p}


def candidate_summary(study: Study, rows: list[dict]) -> dict:
    """P(soft) with its 95 % Wilson interval, the verdicts, saturation, torque statistics, worst cases."""
    n, soft = len(rows), sum(bool(r["soft"]) for r in rows)
    lo, hi = wilson_interval(soft, n)
    counts = {v: sum(r["verdict"] == v for r in rows) for v in study.verdicts}
    knee = np.array([r["peak_tau_knee_nm"] for r in rows]) if rows else np.zeros(1)
    hip = np.array([r["peak_tau_hip_nm"] for r in rows]) if rows else np.zeros(1)
    failed = [r for r in rows if not r["soft"]]
    failed.sort(key=lambda r: (verdict_registry.severity(r["verdict"]), -_finite(r[study.rise_key]),
                               -_finite(r["max_foot_lift_m"]), r["draw"]))
    return {
        "landings": n, "soft": soft, "p_soft": soft / n if n else math.nan, "wilson_95": [lo, hi],
        "verdicts": counts, "saturated": sum(bool(r["saturated"]) for r in rows),
        "saturated_soft": sum(bool(r["saturated"]) and bool(r["soft"]) for r in rows),
        "peak_tau_knee_nm": {"median": float(np.median(knee)), "p95": float(np.percentile(knee, 95)),
                             "max": float(np.max(knee))},
        "peak_tau_hip_nm": {"median": float(np.median(hip)), "p95": float(np.percentile(hip, 95)),
                            "max": float(np.max(hip))},
        "soft_rank_correlation": dict(list(influence(study, rows).items())[:5]),
        "worst_cases": [{"draw": int(r["draw"]), "verdict": r["verdict"],
                         study.rise_key: r[study.rise_key], "max_foot_lift_m": r["max_foot_lift_m"],
                         **{k: r[k] for k in study.drawn()}}
                        for r in failed[:study.config.worst_cases]],
    }


def influence(study: Study, rows: list[dict]) -> dict[str, float]:
    """Spearman's rank correlation of each drawn quantity with the soft verdict over rows, largest
    |rho| first: which unknowns decide the landing (0 where a quantity or the verdicts do not vary)."""
    from scipy.stats import spearmanr

    soft = np.array([bool(r["soft"]) for r in rows], float)
    out = {}
    for k in study.drawn():
        x = np.array([r[k] for r in rows], float)
        rho = spearmanr(x, soft).statistic if len(rows) > 2 and np.ptp(x) > 0 and np.ptp(soft) > 0 else 0.0
        out[k] = float(rho) if rho == rho else 0.0
    return dict(sorted(out.items(), key=lambda kv: -abs(kv[1])))


def _finite(x: float) -> float:
    return x if x == x else -math.inf


def by_candidate(rows: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["candidate"], []).append(r)
    for rs in out.values():
        rs.sort(key=lambda r: r["draw"])
    return out


def study_summary(study: Study, rows: list[dict], wall_s: float) -> dict:
    """summary.json: each candidate's P(soft) and verdicts, and McNemar's test of every pair."""
    groups = by_candidate(rows)
    names = list(study.candidates)
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            test = mcnemar([r["soft"] for r in groups[a]], [r["soft"] for r in groups[b]])
            pairs.append({"first": a, "second": b, **test})
    return {
        "study": str(study.path), "samples": study.config.samples, "seed": study.config.seed,
        "kind": study.kind, "uncertain": study.drawn(),
        "families": {k: getattr(study.config.uncertainty, k).family for k in study.drawn()},
        "settle_window": study.config.settle_window.model_dump(),
        "candidates": {name: {"gains": candidate_record(study.candidates[name]),
                              **candidate_summary(study, groups[name])} for name in names},
        "mcnemar": pairs, "soft_rank_correlation": influence(study, rows), "wall_s": wall_s, "simulated_s": sum(r["simulated_s"] for r in rows),
    }


def summary_table(summary: dict) -> str:
    """The robustness table (Markdown): one row per candidate, then the pairwise tests."""
    verdicts = next(iter(summary["candidates"].values()))["verdicts"]   # the kind's, in order
    lines = ["| candidate | P(soft) | 95 % Wilson | " + " | ".join(v.replace("_", " ") for v in verdicts)
             + " | saturated | knee peak median / p95 (N m) |", "|---|---|---|" + "---|" * len(verdicts) + "---|---|"]
    for name, c in summary["candidates"].items():
        v = c["verdicts"]
        lines.append(f"| {name} | {c['p_soft']:.3f} | [{c['wilson_95'][0]:.3f}, {c['wilson_95'][1]:.3f}] | "
                     + " | ".join(str(v[k]) for k in verdicts) + " | "
                     f"{c['saturated']} | {c['peak_tau_knee_nm']['median']:.0f} / {c['peak_tau_knee_nm']['p95']:.0f} |")
    if summary["mcnemar"]:
        lines += ["", "| McNemar (paired draws) | only first soft | only second soft | p-value |", "|---|---|---|---|"]
        for t in summary["mcnemar"]:
            p = f"{t['p_value']:.3g}" if t["p_value"] > 0.0 else "< 1e-300"  # below binary64's range
            lines.append(f"| {t['first']} vs {t['second']} | {t['only_first_soft']} | {t['only_second_soft']} | {p} |")
    return "\n".join(lines) + "\n"
