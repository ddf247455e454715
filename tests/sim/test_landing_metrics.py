"""Every field of a landing kind's C metrics struct reaches its summary, or is named as state the
update keeps between ticks (``INTERNAL_METRICS``, each with why): the README's "add a metric"
recipe fails here until the new field is summarised. And the one path both kinds share
(firmware_sim/runs.py) gives what each kind's own code gave."""
from __future__ import annotations

import ast
import inspect
import math
import pathlib
from types import SimpleNamespace

import numpy as np
import pytest

from firmware_sim import runs
from firmware_sim.leg import landing as leg_landing
from firmware_sim.plant import ffi
from firmware_sim.tripod import landing as tripod_landing

ROOT = pathlib.Path(__file__).resolve().parents[2]
KINDS = [("lrt_sim_metrics", leg_landing), ("lrt_tripod_metrics", tripod_landing)]


def _read_keys(function) -> set[str]:
    """The string subscripts of the metrics dict in a function: metrics["x"] or m["x"]."""
    tree = ast.parse(inspect.getsource(function))
    return {node.slice.value for node in ast.walk(tree)
            if isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)
            and node.value.id in ("m", "metrics") and isinstance(node.slice, ast.Constant)
            and isinstance(node.slice.value, str)}


@pytest.mark.parametrize("struct, module", KINDS, ids=["leg", "tripod"])
def test_every_metric_reaches_the_summary_or_is_named_internal(struct, module):
    fields = [name for name, _ in ffi.typeof(struct).fields]
    assert set(module.INTERNAL_METRICS) <= set(fields), "an internal name that is no field of the struct"
    read = _read_keys(module.summarize) | _read_keys(module.escape_velocity)
    missing = [name for name in fields if name not in module.INTERNAL_METRICS and name not in read]
    assert not missing, (f"{struct} fields neither summarised by {module.__name__}.summarize nor named in "
                         f"INTERNAL_METRICS: {missing}")
    assert not read & set(module.INTERNAL_METRICS), "a field named internal is summarised"


@pytest.mark.parametrize("struct, module", KINDS, ids=["leg", "tripod"])
def test_the_metrics_dict_has_every_metric_and_no_internal_state(struct, module):
    m = ffi.new(f"{struct} *")
    out = module.metrics_dict(m[0])
    assert module.metrics_dict(m) == out  # the struct, or a pointer to it (the bus plant's LandingMetrics)
    fields = [name for name, _ in ffi.typeof(struct).fields]
    assert list(out) == [name for name in fields if name not in module.INTERNAL_METRICS]
    assert all(not isinstance(v, type(m)) for v in out.values())  # plain values and lists, not cdata


def test_series_of_gives_each_named_column_and_the_integer_ones_as_integers():
    log = np.arange(4 * leg_landing.N_COLUMNS, dtype=float).reshape(4, -1)
    series = leg_landing.series_of(log)
    assert list(series) == [name for name, _ in leg_landing.COLUMNS]
    for name, col in leg_landing.COLUMNS:
        np.testing.assert_array_equal(series[name], log[:, col])
        assert series[name].dtype == leg_landing.INTEGER_COLUMNS.get(name, np.float64)
    assert series["t_s"].base is None  # a copy: the log may be reused


@pytest.mark.parametrize("named, touched, expected", [
    ({}, True, (2.0, math.sqrt(2.0 * 1.5 * 2.0))),
    ({}, False, (math.nan, math.nan)),
    ({"fall_height_m": 0.5}, True, (0.5, math.sqrt(2.0 * 1.5 * 0.5))),
    ({"escape_velocity_mps": 0.7}, True, (2.0, 0.7)),
    ({}, True, None),  # a negative fall (the CoM rose to its touchdown): no escape velocity below zero
])
def test_escape_velocity_is_sqrt_2gh_unless_the_scenario_names_it(named, touched, expected):
    settings = SimpleNamespace(**{"fall_height_m": None, "escape_velocity_mps": None, **named})
    if expected is None:
        assert runs.escape_velocity(settings, 1.5, -0.1, True) == (-0.1, 0.0)
        return
    got = runs.escape_velocity(settings, 1.5, 2.0, touched)
    np.testing.assert_equal(got, expected)
