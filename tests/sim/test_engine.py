"""The fast engine (lrt_plant.h LRT_ENGINE_FAST, the default) against the fused one (LRT_ENGINE_FUSED,
bit for bit the engine before it): the same verdict and every metric within the tolerances of
firmware_sim.leg.landing.ENGINE_TOLERANCES (1 µm, 0.01 N·m, 0.01 N, 1 µm/s, 1 µs; counts equal), landing by
landing, over the Section 4 velocity sweep and a robustness sample with noisy, biased, delayed sensors;
and the tolerance check itself. benchmarks/engine_agreement.py runs the same comparison over the whole
Section 4 map and the robustness study (docs/benchmarks.md)."""
from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest

from firmware_sim.studies import robustness as rb
from firmware_sim.studies import sweep as sw
from firmware_sim.leg.landing import allocate_log, summaries_disagree
from firmware_sim.leg.simulate import EarlyVerdict, LockstepRun

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"


def fly(sc, early, fused):
    run = LockstepRun(sc, early, fused_engine=fused)
    log = allocate_log(sc)
    run.run(run.n_ticks, log)
    return log[:run.ticks], run.summary()


def assert_agree(sc, early=None):
    (fast_log, fast), (fused_log, fused) = fly(sc, early, False), fly(sc, early, True)
    assert fast["verdict"] == fused["verdict"]
    assert summaries_disagree(fast, fused) == []
    assert fast_log.shape == fused_log.shape
    # Not the same bits (the engines differ), but the same landing: the body within 1 µm all along.
    assert not np.array_equal(fast_log, fused_log)
    assert np.max(np.abs(fast_log[:, 1] - fused_log[:, 1])) < 1e-6


def test_the_sweeps_landings_agree_in_both_engines():
    sweep = sw.load_sweep(CONFIGS / "sweeps" / "case_a_velocities.yaml")
    c = sweep.config
    early = EarlyVerdict(c.fall_height_m, c.criteria.max_foot_lift_m, c.criteria.max_body_rise_m, c.settle_hold_s)
    for _, v, g in sweep.points():
        assert_agree(sw.landing_scenario(sweep, v, g), early)


@pytest.mark.parametrize("candidate", ["case_a", "case_b"])
def test_robustness_draws_agree_in_both_engines(candidate):
    study = rb.load_study(CONFIGS / "robustness" / "case_a.yaml").with_draws(samples=24)
    for d in range(24):
        sc = rb.landing_scenario(study, study.sample(d), study.candidates[candidate], int(study.sensor_seeds[d]))
        assert_agree(sc.with_duration(min(sc.scenario.duration_s, 4.0)))


def test_summaries_disagree_names_each_key_beyond_its_tolerance():
    a = {"verdict": "soft", "liftoffs": 1, "max_foot_lift_m": 0.01, "peak_tau_knee_nm": 800.0,
         "touchdown_time_s": 0.02, "first_fault_time_s": math.nan, "final_foot_down": True}
    assert summaries_disagree(a, dict(a)) == []
    within = {**a, "max_foot_lift_m": 0.01 + 0.9e-6, "peak_tau_knee_nm": 800.009, "touchdown_time_s": 0.02 + 0.9e-6}
    assert summaries_disagree(a, within) == []
    beyond = {**a, "max_foot_lift_m": 0.01 + 1.1e-6, "peak_tau_knee_nm": 800.011, "liftoffs": 2,
              "verdict": "bounce", "first_fault_time_s": 1.0}
    keys = [d.split(":")[0] for d in summaries_disagree(a, beyond)]
    assert keys == ["first_fault_time_s", "liftoffs", "max_foot_lift_m", "peak_tau_knee_nm", "verdict"]


@pytest.mark.parametrize("fused", [False, True])
def test_the_states_carried_sines_and_cosines_stay_libms(fused):
    """lrt_plant_state.trig, carried from tick to tick: the fused engine's is libm's of q to the bit;
    the fast engine's turned ones drift by ulps and are computed anew every LRT_PLANT_TRIG_RESYNC_TICKS."""
    sweep = sw.load_sweep(CONFIGS / "sweeps" / "case_a_velocities.yaml")
    run = LockstepRun(sw.landing_scenario(sweep, -0.9, sweep.gain_sets()[0]), fused_engine=fused)
    worst = 0.0
    while run.ticks < 3000:
        run.run(37)
        p = run._state.plant
        q1, q2 = p.q[1], p.q[2]
        t = p.trig
        exact = [math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2), math.sin(q1 + q2), math.cos(q1 + q2)]
        got = [t.s1, t.c1, t.s2, t.c2, t.s12, t.c12]
        if fused:
            assert got == exact
        worst = max(worst, max(abs(a - b) for a, b in zip(got, exact)))
        assert p.trig_age <= 100
    assert worst < 1e-13
