"""The typed configuration schema of lander_rt, and loading YAML against it.

Every key has a type, a unit, bounds and a one-line meaning, declared once
here with pydantic; the same declarations produce the error messages and
``lander-rt schema``. A file loads whole or not at all: any unknown, missing,
mistyped, out-of-range or duplicated key raises :class:`ConfigError` naming
the file, the key, the value and the allowed range, and nothing is returned. Files are read as
YAML 1.2 within stated limits (``lander_rt.strict_yaml``).
"""
from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import os
import pathlib
import types
import typing
from typing import Annotated, Any, Callable, Iterator, Literal, TypeVar, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, model_validator
from pydantic.fields import FieldInfo

from lander_rt import strict_yaml

__all__ = [
    "ConfigError",
    "Schema",
    "quantity",
    "either",
    "setting",
    "Segment",
    "Leg",
    "ReferencePose",
    "ControllerSettings",
    "TorqueLimits",
    "JointLimits",
    "SupervisorSettings",
    "LanderConfig",
    "GroundContact",
    "GroundFriction",
    "GroundConfig",
    "GainsConfig",
    "SCHEMAS",
    "ConfigKind",
    "load",
    "load_lander",
    "load_ground",
    "load_gains",
    "schema_rows",
]


class ConfigError(ValueError):
    """A configuration file that does not satisfy its schema.

    ``problems`` holds one line per problem found, each naming the key.
    """

    def __init__(self, path: str, problems: list[str]):
        self.path = path
        self.problems = problems
        super().__init__("\n".join(f"{path}: {p}" for p in problems))


def setting(default: Any, option: str, meaning: str, kind: type | None = None) -> Any:
    """A field of a process's settings dataclass (the node's, the plant emulator's) that the
    command line offers as ``option``, with this default and meaning: declared once, here.
    ``kind``: the value's type where the default (None) does not say it."""
    return dataclasses.field(default=default, metadata={"option": option, "help": meaning,
                                                        "type": kind or type(default)})


def quantity(unit: str, meaning: str, default: Any = ..., **bounds: float) -> Any:
    """A numeric key with its unit, meaning and bounds (gt/ge/lt/le); required unless a default is given."""
    return Field(default, description=meaning, json_schema_extra={"unit": unit}, **bounds)


# Marks the name of a form of an ``either`` value; messages leave it out of the key.
_FORM = "~"


def distinct(values: list, what: str = "entry") -> list:
    """``values`` if no value repeats (ValueError naming the first repeat's position): a list of points
    to fly, each flown once (a repeat would be flown and counted twice)."""
    seen: dict = {}
    for n, v in enumerate(values):
        if v in seen:
            raise ValueError(f"[{n}] = {v!r} repeats [{seen[v]}]: each {what} is flown once")
        seen[v] = n
    return values


def either(choose: Callable[[Any], str], **forms: Any) -> Any:
    """The type of a value that takes one of several forms (a number or a range, a list or a
    range), ``choose(raw value)`` naming which: a bad value is judged against that form alone,
    so its message names the key and that form's problem, not every form's."""
    members = tuple(Annotated[t, Tag(_FORM + name)] for name, t in forms.items())
    return Annotated[Union[members], Discriminator(lambda v: _FORM + choose(v))]


def require_known_keys(mapping: Any, allowed: tuple[str, ...], where: str) -> None:
    """ValueError naming the keys of mapping that are not among allowed, and the allowed ones."""
    unknown = [k for k in mapping if k not in allowed]
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(allowed)}")


class Schema(BaseModel):
    """Base of every config section: strict types, no unknown keys, no NaN/Inf, immutable."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False, frozen=True)


# --------------------------------------------------------------------------- lander
class Segment(Schema):
    """One leg segment; its CoM is at mid-length (paper, Section 2)."""

    mass_kg: float = quantity("kg", "segment mass m_i", ge=1e-3, le=1e5)
    length_m: float = quantity("m", "segment length l_i", ge=1e-3, le=100.0)
    inertia_kgm2: float = quantity("kg m^2", "moment of inertia I_i about the segment CoM", ge=0.0, le=1e6)


class Leg(Schema):
    """The controller's model of one leg and the body share it carries (Figure 1)."""

    body_mass_kg: float = quantity("kg", "body mass m_b seen by one leg (a third of the lander)", ge=1e-3, le=1e6)
    hip_segment: Segment = Field(..., description="segment 1, hinged to the body at the hip")
    knee_segment: Segment = Field(..., description="segment 2, from the knee to the foot")
    gravity_mps2: float = quantity("m/s^2", "gravity g assumed by the controller's model, along -y", ge=0.0, le=100.0)


