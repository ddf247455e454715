"""Landing scenarios: YAML in configs/scenarios/, validated by the same kind of schema as the
flight configuration (lander_rt.config), with the files it names loaded and checked too.

A scenario names the controller's configuration (lander, gains), the ground, and sets what
only the world knows: the release state, the true gravity, how the true lander differs from
the controller's model, the sensors, the contact law, and the verdict thresholds.
"""
from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass
from typing import Literal

from pydantic import Field

from firmware_sim.plant import DEFAULT_SUBSTEPS, Plant
from firmware_sim.plant.sensors import SensorSettings
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.schedule import LoadedSchedule, load_schedule


class InitialState(Schema):
    """The release: the body's height and velocity, the joints at rest."""

    body_height_m: float = quantity("m", "body CoM height y_b0 above the ground at release", gt=0.0, le=1e5)
    descent_velocity_mps: float = quantity("m/s", "body velocity dy_b0 at release (negative: down)", ge=-100.0, le=100.0)
    hip_rad: float = quantity("rad", "hip angle q10 at release", ge=-math.pi, le=math.pi)
    knee_rad: float = quantity("rad", "knee angle q20 at release", ge=-math.pi, le=math.pi)


# A mismatch, not another lander: within a factor of 10 of the model either way. A zero or vanishing
# mass or inertia (0, 1e-300) is no body or segment at all: the plant's mass matrix turns singular and
# its accelerations unbounded (a 10 kN m torque in flight); a body 100 times the model's is another
# lander (it goes through the ground: verdict through_ground).
MISMATCH_RANGE = dict(ge=0.1, le=10.0)


class PlantMismatch(Schema):
    """How the true lander differs from the controller's model (1 = equal), within a factor of 10."""

    body_mass_scale: float = quantity("1", "true m_b / model m_b", default=1.0, **MISMATCH_RANGE)
    segment_mass_scale: float = quantity("1", "true m_i / model m_i, both segments", default=1.0, **MISMATCH_RANGE)
    inertia_scale: float = quantity("1", "true I_i / model I_i, both segments", default=1.0, **MISMATCH_RANGE)


class VerdictSettings(Schema):
    """Thresholds of the verdicts soft / bounce / escape (firmware_sim/leg/landing.py, docs/model.md §11)."""

    max_foot_lift_m: float = quantity("m", "soft: the foot never lifts higher after touchdown", default=0.05, gt=0.0, le=100.0)
    max_body_rise_m: float = quantity("m", "soft: the body never rises more above its touchdown height",
                                      default=0.05, gt=0.0, le=100.0)
    settle_speed_mps: float = quantity("m/s", "settled: foot down and |dy_b| below this", default=0.001, gt=0.0, le=10.0)
    fall_height_m: float | None = quantity("m", "H of the escape velocity sqrt(2 g H); default: release height above "
                                           "touchdown", default=None, gt=0.0, le=1e7)
    escape_velocity_mps: float | None = quantity("m/s", "escape velocity of the body landed on (e.g. 0.5 for 67P); "
                                                 "default: sqrt(2 g H)", default=None, gt=0.0, le=1e5)


class NavigationSettings(Schema):
    """The navigation estimate a gain schedule reads: the body's true velocity x (1 + error_fraction),
    sampled at release and every 100 ticks (10 Hz), accepted delay_ticks later, stale after 200 ms."""

    error_fraction: float = quantity("1", "relative error of the estimate (+0.1: it reads 10 % fast)", default=0.0,
                                     ge=-0.9, le=10.0)
    delay_ticks: int = quantity("tick", "from the estimate's sample to its acceptance", default=0, ge=0, le=99)


