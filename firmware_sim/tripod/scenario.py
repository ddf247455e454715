"""Tripod landing scenarios: configs/scenarios/tripod_*.yaml (docs/tripod.md, "Landings").

A tripod scenario names what a single-leg one does (the controller's lander and gains, the
ground) and the tripod file, and sets what only the world knows: the release (the body's
attitude, its velocity, how far the first foot falls before it touches), the ground's slope
and what lies under each foot, each leg's sensors, and the verdict thresholds.

Every leg runs the single leg's controller unchanged (the lander file's model, m_b = m_l / 3);
the true body is the tripod file's.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import pathlib
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from firmware_sim.leg.scenario import LandingScenario, load_named, names_top_level_key, scenario_schedule
from firmware_sim.plant.sensors import SensorSettings
from firmware_sim.plant.tripod import (LEGS, FootGround, TripodConfig, TripodModel, horizontal, load_tripod,
                                      quaternion_about)
from lander_rt import config
from lander_rt.config import Schema, quantity
from lander_rt.schedule import LoadedSchedule

# The named directions of a tilt, as azimuths (leg i's hip at 120 i degrees, counter-clockwise seen
# from above, leg 0 on the body's +x): toward a leg its foot is lowest, toward a gap the two beside it.
DIRECTIONS_DEG = {"leg0": 0.0, "gap01": 60.0, "leg1": 120.0, "gap12": 180.0, "leg2": 240.0, "gap20": 300.0}
Direction = Literal[tuple(DIRECTIONS_DEG)]  # type: ignore[valid-type]  # (its names, from the table)
# A named direction, or an azimuth in degrees: a bad value is judged against the form it has.
TiltDirection = config.either(lambda v: "name" if isinstance(v, str) else "azimuth", name=Direction,
                              azimuth=Annotated[float, Field(ge=0.0, le=360.0, allow_inf_nan=False)])


def azimuth_of(direction: str | float) -> float:
    """A tilt's direction as an azimuth in degrees (a name of DIRECTIONS_DEG, or the azimuth itself)."""
    return DIRECTIONS_DEG[direction] if isinstance(direction, str) else float(direction)


def direction_text(direction: str | float) -> str:
    """A direction as a summary says it: its name, or "azimuth A deg"."""
    return direction if isinstance(direction, str) else f"azimuth {direction:g} deg"


def tilt_attitude(tilt_deg: float, direction: str | float) -> tuple[float, float, float, float]:
    """The body's attitude tilted tilt_deg from the vertical toward ``direction``, about a horizontal
    axis through the CoM: the side at that azimuth goes down. (Toward leg 0 and gap 1-2: a rotation
    about the world's z axis, as before the directions were general, bit for bit.)"""
    azimuth = azimuth_of(direction) % 360.0
    if azimuth in (0.0, 180.0):  # about z, the sign choosing the side (no signed zero to tell them apart)
        return quaternion_about((0.0, 0.0, 1.0), (-1.0 if azimuth == 0.0 else 1.0) * math.radians(tilt_deg))
    d = horizontal(azimuth)
    return quaternion_about((-d[2], 0.0, d[0]), -math.radians(tilt_deg))  # about d x y: the side toward d goes down


