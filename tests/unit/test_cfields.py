"""One declaration per fact: the C structs and the schema name the same fields, by the stated rules.

The C structs are the flight truth, the schema carries units, bounds and meanings, and
lander_rt/cfields.py states the rules between them. Here: the same fields in the same order,
every key named by the rule, the committed bounds header regenerated from the schema, and the
C core's configure-time check applying exactly the schema's bounds.
"""
from __future__ import annotations

import math
import pathlib

import pytest
from hypothesis import given

from lander_rt import c_headers
from lander_rt.cfields import GAIN_FIELDS, JOINT_FIELDS, JOINTS, LEG_FIELDS
from lander_rt.config import GainsConfig, Leg
from lander_rt.core import Controller, ffi, gains_crc32, lib
from strategies import gains

ROOT = pathlib.Path(__file__).resolve().parents[2]
# The unit suffix each key carries (the last _word of the key).
UNIT_SUFFIX = {"kg": "kg", "N s/m": "nspm", "N/m": "npm", "m": "m", "kg m^2": "kgm2", "m/s^2": "mps2", "N": "n",
               "N m": "nm", "rad": "rad", "rad/s": "radps", "m/s": "mps", "s": "s", "1/s": "hz"}


def c_fields(ctype: str) -> list[tuple[str, str]]:
    return [(name, f.type.cname) for name, f in ffi.typeof(ctype).fields]


def test_gains_struct_and_schema_list_the_same_fields_in_the_same_order():
    assert [name for name, _ in c_fields("lrt_impedance_gains")] == [f.c_name for f in GAIN_FIELDS]
    assert [f.key for f in GAIN_FIELDS] == list(GainsConfig.model_fields)
    # Every gain is a double: lrt_gains_crc32 reads the struct as an array of them.
    assert {cname for _, cname in c_fields("lrt_impedance_gains")} == {"double"}
    for f in GAIN_FIELDS:  # the rule: k_fy <-> k_fy_npm
        assert f.key == f"{f.c_name}_{UNIT_SUFFIX[f.unit]}", f.key


def test_leg_struct_and_schema_list_the_same_fields_in_the_same_order():
    assert [name for name, _ in c_fields("lrt_leg_params")] == [f.c_name for f in LEG_FIELDS]
    assert {cname for _, cname in c_fields("lrt_leg_params")} == {"double"}
    segment_keys = list(Leg.model_fields["hip_segment"].annotation.model_fields)
    expected = (["body_mass_kg"] + [f"hip_segment.{k}" for k in segment_keys]
                + [f"knee_segment.{k}" for k in segment_keys] + ["gravity_mps2"])
    assert [f.key for f in LEG_FIELDS] == [f"leg.{k}" for k in expected]
    for f in LEG_FIELDS:  # mass_1 <-> leg.hip_segment.mass_kg, body_mass <-> leg.body_mass_kg
        quantity, _, i = f.c_name.rpartition("_")
        if i in ("1", "2"):
            assert f.key == f"leg.{JOINTS[int(i) - 1]}_segment.{quantity}_{UNIT_SUFFIX[f.unit]}", f.key
        else:
            assert f.key == f"leg.{f.c_name}_{UNIT_SUFFIX[f.unit]}", f.key


def test_controller_struct_is_the_leg_the_gains_and_the_joint_fields():
    arrays = list(dict.fromkeys(f.c_name.partition("[")[0] for f in JOINT_FIELDS))
    assert [name for name, _ in c_fields("lrt_controller")] == ["leg", "gains", *arrays, "force_convention"]
    struct = dict(ffi.typeof("lrt_controller").fields)
    for f in JOINT_FIELDS:
        name, _, index = f.c_name.partition("[")
        if index:  # q_ref[1] <-> controller.reference_pose.knee_rad
            assert struct[name].type.length == len(JOINTS) and JOINTS[int(index[0])] in f.key


def test_committed_bounds_header_is_generated_from_the_schema():
    """csrc/lrt_bounds.h is current (regenerate: python -m lander_rt.c_headers csrc/lrt_bounds.h)."""
    assert (ROOT / "csrc" / "lrt_bounds.h").read_text() == c_headers.bounds_header()


def _outside(lo: float, lo_closed: bool, hi: float, hi_closed: bool) -> list[float]:
    below = math.nextafter(lo, -math.inf) if lo_closed else lo
    above = math.nextafter(hi, math.inf) if hi_closed else hi
    return [below, above, math.nan]


def _set(c, c_name: str, value: float) -> None:
    path, _, index = c_name.partition("[")
    *parents, leaf = path.split(".")
    target = c
    for part in parents:
        target = getattr(target, part)
    if index:
        getattr(target, leaf)[int(index[0])] = value
    else:
        setattr(target, leaf, value)


FIELDS = ([("leg." + f.c_name, f) for f in LEG_FIELDS] + [("gains." + f.c_name, f) for f in GAIN_FIELDS]
          + [(f.c_name, f) for f in JOINT_FIELDS])


@pytest.mark.parametrize("c_name, field", FIELDS, ids=[name for name, _ in FIELDS])
def test_c_check_applies_the_schemas_bounds(lander, case_a, c_name, field):
    """Just outside each bound of the schema (and NaN), lrt_controller_check refuses the field's group."""
    good = Controller(lander, case_a)._c
    code = getattr(lib, f"LRT_CONFIG_BAD_{field.group.upper()}")
    for value in _outside(*field.bounds()):
        c = ffi.new("lrt_controller *", good[0])
        _set(c, c_name, value)
        assert lib.lrt_controller_check(c) == code, (c_name, value)
    if field.group in ("leg", "gains"):  # no rule between fields: each bound itself is allowed
        lo, lo_closed, hi, hi_closed = field.bounds()
        for value, closed in ((lo, lo_closed), (hi, hi_closed)):
            c = ffi.new("lrt_controller *", good[0])
            _set(c, c_name, value if closed else (math.nextafter(value, hi) if value == lo else math.nextafter(value, lo)))
            assert lib.lrt_controller_check(c) == lib.LRT_CONFIG_OK, (c_name, value)


@given(g=gains())
def test_gain_table_crc_of_python_and_c_agree(g):
    assert c_headers.gains_crc32(g) == gains_crc32(g)