class ReferencePose(Schema):
    """Reference configuration q10, q20 of Eq. (10): the pose the impedance holds."""

    hip_rad: float = quantity("rad", "hip angle q10, from the downward vertical", ge=-math.pi, le=math.pi)
    knee_rad: float = quantity("rad", "knee angle q20, relative to the hip segment", ge=-math.pi, le=math.pi)


class ControllerSettings(Schema):
    reference_pose: ReferencePose = Field(..., description="reference configuration of Eq. (10)")
    force_convention: Literal["compress_under_load", "paper_literal"] = Field(
        ...,
        description="sign of f_ex,y driving the filter of Eqs. (9)/(13) (docs/model.md §5): "
        "compress_under_load reproduces the paper's figures; paper_literal is -f_ex,y as printed",
    )
    singular_sin_min: float = quantity(
        "1", "knee-singularity guard: below this |sin q2| the determinant of Eq. (13) is held", ge=1e-3, le=0.5
    )


class TorqueLimits(Schema):
    """Actuator saturation applied to the command (not the search criteria of Section 4)."""

    hip_nm: float = quantity("N m", "hip torque limit |tau_1|", ge=1e-3, le=1e6)
    knee_nm: float = quantity("N m", "knee torque limit |tau_2|", ge=1e-3, le=1e6)


class JointLimits(Schema):
    """Joint ranges; outside them the core raises LRT_STATUS_JOINT_LIMIT."""

    hip_min_rad: float = quantity("rad", "lowest hip angle q1", ge=-math.pi, le=math.pi)
    hip_max_rad: float = quantity("rad", "highest hip angle q1", ge=-math.pi, le=math.pi)
    knee_min_rad: float = quantity("rad", "lowest knee angle q2", ge=-math.pi, le=math.pi)
    knee_max_rad: float = quantity("rad", "highest knee angle q2", ge=-math.pi, le=math.pi)

    @model_validator(mode="after")
    def _ordered(self) -> "JointLimits":
        for joint in ("hip", "knee"):
            lo, hi = getattr(self, f"{joint}_min_rad"), getattr(self, f"{joint}_max_rad")
            if not lo < hi:
                raise ValueError(f"{joint}_min_rad = {lo} must be less than {joint}_max_rad = {hi}")
        return self


class SupervisorSettings(Schema):
    """What the core's status, stale inputs and a silent peer do to the command (docs/supervisor.md).
    The C core's lrt_supervisor_config, a field per key without its unit (lander_rt/cfields.py)."""

    stale_budget_ticks: int = quantity(
        "tick", "an input with no valid sample for more than this many ticks is stale: FAULT STALE_INPUT",
        default=3, ge=1, le=13)
    arm_fresh_ticks: int = quantity(
        "tick", "every input fresh this many consecutive ticks before arming takes effect", default=10, ge=1,
        le=100_000)
    joint_limit_margin_rad: float = quantity(
        "rad", "a joint beyond its limit (joint_limits) by more than this ...", default=math.radians(5.0),
        ge=0.0, le=1.0)
    joint_limit_hold_ticks: int = quantity(
        "tick", "... for this many consecutive ticks latches FAULT JOINT_LIMIT", default=10, ge=1, le=100_000)
    latch_torque_saturated: bool = Field(
        False, description="TORQUE_SATURATED latches FAULT at once (else reported only: the Section 4 search "
        "saturates legitimately at high speed)")
    latch_near_singular: bool = Field(
        False, description="NEAR_SINGULAR latches FAULT at once (else reported only: the guard bounds the torque)")