class TripodRelease(Schema):
    """The release: the body's attitude, height and velocity; the joints at rest."""

    first_foot_clearance_m: float = quantity(
        "m", "the lowest foot this far above its ground, along gravity: the fall before the first contact "
        "(or body_height_m, not both)", default=0.01, gt=0.0, le=1e5)
    body_height_m: float | None = quantity(
        "m", "the body CoM's height instead (above the ground's plane through the origin; none: from "
        "first_foot_clearance_m)", default=None, gt=0.0, le=1e5)
    descent_velocity_mps: float = quantity("m/s", "vertical velocity at release (negative: down)", ge=-100.0, le=100.0)
    sideways_velocity_mps: float = quantity("m/s", "horizontal velocity at release, toward sideways_azimuth_deg",
                                            default=0.0, ge=-100.0, le=100.0)
    sideways_azimuth_deg: float = quantity("deg", "the horizontal velocity's direction, an azimuth as the hips' "
                                           "(0: +X, leg 0's side; 120: leg 1's; 240: leg 2's)", default=0.0,
                                           ge=0.0, le=360.0)
    tilt_deg: float = quantity("deg", "the body axis tilted this far from the vertical, about a horizontal axis "
                               "through the CoM", default=0.0, ge=0.0, le=90.0)
    tilt_toward: TiltDirection = Field(
        "leg0", description="leg0, leg1, leg2: that leg's foot lowest; gap01, gap12, gap20: toward the gap between "
                            "those two legs (their feet lowest); or an azimuth in degrees, [0, 360], as the hips' (0: leg 0, "
                            "120: leg 1)")
    @model_validator(mode="after")
    def _one_height(self) -> "TripodRelease":
        if self.body_height_m is not None and "first_foot_clearance_m" in self.model_fields_set:
            raise ValueError(f"give first_foot_clearance_m ({self.first_foot_clearance_m:g}) or body_height_m "
                             f"({self.body_height_m:g}), not both")
        return self

    hip_rad: float | None = quantity("rad", "every hip at release (none: the controller's reference pose)",
                                     default=None, ge=-math.pi, le=math.pi)
    knee_rad: float | None = quantity("rad", "every knee at release (none: the reference pose)", default=None,
                                      ge=-math.pi, le=math.pi)


class FootGroundSettings(Schema):
    """What lies under one foot: the scenario's ground unless this says otherwise."""

    height_offset_m: float = quantity("m", "the ground under this foot raised along the normal: > 0 a rock (a "
                                      "plateau), < 0 a hole", default=0.0, ge=-100.0, le=100.0)
    ground: str | None = Field(None, description="another ground file under this foot (default: the scenario's)")


class TripodLegSettings(Schema):
    """One leg's own settings."""

    sensors: dict[str, Any] = Field(default_factory=dict, description="this leg's changes to the scenario's "
                                    "sensors: section (any of its keys); leg i's noise seed is sensors.seed + i "
                                    "(mod 2^63) unless given")


class TripodVerdictSettings(Schema):
    """Thresholds of the verdicts (firmware_sim/tripod/landing.py): diverged, escape, tip-over, bounce, soft."""

    max_com_rise_m: float = quantity("m", "soft: the whole CoM never rises more above its height at the first "
                                     "touchdown", default=0.05, gt=0.0, le=100.0)
    max_foot_lift_m: float = quantity("m", "soft: no foot lifts higher after its own first touchdown",
                                      default=0.05, gt=0.0, le=100.0)
    settle_speed_mps: float = quantity("m/s", "settled: every foot down, |v_CoM| below this ...", default=0.001,
                                       gt=0.0, le=10.0)
    settle_rate_radps: float = quantity("rad/s", "... and |omega| below this", default=0.001, gt=0.0, le=10.0)
    tip_angle_deg: float = quantity("deg", "tip-over: the body axis beyond this from the ground normal",
                                    default=60.0, gt=0.0, le=180.0)
    tip_time_s: float | None = quantity(
        "s", "tip-over: the CoM's projection along gravity outside the feet's triangle this long, a foot down "
        "(none: 10 s at 1e-3 m/s^2, scaled as 1/sqrt(g))", default=None, gt=0.0, le=1e6)
    fall_height_m: float | None = quantity("m", "H of the escape velocity sqrt(2 g H); default: the CoM's release "
                                           "height above its height at the first touchdown", default=None, gt=0.0,
                                           le=1e7)
    escape_velocity_mps: float | None = quantity("m/s", "the escape velocity itself (default: sqrt(2 g H))",
                                                 default=None, gt=0.0, le=1e5)

    def tip_time(self, gravity_mps2: float) -> float:
        if self.tip_time_s is not None:
            return self.tip_time_s
        return math.inf if gravity_mps2 <= 0.0 else 10.0 * math.sqrt(1e-3 / gravity_mps2)