class LandingScenario(Schema):
    """The keys every kind of landing scenario has (a single leg's, a tripod's), declared once; each
    kind adds its release (``initial``), its verdict thresholds and what is its own."""

    description: str = Field("", description="what the scenario is for")
    lander: str = Field(..., description="the controller's lander file (model, controller, limits, lifecycle; a "
                        "tripod's every leg)")
    gains: str = Field(..., description="the impedance gains file (a tripod's every leg; with a schedule: the gains "
                       "before its first tick only, then the bands')")
    ground: str = Field(..., description="the ground file (a tripod's under every foot unless feet: says otherwise)")
    gravity_mps2: float = quantity("m/s^2", "true gravity along -y", ge=0.0, le=100.0)
    duration_s: float = quantity("s", "simulated time: at least one control tick", ge=1e-3, le=1e5)
    contact_law: Literal["kelvin_voigt", "kelvin_voigt_clipped"] = Field(
        ..., description="normal contact: Eq. (7) as written (may pull) or clipped at zero (docs/model.md §7)")
    arm_delay_ticks: int = quantity("tick", "the ground's arm request arrives at this tick; the controller (a "
                                    "tripod's legs together) is ACTIVE once every input has been fresh for "
                                    "supervisor.arm_fresh_ticks", default=0, ge=0, le=10**7)
    torque_resolution_nm: float = quantity("N m", "command resolution (0: exact)", default=0.0, ge=0.0, le=100.0)
    substeps_per_tick: int = quantity("1", "RK4 steps of the plant per 1 ms tick", default=DEFAULT_SUBSTEPS, ge=1, le=1000)
    sensors: SensorSettings = Field(default_factory=SensorSettings, description="the sensor models (a tripod's "
                                    "every leg's; legs: changes one's)")
    schedule: str | None = Field(None, description="a gain schedule file (configs/schedules/): the gains picked from "
                                 "the navigation estimate (docs/schedule.md; a tripod: one lander-wide selection, "
                                 "latched at the first foot's contact); default: none, the gains file's throughout")
    navigation: NavigationSettings = Field(default_factory=NavigationSettings,
                                           description="the navigation estimate of the (whole CoM's) vertical "
                                           "velocity, read by a schedule only")


class Scenario(LandingScenario):
    """configs/scenarios/*.yaml. Paths are relative to the scenario file."""

    initial: InitialState
    plant: PlantMismatch = Field(default_factory=PlantMismatch, description="true lander against the model")
    verdict: VerdictSettings = Field(default_factory=VerdictSettings, description="verdict thresholds")


@dataclass(frozen=True)
class LoadedScenario:
    """A scenario with the files it names, all validated."""

    path: pathlib.Path
    scenario: Scenario
    lander: config.LanderConfig
    gains: config.GainsConfig
    ground: config.GroundConfig
    schedule: LoadedSchedule | None = None   # scenario.schedule's, loaded

    @property
    def name(self) -> str:
        return self.path.stem

    def released_plant(self) -> Plant:
        """The scenario's true lander on its ground, at its release state."""
        s = self.scenario
        plant = Plant(self.true_leg(), self.ground, s.contact_law, s.substeps_per_tick)
        plant.reset(s.initial.body_height_m, s.initial.descent_velocity_mps, (s.initial.hip_rad, s.initial.knee_rad))
        return plant

    def hang_m(self) -> float:
        """How far the foot hangs below the hip at the initial pose (m): the body's height above the
        ground at contact. A study releases the base scenario this far plus its gap above it."""
        i, leg = self.scenario.initial, self.lander.leg  # (segment lengths: the true leg's are the model's)
        return (leg.hip_segment.length_m * math.cos(i.hip_rad)
                + leg.knee_segment.length_m * math.cos(i.hip_rad + i.knee_rad))

    def true_leg(self) -> config.Leg:
        """The plant's leg: the model's, scaled by the mismatch, under the scenario's gravity."""
        leg, mis = self.lander.leg, self.scenario.plant

        # model_copy: the true lander is the world's, not a configuration the controller must accept.
        def seg(s: config.Segment) -> config.Segment:
            return s.model_copy(update={"mass_kg": s.mass_kg * mis.segment_mass_scale,
                                        "inertia_kgm2": s.inertia_kgm2 * mis.inertia_scale})

        return leg.model_copy(update={"body_mass_kg": leg.body_mass_kg * mis.body_mass_scale,
                                      "hip_segment": seg(leg.hip_segment), "knee_segment": seg(leg.knee_segment),
                                      "gravity_mps2": self.scenario.gravity_mps2})

    def with_overrides(self, gains: config.GainsConfig | None = None, **fields) -> "LoadedScenario":
        """A copy with other gains and/or scenario fields replaced (sections as partial dicts), validated again."""
        data = self.scenario.model_dump(exclude_unset=True)  # what the file gave: its defaults come again
        for key, value in fields.items():
            data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
        scenario = config.parse(Scenario, data, f"{self.path} (overridden)")
        return checked(LoadedScenario(self.path, scenario, self.lander, gains or self.gains, self.ground,
                                      self.schedule), f"{self.path} (overridden)")

    def with_duration(self, duration_s: float) -> "LoadedScenario":
        """A copy simulated for duration_s instead (validated again), as a tripod scenario's."""
        return self.with_overrides(duration_s=duration_s)