class TripodLifecycleSettings(Schema):
    """What one leg's fault does to the other two on a tripod (lrt_tripod_lifecycle.h, docs/supervisor.md)."""

    leg_fault_policy: Literal["isolate", "all"] = Field(
        "all", description="all: every leg to zero torque, the lander FAULT until a reset; isolate: the faulted leg "
        "to zero torque, the lander DEGRADED, the others go on (docs/supervisor.md, \"Three legs\", says why all)")


class LanderConfig(Schema):
    """configs/lander.yaml: the leg model, the controller settings, the limits and the supervisor."""

    leg: Leg
    controller: ControllerSettings
    torque_limits: TorqueLimits
    joint_limits: JointLimits
    supervisor: SupervisorSettings = Field(default_factory=SupervisorSettings,
                                           description="the lifecycle's reactions (docs/supervisor.md)")
    tripod_lifecycle: TripodLifecycleSettings = Field(
        default_factory=TripodLifecycleSettings, description="three legs' lifecycles as one (a tripod only)")

    @model_validator(mode="after")
    def _reference_inside_limits(self) -> "LanderConfig":
        ref, lim = self.controller.reference_pose, self.joint_limits
        for joint in ("hip", "knee"):
            value = getattr(ref, f"{joint}_rad")
            lo, hi = getattr(lim, f"{joint}_min_rad"), getattr(lim, f"{joint}_max_rad")
            if not lo <= value <= hi:
                raise ValueError(
                    f"controller.reference_pose.{joint}_rad = {value} is outside "
                    f"joint_limits [{joint}_min_rad, {joint}_max_rad] = [{lo}, {hi}] rad"
                )
        return self


# --------------------------------------------------------------------------- ground
class GroundContact(Schema):
    """Kelvin-Voigt normal contact, Eq. (7)."""

    stiffness_npm: float = quantity("N/m", "ground stiffness k_i", gt=0.0, le=1e9)
    damping_nspm: float = quantity("N s/m", "ground damping b_i", ge=0.0, le=1e8)


class GroundFriction(Schema):
    """Tangential spring-damper anchored at touchdown, bounded by the cone of Eq. (8)."""

    coefficient: float = quantity("1", "friction coefficient mu of Eq. (8)", ge=0.0, le=10.0)
    stiffness_npm: float = quantity("N/m", "tangential stiffness k_fr", ge=0.0, le=1e9)
    damping_nspm: float = quantity("N s/m", "tangential damping b_fr", ge=0.0, le=1e8)


class GroundConfig(Schema):
    """configs/ground.yaml: the surface the foot lands on."""

    contact: GroundContact
    friction: GroundFriction


# --------------------------------------------------------------------------- gains
class GainsConfig(Schema):
    """configs/gains/*.yaml: one impedance parameter set of Eq. (9) (Table 2)."""

    m_fx_kg: float = quantity("kg", "horizontal impedance mass m_fx", ge=1e-3, le=1e6)
    m_fy_kg: float = quantity("kg", "vertical impedance mass m_fy", ge=1e-3, le=1e6)
    b_fx_nspm: float = quantity("N s/m", "horizontal impedance damping b_fx", ge=0.0, le=1e8)
    b_fy_nspm: float = quantity("N s/m", "vertical impedance damping b_fy", ge=0.0, le=1e8)
    k_fx_npm: float = quantity("N/m", "horizontal impedance stiffness k_fx", ge=0.0, le=1e9)
    k_fy_npm: float = quantity("N/m", "vertical impedance stiffness k_fy", ge=0.0, le=1e9)


# --------------------------------------------------------------------------- gain schedule
SCHEDULE_MAX_BANDS = 8  # LRT_SCHEDULE_MAX_BANDS (lrt_gain_schedule.h; lander_rt.core checks they agree)


class ScheduleBand(Schema):
    """One descent-velocity band and the gains used in it: from_mps <= v < to_mps (negative: down)."""

    from_mps: float = quantity("m/s", "the band's fastest descent velocity (inclusive)", ge=-20.0, le=0.0)
    to_mps: float = quantity("m/s", "the band's slowest descent velocity (exclusive)", ge=-20.0, le=0.0)
    gains: str = Field(..., description="the band's gains file (relative to the schedule file)")