def _merged(base: dict, change: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in change.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


class TripodScenario(LandingScenario):
    """configs/scenarios/tripod_*.yaml. Paths are relative to the scenario file. The keys every
    landing scenario has are the single leg's (LandingScenario); these are the tripod's own."""

    tripod: str = Field(..., description="the tripod file (the body, the hips, the segments' inertias)")
    initial: TripodRelease
    slope_deg: float = quantity("deg", "the ground descends toward slope_azimuth_deg at this angle (the lander "
                                "is not told)", default=0.0, ge=0.0, le=60.0)
    slope_azimuth_deg: float = quantity("deg", "the direction the ground descends toward, an azimuth as the hips' "
                                        "(0: +X, leg 0's side)", default=0.0, ge=0.0, le=360.0)
    feet: list[FootGroundSettings] = Field(default_factory=lambda: [FootGroundSettings() for _ in range(LEGS)],
                                           min_length=LEGS, max_length=LEGS,
                                           description="a list of 3: what lies under leg 0's, 1's and 2's foot")
    legs: list[TripodLegSettings] = Field(default_factory=lambda: [TripodLegSettings() for _ in range(LEGS)],
                                          min_length=LEGS, max_length=LEGS,
                                          description="a list of 3: leg 0's, 1's and 2's own settings")
    verdict: TripodVerdictSettings = Field(default_factory=TripodVerdictSettings, description="verdict thresholds")

    @model_validator(mode="after")
    def _legs_sensors_valid(self) -> "TripodScenario":
        for i in range(LEGS):
            try:
                self.leg_sensors(i)
            except config.ConfigError as err:
                raise ValueError(f"legs.{i}.sensors: " + "; ".join(err.problems)) from None
        return self

    def leg_sensors(self, i: int) -> SensorSettings:
        """Leg i's sensor model: the scenario's with the leg's changes; seed + i unless it names one."""
        change = dict(self.legs[i].sensors)
        change.setdefault("seed", (self.sensors.seed + i) % 2**63)
        return config.parse(SensorSettings, _merged(self.sensors.model_dump(), change), f"legs.{i}.sensors")


@dataclass(frozen=True)
class LoadedTripodScenario:
    """A tripod scenario with the files it names, all validated."""

    path: pathlib.Path
    scenario: TripodScenario
    lander: config.LanderConfig
    gains: config.GainsConfig
    ground: config.GroundConfig
    tripod: TripodConfig
    foot_grounds: tuple[config.GroundConfig, config.GroundConfig, config.GroundConfig]
    schedule: LoadedSchedule | None = None   # scenario.schedule's, loaded

    @property
    def name(self) -> str:
        return self.path.stem

    def true_leg(self) -> config.Leg:
        """Each true leg: the controller's model under the scenario's gravity."""
        return self.lander.leg.model_copy(update={"gravity_mps2": self.scenario.gravity_mps2})

    def model(self) -> TripodModel:
        s = self.scenario
        feet = [dataclasses.asdict(FootGround.from_ground(g, height_offset_m=f.height_offset_m))
                for f, g in zip(s.feet, self.foot_grounds)]
        return TripodModel.build(self.true_leg(), self.tripod, self.ground, s.contact_law, s.slope_deg, feet,
                                 source=str(self.path), joint_limits=self.lander.joint_limits,
                                 slope_azimuth_deg=s.slope_azimuth_deg)

    def with_duration(self, duration_s: float) -> "LoadedTripodScenario":
        """A copy simulated for duration_s instead (validated again)."""
        return self.with_overrides(f"{self.path} (--duration-s)", duration_s=duration_s)

    def with_overrides(self, where: str | None = None, **changes) -> "LoadedTripodScenario":
        """A copy with top-level keys changed, validated again: a dict merges into its section, anything
        else (a number, a list such as legs: or feet:) replaces the key's value whole."""
        data = self.scenario.model_dump(exclude_unset=True)  # what the file gave: its defaults come again
        for key, value in changes.items():
            data[key] = {**data.get(key, {}), **value} if isinstance(value, dict) else value
        scenario = config.parse(TripodScenario, data, where or f"{self.path} (overridden)")
        return dataclasses.replace(self, scenario=scenario)

    def joints(self) -> tuple[float, float]:
        i, ref = self.scenario.initial, self.lander.controller.reference_pose
        return (ref.hip_rad if i.hip_rad is None else i.hip_rad, ref.knee_rad if i.knee_rad is None else i.knee_rad)

    def attitude(self) -> tuple[float, float, float, float]:
        i = self.scenario.initial
        return tilt_attitude(i.tilt_deg, i.tilt_toward)

    def release(self, model: TripodModel | None = None) -> dict:
        """The plant's initial state: position, attitude, world velocity, rate, joints (lrt_tripod_init);
        model: this scenario's, if already built."""
        from firmware_sim.plant.tripod import TripodPlant

        i, model = self.scenario.initial, model or self.model()
        q = self.joints() * LEGS
        attitude = self.attitude()
        if i.body_height_m is not None:
            height = i.body_height_m
        else:
            plant = TripodPlant(model)
            plant.reset((0.0, 0.0, 0.0), attitude, q=q)
            n = np.asarray(model.ground_normal)
            n = n / np.linalg.norm(n)
            drops = [(float(n @ f.position_m) - g.height_offset_m) / n[1] for f, g in zip(plant.feet(), model.feet)]
            height = i.first_foot_clearance_m - min(drops)
        return {"position": (0.0, height, 0.0), "attitude": attitude, "velocity": self.release_velocity(),
                "rate": (0.0, 0.0, 0.0), "q": q}

    def release_velocity(self) -> tuple[float, float, float]:
        """The CoM's world velocity at release, m/s: the sideways speed toward its azimuth, the descent."""
        i = self.scenario.initial
        d = horizontal(i.sideways_azimuth_deg)
        v = i.sideways_velocity_mps
        return (v * d[0] if d[0] else 0.0, i.descent_velocity_mps, v * d[2] if d[2] else 0.0)  # (no -0.0 from v < 0)


def load_tripod_scenario(path: str | pathlib.Path) -> LoadedTripodScenario:
    """Read a tripod scenario and every file it names (ConfigError on any problem)."""
    path = pathlib.Path(path)
    s = config.load(TripodScenario, path)
    ground = load_named(path, "ground", s.ground, config.load_ground)
    feet = tuple(ground if f.ground is None else load_named(path, f"feet.{k}.ground", f.ground, config.load_ground)
                 for k, f in enumerate(s.feet))
    sc = LoadedTripodScenario(path, s, load_named(path, "lander", s.lander, config.load_lander),
                              load_named(path, "gains", s.gains, config.load_gains), ground,
                              load_named(path, "tripod", s.tripod, load_tripod), feet, scenario_schedule(path, s))
    sc.model()  # the inertias' triangle inequalities, with the lander's I_i
    return checked(sc)


def checked(sc: LoadedTripodScenario) -> LoadedTripodScenario:
    """The scenario, if what no single file can say holds: every foot starts above its ground."""
    from firmware_sim.plant.tripod import TripodPlant

    model = sc.model()
    r = sc.release(model)
    plant = TripodPlant(model)
    plant.reset(r["position"], r["attitude"], r["velocity"], q=r["q"])
    low = [k for k, f in enumerate(plant.feet()) if f.penetration_m >= 0.0]
    if low:
        raise config.ConfigError(str(sc.path), [
            f"initial: foot {low[0]} starts in its ground (penetration {plant.feet()[low[0]].penetration_m:.4g} m): "
            f"raise initial.body_height_m or use first_foot_clearance_m"])
    return sc


def is_tripod_scenario(path: str | pathlib.Path) -> bool:
    """Whether a scenario file names a tripod (its top level has a `tripod:` key)."""
    return names_top_level_key(path, "tripod")