def scenario_schedule(path: pathlib.Path, scenario) -> LoadedSchedule | None:
    """A scenario's (a single leg's or a tripod's) gain schedule, loaded; its navigation: other than the
    defaults without a schedule is refused (a dumped scenario's defaults pass)."""
    if scenario.schedule is None and scenario.navigation != NavigationSettings():
        raise config.ConfigError(str(path), ["navigation: read by a gain schedule only; name one with schedule: "
                                             "(docs/schedule.md) or remove navigation:"])
    return None if scenario.schedule is None else load_named(path, "schedule", scenario.schedule, load_schedule)


def release_foot_height_m(sc: LoadedScenario) -> float:
    """y_f at release, Eq. (11): the foot's height above the ground (y = 0) before the fall."""
    from lander_rt.core import LegModel

    i = sc.scenario.initial
    return float(LegModel(sc.lander.leg).foot_position([i.body_height_m, i.hip_rad, i.knee_rad])[1])


def checked(sc: LoadedScenario, source: str) -> LoadedScenario:
    """The scenario, if what no single file can say holds: the foot starts above the ground."""
    y_f = release_foot_height_m(sc)
    if not y_f > 0.0:
        i = sc.scenario.initial
        reach = i.body_height_m - y_f
        raise config.ConfigError(source, [
            f"initial: the foot starts at y_f = {y_f:.4g} m, not above the ground (y = 0): at hip_rad {i.hip_rad:g}, "
            f"knee_rad {i.knee_rad:g} it hangs {reach:.4g} m below the body, so body_height_m must exceed "
            f"{reach:.4g} m (now {i.body_height_m:g})"])
    i, lim = sc.scenario.initial, sc.lander.joint_limits
    margin = sc.lander.supervisor.joint_limit_margin_rad
    for joint, q in (("hip", i.hip_rad), ("knee", i.knee_rad)):
        lo, hi = getattr(lim, f"{joint}_min_rad"), getattr(lim, f"{joint}_max_rad")
        if not lo - margin <= q <= hi + margin:
            raise config.ConfigError(source, [
                f"initial.{joint}_rad: value {q:g} is beyond the lander's joint_limits [{joint}_min_rad, "
                f"{joint}_max_rad] = [{lo:g}, {hi:g}] rad by more than supervisor.joint_limit_margin_rad "
                f"({margin:.4g}): the node would latch FAULT JOINT_LIMIT before touchdown"])
    return sc


def names_top_level_key(path: str | pathlib.Path, key: str) -> bool:
    """Whether a YAML file's top level has this key (False for a file that cannot be read: its
    loader then says what is wrong). How a file says its kind: `tripod:`, `tripod_scenario:`."""
    from lander_rt import strict_yaml

    try:
        data = strict_yaml.read(pathlib.Path(path))
    except (OSError, strict_yaml.YamlProblem):
        return False
    return isinstance(data, dict) and key in data


def load_named(path: pathlib.Path, key: str, name: str, load):
    """The file that ``path`` names under ``key`` (relative to path's folder), loaded; any problem with it
    said as that key's (lander_rt.config.load_referenced)."""
    return config.load_referenced(path, key, name, load)


def load_scenario(path: str | pathlib.Path) -> LoadedScenario:
    """Read a scenario and the lander, gains and ground files it names (ConfigError on any problem)."""
    path = pathlib.Path(path)
    if names_top_level_key(path, "tripod"):  # a tripod scenario's mark (firmware_sim/tripod/scenario.py)
        raise config.ConfigError(str(path), [
            "a tripod scenario (it names tripod:), not a single leg's: `lander-rt simulate` and envelope sweeps fly "
            "it, `lander-rt check tripod-scenario` checks it; this command takes a single leg's"])
    scenario = config.load(Scenario, path)
    schedule = scenario_schedule(path, scenario)
    return checked(LoadedScenario(path, scenario, load_named(path, "lander", scenario.lander, config.load_lander),
                                  load_named(path, "gains", scenario.gains, config.load_gains),
                                  load_named(path, "ground", scenario.ground, config.load_ground), schedule), str(path))