class GainScheduleConfig(Schema):
    """configs/schedules/*.yaml: gains chosen on board from the navigation estimate (docs/schedule.md)."""

    description: str = Field("", description="what the schedule is for")
    bands: list[ScheduleBand] = Field(..., min_length=1, max_length=SCHEDULE_MAX_BANDS,
                                      description=f"contiguous bands, fastest descent first, at most "
                                                  f"{SCHEDULE_MAX_BANDS}")
    default_band: int = quantity("1", "the band used with no valid estimate (0: the first)", ge=0,
                                 le=SCHEDULE_MAX_BANDS - 1)
    touchdown_force_n: float = quantity("N", "sensed normal force above this is contact: the gains freeze",
                                        default=0.05, gt=0.0, le=1e6)
    touchdown_ticks: int = quantity("tick", "contact this many consecutive ticks latches the band", default=3,
                                    ge=1, le=10_000)
    reselect_airborne_s: float = quantity("s", "after a latch: airborne this long, with a fresh estimate inside "
                                          "the table, before the band may change", default=2.0, gt=0.0, le=1e4)

    @model_validator(mode="after")
    def _contiguous(self) -> "GainScheduleConfig":
        for i, b in enumerate(self.bands):
            if not b.from_mps < b.to_mps:
                raise ValueError(f"bands[{i}]: from_mps {b.from_mps:g} must be below to_mps {b.to_mps:g}")
            if i and b.from_mps != self.bands[i - 1].to_mps:
                raise ValueError(f"bands[{i}]: from_mps {b.from_mps:g} must equal bands[{i - 1}].to_mps "
                                 f"{self.bands[i - 1].to_mps:g} (contiguous, fastest descent first)")
        if self.default_band >= len(self.bands):
            raise ValueError(f"default_band {self.default_band} names no band (there are {len(self.bands)})")
        return self


SCHEMAS: dict[str, type[Schema]] = {"lander": LanderConfig, "ground": GroundConfig, "gains": GainsConfig}


@dataclasses.dataclass(frozen=True)
class ConfigKind:
    """A kind of configuration file: its schema, and how to load one (with the files it names)."""

    model: type[Schema]
    load: Callable[[pathlib.Path], Any]
    summary: Callable[[Any], str] = lambda loaded: ""  # one line on what a loaded file holds

# --------------------------------------------------------------------------- loading
T = TypeVar("T", bound=Schema)


def _models_in(ann: Any) -> list[type[BaseModel]]:
    """The schema sections a field's type can hold (itself, or inside a list, dict or either)."""
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return [ann]
    return [m for arg in typing.get_args(ann) for m in _models_in(arg)]


def _walk(model: type[BaseModel], loc: tuple) -> tuple[list[type[BaseModel]], Any, Any]:
    """The sections a key at ``loc`` sits in, the FieldInfo of its last part (or None) and the
    innermost field on the way (the list or dict an item sits in). Parts that are no field (a
    list index, a dict's own key, an ``either`` form) stay where they are."""
    here: list[type[BaseModel]] = [model]
    info = nearest = None
    for part in loc:
        found = next((m.model_fields[part] for m in here if isinstance(part, str) and part in m.model_fields), None)
        if found is not None:
            info = nearest = found
            here = _models_in(found.annotation)
        elif not (isinstance(part, str) and part.startswith(_FORM)):
            info = None
    return here, info, nearest


