"""The tripod's fast engine (lrt_tripod_params.engine LRT_ENGINE_FAST, the default) against its fused
one (LRT_ENGINE_FUSED, bit for bit the engine before it): the same verdict and every metric within
firmware_sim.tripod.landing.TRIPOD_ENGINE_TOLERANCES, landing by landing, over envelope points and
robustness draws; the carried sines and cosines; the tolerance check itself.
benchmarks/tripod_engine_agreement.py runs the same comparison over both envelopes and the
robustness study, against the fused engine's own one-ulp sensitivity (docs/tripod.md, "Two engines")."""
from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from firmware_sim.studies import envelope as ts
from firmware_sim.studies import tripod_robustness as tr
from firmware_sim.tripod.landing import N_COLUMNS, TripodEarlyVerdict, TripodRun, tripod_summaries_disagree

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"


def fly(sc, early, fused):
    run = TripodRun(sc, early, fused_engine=fused)
    log = np.empty((run.n_ticks, N_COLUMNS))
    run.run(run.n_ticks, log)
    return log[:run.ticks], run.summary()


def assert_agree(sc, early=None):
    (fast_log, fast), (fused_log, fused) = fly(sc, early, False), fly(sc, early, True)
    assert fast["verdict"] == fused["verdict"]
    assert tripod_summaries_disagree(fast, fused) == []
    assert fast_log.shape == fused_log.shape
    # Not the same bits (the engines differ), but the same landing: the body within 1 µm all along.
    assert not np.array_equal(fast_log, fused_log)
    assert np.max(np.abs(fast_log[:, 1:4] - fused_log[:, 1:4])) < 1e-6


@pytest.mark.parametrize("name, points", [("tripod_tilt_envelope.yaml", (0, 40, 97, 150, 194)),
                                          ("tripod_sideways_envelope.yaml", (3, 52, 104))])
def test_envelope_landings_agree_in_both_engines(name, points):
    env = ts.load_envelope(CONFIGS / "sweeps" / name)
    early = TripodEarlyVerdict(env.config.settle_hold_s) if env.config.early_verdict else None
    grid = env.points()
    for i in points:
        _, x, y = grid[i]
        sc = ts.point_scenario(env, x, y)
        assert_agree(sc.with_duration(min(sc.scenario.duration_s, 3.0)), early)


def test_robustness_draws_agree_in_both_engines():
    study = tr.load_study(CONFIGS / "robustness" / "tripod_case_a.yaml").with_draws(samples=6)
    for d in range(6):
        sc = tr.landing_scenario(study, study.sample(d), study.candidates["case_a"], int(study.sensor_seeds[d]))
        assert_agree(sc.with_duration(min(sc.scenario.duration_s, 2.0)))


@pytest.mark.parametrize("fused", [False, True])
def test_the_states_carried_sines_and_cosines_stay_libms(fused):
    """lrt_tripod_state.trig, carried from tick to tick by the fast engine: turned, they drift by ulps
    from libm's of q and are computed anew every LRT_PLANT_TRIG_RESYNC_TICKS advances. The fused
    engine leaves them libm's of q after every advance (so the fast one may take its state over)."""
    env = ts.load_envelope(CONFIGS / "sweeps" / "tripod_tilt_envelope.yaml")
    _, x, y = env.points()[97]
    run = TripodRun(ts.point_scenario(env, x, y), fused_engine=fused)
    worst, ages = 0.0, set()
    while run.ticks < 3000:
        run.run(37)
        p = run._state.plant
        ages.add(p.trig_age)
        for i in range(3):
            q1, q2 = p.q[2 * i], p.q[2 * i + 1]
            t = p.trig[i]
            exact = [math.sin(q1), math.cos(q1), math.sin(q1 + q2), math.cos(q1 + q2)]
            worst = max(worst, max(abs(a - b) for a, b in zip([t.s1, t.c1, t.s12, t.c12], exact)))
    if fused:
        assert worst == 0.0 and ages == {0}
    else:
        assert 0.0 < worst < 1e-13   # turned, not libm's, and close to them
        assert max(ages) <= 100 and len(ages) > 50


def test_tripod_summaries_disagree_names_each_foots_key_beyond_its_tolerance():
    a = {"verdict": "soft", "liftoffs": [0, 1, 0], "max_foot_lift_m": [0.01, 0.02, 0.03], "final_tilt_deg": 1.0,
         "final_attitude": [1.0, 0.0, 0.0, 0.0], "final_rate_radps": 0.001}
    assert tripod_summaries_disagree(a, dict(a)) == []
    within = {**a, "max_foot_lift_m": [0.01, 0.02 + 0.9e-6, 0.03], "final_tilt_deg": 1.0 + 0.9e-4,
              "final_attitude": [1.0, 0.9e-6, 0.0, 0.0], "final_rate_radps": 0.001 + 0.9e-6}
    assert tripod_summaries_disagree(a, within) == []
    beyond = {**a, "max_foot_lift_m": [0.01, 0.02, 0.03 + 1.1e-6], "liftoffs": [0, 2, 0], "final_tilt_deg": 1.00011,
              "final_attitude": [1.0, 0.0, 1.1e-6, 0.0]}
    keys = [d.split(":")[0] for d in tripod_summaries_disagree(a, beyond)]
    assert keys == ["final[2]_attitude", "final_tilt_deg", "liftoffs[1]", "max_foot_lift[2]_m"]
