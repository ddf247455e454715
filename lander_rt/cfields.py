"""Which field of the C core's structs each configuration key fills, by stated rules.

The C structs (``csrc/lrt_model.h``, ``csrc/lrt_impedance.h``) are the flight truth; the
schema (``lander_rt/config.py``) carries each value's unit, bounds and meaning. These
rules connect the two, so that no other place lists the fields:

- gains (``lrt_impedance_gains``): the C field is the key without its unit suffix, the last
  ``_word`` of the key (``k_fy`` <-> ``k_fy_npm``, ``b_fx`` <-> ``b_fx_nspm``);
- leg (``lrt_leg_params``): ``body_mass`` <-> ``leg.body_mass_kg``, ``gravity`` <->
  ``leg.gravity_mps2``, and ``<quantity>_<i>`` <-> ``leg.<hip|knee>_segment.<quantity>_<unit>``
  (i = 1 for the hip segment, 2 for the knee segment);
- the supervisor (``lrt_supervisor_config``): ``supervisor.<key>`` without its unit suffix
  (``stale_budget`` <-> ``supervisor.stale_budget_ticks``); a flag keeps its name
  (``latch_near_singular``), as 0 or 1;
- the controller's per-joint arrays (``lrt_controller``), index 0 the hip and 1 the knee:
  ``q_ref[j]`` <-> ``controller.reference_pose.<joint>_rad``, ``torque_limit[j]`` <->
  ``torque_limits.<joint>_nm``, ``joint_min[j]`` / ``joint_max[j]`` <->
  ``joint_limits.<joint>_min_rad`` / ``_max_rad``; ``singular_sin_min`` <->
  ``controller.singular_sin_min``. (``force_convention``, a choice, maps to an enum in core.py.)

Each list follows the schema's order, which is the struct's: ``tests/unit/test_cfields.py``
proves it against cffi's view of the compiled structs, and ``lander_rt.core`` refuses to
import if they differ. The same lists write the gains header of ``export-gains`` and the
bounds that ``lrt_controller_check`` applies in C (``lander_rt/c_headers.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from lander_rt.config import GainsConfig, LanderConfig, Leg, SupervisorSettings

__all__ = ["CField", "GAIN_FIELDS", "LEG_FIELDS", "JOINT_FIELDS", "SUPERVISOR_FIELDS", "JOINTS", "struct_values",
           "without_unit"]

JOINTS = ("hip", "knee")  # index 0 and 1 of every per-joint C array


def without_unit(key: str) -> str:
    """The C name of a schema key: the key without its unit suffix (``k_fy_npm`` -> ``k_fy``)."""
    return key.rsplit("_", 1)[0]


def _c_name(key: str, info: FieldInfo) -> str:
    """A key with a unit loses its unit suffix; a dimensionless one ("1") or a flag keeps its name."""
    unit = (info.json_schema_extra or {}).get("unit")
    return without_unit(key) if unit not in (None, "1") else key


@dataclass(frozen=True)
class CField:
    """One C struct field and the schema key that fills it."""

    c_name: str               # in its struct: "k_fy", "mass_1", "q_ref[0]"
    path: tuple[str, ...]     # attributes from the config object the list is read from
    key: str                  # the key as a user writes it in its file: "leg.hip_segment.mass_kg"
    info: FieldInfo           # the schema's declaration
    group: str                # which check of lrt_controller_check it belongs to: leg, gains, ...

    @property
    def unit(self) -> str:
        return (self.info.json_schema_extra or {}).get("unit", "flag")

    def bounds(self) -> tuple[float, bool, float, bool]:
        """(low, low closed, high, high closed) from the schema's gt/ge/lt/le; a flag is [0, 1]."""
        if self.info.annotation is bool:
            return 0.0, True, 1.0, True
        lo, lo_closed, hi, hi_closed = -math.inf, True, math.inf, True
        for m in self.info.metadata:
            for attr, closed, is_low in (("gt", False, True), ("ge", True, True), ("lt", False, False),
                                         ("le", True, False)):
                if getattr(m, attr, None) is not None:
                    if is_low:
                        lo, lo_closed = float(getattr(m, attr)), closed
                    else:
                        hi, hi_closed = float(getattr(m, attr)), closed
        return lo, lo_closed, hi, hi_closed

    def value(self, cfg: BaseModel) -> float | int:
        """The field's value in cfg: a float, or an int where the C field is an integer (a count, a flag)."""
        obj: Any = cfg
        for part in self.path:
            obj = getattr(obj, part)
        return int(obj) if isinstance(obj, (bool, int)) else float(obj)