def _section_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The schema section (a model class) at ``loc``, or None where loc leaves the schema."""
    here = _walk(model, loc)[0]
    return here[0] if len(here) == 1 else None


def _field_at(model: type[BaseModel], loc: tuple) -> Any:
    """The FieldInfo of the key at ``loc``, or None."""
    return _walk(model, loc)[1]


def _key(loc: tuple) -> str:
    """A key as the file spells it: sections joined by dots, list items [i], forms left out."""
    out = ""
    for p in loc:
        if isinstance(p, int):
            out += f"[{p}]"
        elif not p.startswith(_FORM):
            out += f".{p}" if out else p
    return out


def _allowed_range(info: Any) -> str:
    lo, hi, lo_b, hi_b = "-inf", "inf", "(", ")"
    for m in info.metadata:
        for attr, left in (("gt", True), ("ge", True), ("lt", False), ("le", False)):
            if hasattr(m, attr):
                v = f"{getattr(m, attr):g}"
                if left:
                    lo, lo_b = v, "(" if attr == "gt" else "["
                else:
                    hi, hi_b = v, ")" if attr == "lt" else "]"
    return f"{lo_b}{lo}, {hi}{hi_b}"


def _describe(info: Any) -> str:
    extra = info.json_schema_extra or {}
    if "unit" in extra:
        kind = "an integer" if info.annotation is int else "a number"
        return f"{kind} in {_allowed_range(info)} {extra['unit']}: {info.description}"
    if info.annotation is bool:
        return f"true or false: {info.description}"
    return info.description or "a section"


def _value(v: Any, n: int = 60) -> str:
    """A value as a message shows it: its repr, cut short (a message stays one line whatever the value)."""
    try:
        text = repr(v)
    except ValueError:  # an integer past Python's 4300-digit limit for its decimal form
        return f"an integer of {v.bit_length()} bits"
    return text if len(text) <= n else text[: n - 3] + "..."


def _misspelt(errors: list[dict]) -> dict[tuple, tuple]:
    """Unknown keys that are a missing key of the same section misspelt: unknown loc -> missing loc
    (said in one line, not as an unknown key and a missing one)."""
    missing: dict[tuple, list[str]] = {}
    for e in errors:
        loc = tuple(e["loc"])
        if e["type"] == "missing" and loc and isinstance(loc[-1], str):
            missing.setdefault(loc[:-1], []).append(loc[-1])
    out: dict[tuple, tuple] = {}
    for e in errors:
        loc = tuple(e["loc"])
        if e["type"] == "extra_forbidden" and loc and isinstance(loc[-1], str):
            left = [m for m in missing.get(loc[:-1], []) if loc[:-1] + (m,) not in out.values()]
            close = difflib.get_close_matches(loc[-1], left, n=1, cutoff=0.75)
            if close:
                out[loc] = loc[:-1] + (close[0],)
    return out


def _problems(model: type[BaseModel], err: ValidationError) -> Iterator[str]:
    errors = err.errors()
    misspelt = _misspelt(errors)
    for e in errors:
        e = {**e, "input": _Shown(_value(e.get("input")))}
        loc = tuple(e["loc"])
        key = _key(loc)
        if not key.isascii() or not key.isprintable():  # a look-alike or invisible character: shown escaped
            key = ascii(key)[1:-1] + " (escaped: not plain ASCII)"
        if e["type"] == "missing" and loc in misspelt.values():
            continue  # said with its misspelling
        if e["type"] == "extra_forbidden":
            if loc in misspelt:
                right = misspelt[loc]
                info = _field_at(model, right)
                what = _describe(info) if info is not None else "required"
                yield (f"unknown key '{key}' (value {e['input']!r}): did you mean '{_key(right)}', which is missing "
                       f"({what})?")
                continue
            holder = _section_at(model, loc[:-1])
            allowed = ", ".join(holder.model_fields) if holder is not None else "?"
            yield f"unknown key '{key}' (value {e['input']!r}); allowed keys here: {allowed}"
            continue
        info = _field_at(model, loc)
        if e["type"] == "missing":
            what = _describe(info) if info is not None else "required"
            yield f"missing key '{key}' ({what})"
        elif e["type"] == "value_error":
            where = f"'{key}': " if key else ""
            yield f"{where}{e['msg'].removeprefix('Value error, ')}"
        elif e["type"] == "literal_error":
            yield f"key '{key}': value {e['input']!r} is not one of {e['ctx']['expected']} ({info.description})"
        elif e["type"] == "model_type":
            yield f"key '{key}': value {e['input']!r} should be a mapping ({_describe(info)})"
        elif info is not None:
            yield f"key '{key}': value {e['input']!r} is not allowed; expected {_describe(info)}"
        else:  # no field of its own (a list item, a dict's value): its container says what it may be
            outer = _walk(model, loc)[2]
            hint = f" ({outer.description})" if outer is not None and outer.description else ""
            yield f"key '{key}': value {e['input']!r}: {e['msg'].removeprefix('Value error, ')}{hint}"


class _Shown(str):
    """An input already shown as text: its repr is itself (so the messages' {!r} show it once)."""

    def __repr__(self) -> str:
        return str(self)


def parse(kind_or_model: str | type[T], data: Any, source: str = "<data>") -> T:
    """Validate already-read data against a schema; raise ConfigError naming ``source``."""
    model = SCHEMAS[kind_or_model] if isinstance(kind_or_model, str) else kind_or_model
    if data is None:
        raise ConfigError(source, ["the file is empty (or only comments): expected a mapping of keys"])
    if not isinstance(data, dict):
        raise ConfigError(source, [f"expected a mapping of keys at the top level, got {type(data).__name__}"])
    try:
        return model.model_validate(data)  # type: ignore[return-value]
    except ValidationError as err:
        looks = _looks_like(model, data) if data else ""
        if data and (looks or not set(data) & set(model.model_fields)):  # another kind of file: one line
            keys = ", ".join(map(str, data))
            keys = keys if len(keys) <= 80 else keys[:77] + "..."
            mine = _kind_name(model)
            kind = f" {_a(mine)} file" if mine else " this kind of file"
            if looks:
                raise ConfigError(source, [f"not{kind}{looks}"]) from None
            raise ConfigError(source, [f"none of its top-level keys ({keys}) belongs in{kind}; allowed keys "
                                       f"here: {', '.join(model.model_fields)}"]) from None
        raise ConfigError(source, sorted(set(_problems(model, err)))) from None


# What takes each kind of file (flight side's, and the ground side's of the lander_rt.config_kinds
# entry points): a file given to the wrong command is named for what it is, in one line.
TAKEN_BY = {"lander": "lander-rt node --lander FILE", "gains": "lander-rt export-gains FILE, node --gains FILE",
            "ground": "a scenario's ground: key", "schedule": "lander-rt export-schedule FILE, node --schedule FILE",
            "scenario": "lander-rt simulate FILE", "tripod-scenario": "lander-rt simulate FILE",
            "tripod": "a tripod scenario's tripod: key", "sweep": "lander-rt sweep FILE",
            "envelope": "lander-rt sweep FILE", "robustness": "lander-rt robustness FILE",
            "tripod-robustness": "lander-rt robustness FILE", "optimize": "lander-rt optimize FILE",
            "compare-schedule": "lander-rt compare-schedule FILE"}
CONFIG_KINDS_GROUP = "lander_rt.config_kinds"  # the ground side's kinds (pyproject.toml)


@functools.lru_cache(maxsize=None)
def _all_kinds() -> tuple[tuple[str, type[BaseModel]], ...]:
    """Every kind of file this installation knows: the flight side's, then the ground side's."""
    from importlib.metadata import entry_points

    kinds = list(SCHEMAS.items())
    for ep in entry_points(group=CONFIG_KINDS_GROUP):
        if ep.name not in SCHEMAS:
            try:
                kinds.append((ep.name, ep.load()().model))
            except ImportError:  # the ground side not installed
                continue
    return tuple(kinds)


def _a(name: str) -> str:
    return f"{'an' if name[0] in 'aeiou' else 'a'} {name}"


def _kind_name(model: type[BaseModel]) -> str | None:
    return next((name for name, m in _all_kinds() if m is model), None)


def _looks_like(model: type[BaseModel], data: dict) -> str:
    """': it looks like a lander file (lander-rt node --lander FILE takes it)' where every key of data is a
    key of another kind and that kind's required keys are there."""
    for name, other in _all_kinds():
        required = {k for k, f in other.model_fields.items() if f.is_required()}
        if other is not model and set(data) <= set(other.model_fields) and required <= set(data):
            return f": it looks like {_a(name)} file ({TAKEN_BY.get(name, f'lander-rt check {name} FILE')} takes it)"
    return ""


def load_referenced(path: pathlib.Path, key: str, name: str, load: Callable[[pathlib.Path], Any]) -> Any:
    """The file that the file at ``path`` names under ``key`` (relative to path's folder), loaded; every
    problem with it (missing, empty name, a folder, another kind of file, a bad key in it) said as the
    naming file's key's, with the file named (ConfigError)."""
    path = pathlib.Path(path)
    if not str(name).strip():
        raise ConfigError(str(path), [f"key '{key}': empty; give the path of a file"])
    p = pathlib.Path(name)
    resolved = p if p.is_absolute() else path.parent / p
    if os.path.lexists(resolved) and not resolved.exists():  # a link to nowhere, or a loop of links
        raise ConfigError(str(path), [f"key '{key}': {name!r} is a symbolic link that leads to no file (a loop, or "
                                      f"a missing target)"])
    if not resolved.exists():
        raise ConfigError(str(path), [
            f"key '{key}': {name!r} not found (looked for {resolved.resolve()}; relative paths are relative to "
            f"the folder of the file that names it)"])
    try:
        return load(resolved)
    except ConfigError as err:
        raise ConfigError(str(path), [f"key '{key}' ({name}): {problem}" if err.path == str(resolved) else
                                      f"key '{key}' ({name}): {err.path}: {problem}" for problem in err.problems]) from None


def load(kind_or_model: str | type[T], path: str | pathlib.Path) -> T:
    """Read (YAML 1.2, within the limits of lander_rt.strict_yaml) and validate one file: the
    whole config, or ConfigError and nothing."""
    path = pathlib.Path(path)
    try:
        data = strict_yaml.read(path)
    except OSError as err:
        raise ConfigError(str(path), [f"cannot read: {err.strerror}"]) from None
    except strict_yaml.YamlProblem as err:
        raise ConfigError(str(path), [str(err)]) from None
    return parse(kind_or_model, data, str(path))


def load_lander(path: str | pathlib.Path) -> LanderConfig:
    return load(LanderConfig, path)


def load_ground(path: str | pathlib.Path) -> GroundConfig:
    return load(GroundConfig, path)


def load_gains(path: str | pathlib.Path) -> GainsConfig:
    return load(GainsConfig, path)


def _form_text(ann: Any) -> str:
    """What a key of type ``ann`` holds, in words: the schema listing's 'allowed' column for keys without a unit."""
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin is Literal:
        return " | ".join(map(str, args))
    if origin is Annotated:
        parts = [x for m in args[1:] for x in (m.metadata if isinstance(m, FieldInfo) else [m])]
        bounds = [m for m in parts if any(hasattr(m, a) for a in ("gt", "ge", "lt", "le"))]
        inner = _form_text(args[0])
        return f"{inner} in {_allowed_range(types.SimpleNamespace(metadata=bounds))}" if bounds else inner
    if origin is Union or origin is types.UnionType:
        return " | ".join(_form_text(a) for a in args)
    if origin is list:
        return f"list of {_form_text(args[0])}"
    if origin is dict:
        return f"{{name: {_form_text(args[1])}}}"
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return "{" + ", ".join(ann.model_fields) + "}"
    return {str: "text", bool: "true | false", float: "number", int: "integer", type(None): "none"}.get(
        ann, getattr(ann, "__name__", str(ann)))


def _default_text(info: Any) -> str:
    """' (default V)' for the schema listing: a section as its keys' values, nothing where the
    meaning already says what the default is."""
    if info.is_required() or "default" in (info.description or "").lower():
        return ""

    def plain(v: Any) -> Any:
        if isinstance(v, BaseModel):
            return v.model_dump()
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        return v

    return f" (default {plain(info.get_default(call_default_factory=True))!r})"


def schema_rows(model: type[BaseModel], prefix: str = "") -> Iterator[tuple[str, str, str, str]]:
    """(key, unit, allowed, meaning) for every leaf key of a schema, in file order; a key that
    takes a section in one of its forms (a range, a list item) is followed by that section's keys."""
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        ann = info.annotation
        default = _default_text(info)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            yield from schema_rows(ann, key + ".")
        elif (info.json_schema_extra or {}).get("unit") is not None:
            yield key, info.json_schema_extra["unit"], _allowed_range(info), (info.description or "") + default
        else:
            yield key, "-", _form_text(ann), (info.description or "") + default
            inner = key + (".NAME." if typing.get_origin(ann) is dict else ".")
            for section in dict.fromkeys(_models_in(ann)):
                yield from schema_rows(section, inner)
