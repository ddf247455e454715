"""The fused engine (lrt_plant.c's acceleration_fused, lrt_sim.c's tick_kinematics, the core's
lrt_law_terms_eval) gives the same doubles as the reference one: every logged value of every tick,
bit for bit, over the Section 4 sweep and a robustness sample with noisy, biased, delayed sensors."""
from __future__ import annotations

import pathlib

import numpy as np
import pytest

from firmware_sim import robustness as rb
from firmware_sim import sweep as sw
from firmware_sim.landing import allocate_log
from firmware_sim.simulate import EarlyVerdict, LockstepRun

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"


def logs(sc, early=None):
    out = []
    for reference in (False, True):
        run = LockstepRun(sc, early, reference_engine=reference)
        log = allocate_log(sc)
        run.run(run.n_ticks, log)
        out.append((log[:run.ticks], run.summary()))
    return out


def assert_same(sc, early=None):
    (fused, a), (reference, b) = logs(sc, early)
    assert fused.shape == reference.shape and np.array_equal(fused, reference, equal_nan=True)
    assert a["verdict"] == b["verdict"]


def test_the_sweeps_landings_are_the_same_bits_in_both_engines():
    sweep = sw.load_sweep(CONFIGS / "sweeps" / "case_a_velocities.yaml")
    c = sweep.config
    early = EarlyVerdict(c.fall_height_m, c.criteria.max_foot_lift_m, c.criteria.max_body_rise_m, c.settle_hold_s)
    for _, v, g in sweep.points():
        assert_same(sw.landing_scenario(sweep, v, g), early)


@pytest.mark.parametrize("candidate", ["case_a", "case_b"])
def test_robustness_draws_are_the_same_bits_in_both_engines(candidate):
    study = rb.load_study(CONFIGS / "robustness" / "case_a.yaml").with_draws(samples=24)
    for d in range(24):
        sc = rb.landing_scenario(study, study.sample(d), study.candidates[candidate], int(study.sensor_seeds[d]))
        assert_same(sc.with_duration(min(sc.scenario.duration_s, 4.0)))