def _is_section(info: FieldInfo) -> bool:
    return isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel)


def _supervisor_fields() -> tuple[CField, ...]:
    return tuple(CField(_c_name(name, info), (name,), f"supervisor.{name}", info, "supervisor")
                 for name, info in SupervisorSettings.model_fields.items())


def _gain_fields() -> tuple[CField, ...]:
    return tuple(CField(without_unit(name), (name,), name, info, "gains")
                 for name, info in GainsConfig.model_fields.items())


def _leg_fields() -> tuple[CField, ...]:
    out = []
    for name, info in Leg.model_fields.items():
        if _is_section(info):  # hip_segment -> _1, knee_segment -> _2
            i = JOINTS.index(name.removesuffix("_segment")) + 1
            for sub, sub_info in info.annotation.model_fields.items():
                out.append(CField(f"{without_unit(sub)}_{i}", (name, sub), f"leg.{name}.{sub}", sub_info, "leg"))
        else:
            out.append(CField(without_unit(name), (name,), f"leg.{name}", info, "leg"))
    return tuple(out)


# lrt_controller's per-joint arrays and scalars, in struct order: (C name, key with {joint}, group).
_JOINT_RULES = (
    ("q_ref", "controller.reference_pose.{joint}_rad", "reference"),
    ("torque_limit", "torque_limits.{joint}_nm", "torque_limit"),
    ("joint_min", "joint_limits.{joint}_min_rad", "joint_limit"),
    ("joint_max", "joint_limits.{joint}_max_rad", "joint_limit"),
)
_SCALAR_RULES = (("singular_sin_min", "controller.singular_sin_min", "singular_guard"),)


def _info_at(model: type[BaseModel], path: tuple[str, ...]) -> FieldInfo:
    info = None
    for part in path:
        info = model.model_fields[part]
        model = info.annotation if _is_section(info) else model
    assert info is not None
    return info


def _joint_fields() -> tuple[CField, ...]:
    out = []
    for array, pattern, group in _JOINT_RULES:
        for j, joint in enumerate(JOINTS):
            key = pattern.format(joint=joint)
            path = tuple(key.split("."))
            out.append(CField(f"{array}[{j}]", path, key, _info_at(LanderConfig, path), group))
    for name, key, group in _SCALAR_RULES:
        path = tuple(key.split("."))
        out.append(CField(name, path, key, _info_at(LanderConfig, path), group))
    return tuple(out)


GAIN_FIELDS = _gain_fields()    # lrt_impedance_gains, from a GainsConfig
SUPERVISOR_FIELDS = _supervisor_fields()  # lrt_supervisor_config, from a SupervisorSettings
LEG_FIELDS = _leg_fields()      # lrt_leg_params, from a Leg
JOINT_FIELDS = _joint_fields()  # lrt_controller's arrays and guard, from a LanderConfig


def struct_values(fields: tuple[CField, ...], cfg: BaseModel) -> dict[str, Any]:
    """A cffi initializer of a struct from a config object: {field: value}, arrays as lists."""
    out: dict[str, Any] = {}
    for f in fields:
        name, _, index = f.c_name.partition("[")
        if index:
            out.setdefault(name, []).append(f.value(cfg))
        else:
            out[name] = f.value(cfg)
    return out
