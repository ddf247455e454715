"""Directions of a tripod landing: a tilt toward any leg or gap (or an azimuth), a drift and a
downhill slope toward any azimuth (issue 22). The named foot or feet touch first, and a landing
turned by 120 degrees is the same landing with the legs relabelled."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest

from firmware_sim.tripod.landing import LEG_COLUMNS, simulate_tripod
from firmware_sim.tripod.scenario import load_tripod_scenario

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
ROBUSTNESS = SCENARIOS.parent / "robustness"
_cache: dict = {}


def fly(duration_s: float = 3.0, **changes):
    key = (duration_s, repr(sorted(changes.items())))
    if key not in _cache:
        sc = load_tripod_scenario(SCENARIOS / "tripod_tilt10.yaml").with_overrides(duration_s=duration_s, **changes)
        _cache[key] = simulate_tripod(sc)
    return _cache[key]


@pytest.mark.parametrize("direction, first", [("leg0", {0}), ("leg1", {1}), ("leg2", {2}),
                                              ("gap01", {0, 1}), ("gap12", {1, 2}), ("gap20", {2, 0}),
                                              (240.0, {2}), (300.0, {2, 0})])
def test_the_named_foot_or_feet_touch_first(direction, first):
    s = fly(initial={"tilt_toward": direction}).summary
    t = s["foot_touchdown_time_s"]
    assert {k for k in range(3) if t[k] <= min(t) + 1e-6} == first, t
    assert s["first_leg_down"] in first
    assert all(t[k] > min(t) + 1e-3 for k in set(range(3)) - first)  # the others later, not by rounding


# Columns that do not change when the whole landing turns about the vertical (the world's x and z do).
TURNING = {"foot_x_m", "foot_z_m"}


@pytest.mark.parametrize("base, turned", [
    ({"initial": {"tilt_toward": "leg0"}}, {"initial": {"tilt_toward": "leg1"}}),
    ({"initial": {"tilt_toward": "gap12"}}, {"initial": {"tilt_toward": "gap20"}}),
    ({"initial": {"tilt_deg": 0.0, "sideways_velocity_mps": 0.05}},
     {"initial": {"tilt_deg": 0.0, "sideways_velocity_mps": 0.05, "sideways_azimuth_deg": 120.0}}),
    ({"initial": {"tilt_deg": 0.0}, "slope_deg": 10.0}, {"initial": {"tilt_deg": 0.0}, "slope_deg": 10.0,
                                                         "slope_azimuth_deg": 120.0}),
], ids=["tilt_leg", "tilt_gap", "drift", "slope"])
def test_a_landing_turned_by_120_degrees_is_the_same_landing_with_the_legs_relabelled(base, turned):
    a, b = fly(**base).series, fly(**turned).series
    for k in range(3):  # turned by +120 degrees: leg k's part is played by leg k + 1
        for column, _ in LEG_COLUMNS:
            if column in TURNING:
                continue
            x, y = a[f"leg{k}_{column}"].astype(float), b[f"leg{(k + 1) % 3}_{column}"].astype(float)
            assert np.abs(x - y).max() <= 1e-9 * max(1.0, float(np.abs(x).max())), (k, column)
    for column in ("body_y_m", "com_y_m", "com_vy_mps"):
        x, y = a[column].astype(float), b[column].astype(float)
        assert np.abs(x - y).max() <= 1e-9 * max(1.0, float(np.abs(x).max())), column
    # The tilt from the ground's normal is an acos: near the normal (1e-4 rad at the end on a slope) it
    # multiplies the body axis's rounding by 1/sin(tilt). Its cosine, the axis on the normal, is compared.
    x, y = np.cos(a["tilt_rad"].astype(float)), np.cos(b["tilt_rad"].astype(float))
    assert np.abs(x - y).max() <= 1e-9
    horizontal = np.hypot(a["com_x_m"].astype(float), a["com_z_m"].astype(float))
    assert np.abs(horizontal - np.hypot(b["com_x_m"].astype(float), b["com_z_m"].astype(float))).max() <= 1e-9


def test_the_old_two_directions_fly_as_before_to_the_bit():
    """leg0 and gap12 as names and as azimuths (0, 180) are one attitude, bit for bit."""
    for name, azimuth in (("leg0", 0.0), ("gap12", 180.0)):
        a, b = fly(1.0, initial={"tilt_toward": name}), fly(1.0, initial={"tilt_toward": azimuth})
        assert np.array_equal(a.log, b.log) if hasattr(a, "log") else all(
            np.array_equal(a.series[c], b.series[c]) for c in a.series)


def test_an_envelope_sweeps_a_direction_and_each_point_is_that_scenario(tmp_path):
    from firmware_sim.studies.envelope import load_envelope, point_scenario
    from firmware_sim.tripod.scenario import tilt_attitude

    path = tmp_path / "around.yaml"
    path.write_text(f"tripod_scenario: {SCENARIOS / 'tripod_tilt10.yaml'}\n"
                    "x: {key: tilt_azimuth_deg, values: [0.0, 120.0, 200.0]}\n"
                    "y: {key: slope_azimuth_deg, values: [0.0, 240.0]}\nafter_touchdown_s: 1.0\n")
    env = load_envelope(path)
    point = point_scenario(env, 120.0, 240.0)
    assert point.attitude() == tilt_attitude(10.0, "leg1") and point.scenario.slope_azimuth_deg == 240.0
    path.write_text(path.read_text().replace("200.0", "400.0"))
    with pytest.raises(Exception, match="400"):
        load_envelope(path)


@pytest.mark.parametrize("value, said", [("leg3", "is not one of 'leg0', 'gap01'"), (400, "value 400 is not allowed"),
                                         ([1], "value [1] is not allowed")])
def test_a_direction_that_is_none_names_the_key_and_what_it_may_be(value, said):
    from lander_rt.config import ConfigError

    with pytest.raises(ConfigError) as err:
        load_tripod_scenario(SCENARIOS / "tripod_tilt10.yaml").with_overrides(initial={"tilt_toward": value})
    text = str(err.value)
    assert "initial.tilt_toward" in text and said in text and "[0, 360]" in text


def test_a_tripod_study_draws_directions_without_changing_its_other_draws(tmp_path):
    """The directions are drawn from a stream of their own: a study that adds them keeps every other
    quantity's draws, and each landing tilts, drifts and slopes toward its drawn azimuths."""
    import yaml

    from firmware_sim.studies import tripod_robustness as trb
    from firmware_sim.tripod.scenario import tilt_attitude

    shipped = ROBUSTNESS / "tripod_case_a.yaml"
    data = yaml.safe_load(shipped.read_text())
    data["tripod_scenario"] = str((shipped.parent / data["tripod_scenario"]).resolve())
    data["candidates"] = {k: str((shipped.parent / v).resolve()) for k, v in data["candidates"].items()}
    for key in trb.DIRECTION_KEYS:
        data["uncertainty"][key] = {"family": "uniform", "low": 0.0, "high": 360.0}
    path = tmp_path / "around.yaml"
    path.write_text(yaml.safe_dump(data))
    before, after = trb.load_study(shipped), trb.load_study(path)
    for key in before.draws:
        if key not in trb.DIRECTION_KEYS:
            assert np.array_equal(before.draws[key], after.draws[key]), key
    p = after.sample(7)
    assert len({p[k] for k in trb.DIRECTION_KEYS}) == 3 and all(0.0 <= p[k] <= 360.0 for k in trb.DIRECTION_KEYS)
    sc = trb.landing_scenario(after, p, after.candidates["case_a"], int(after.sensor_seeds[7]))
    assert sc.attitude() == tilt_attitude(p["tilt_deg"], p["tilt_azimuth_deg"])
    assert sc.scenario.slope_azimuth_deg == p["slope_azimuth_deg"]
    assert sc.scenario.initial.sideways_azimuth_deg == p["sideways_azimuth_deg"]
