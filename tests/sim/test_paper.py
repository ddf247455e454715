"""The paper's results (Section 5 and 6), reproduced by the lockstep simulation.

docs/paper-comparison.md sets each number beside the paper's, with the command behind it.
"""
from __future__ import annotations

import math

import pytest

PAPER_TOUCHDOWN_S = 24.29
PAPER_PEAK_HIP_NM = 486.0
PAPER_PEAK_KNEE_NM = 875.5


def test_case_a_lands_softly(landing):
    s = landing("case_a").summary
    assert s["verdict"] == "soft"
    assert s["touchdown_time_s"] == pytest.approx(PAPER_TOUCHDOWN_S, abs=0.01)
    # Paper: the main mass is not lifted; the foot rebounds "some millimetres" and stays down
    # (our literal Kelvin-Voigt contact: a few centimetres, docs/model.md §7).
    assert s["max_body_rebound_m"] < 0.05
    assert 0.001 < s["max_foot_lift_m"] < 0.05
    assert s["liftoffs"] == 1
    # Paper: stabilised about 40 s after the first impact.
    assert s["settle_time_s"] < 40.0
    assert s["final_foot_down"] and s["final_body_speed_mps"] < 1e-3
    # Paper, Figure 6a: slip below 2 mm.
    assert s["max_slip_m"] < 2e-3


def test_case_a_descent_velocity_at_touchdown(landing):
    """Released at 10.85 m with -0.4 m/s, the body arrives at -0.4243 m/s (sqrt(v0^2 + 2 g H))."""
    s = landing("case_a").summary
    h = s["release_height_m"] - s["touchdown_body_height_m"]
    assert s["descent_velocity_mps"] == pytest.approx(-math.sqrt(0.4**2 + 2 * 0.001 * h), abs=2e-5)
    assert s["descent_velocity_mps"] == pytest.approx(-0.4243, abs=1e-4)


def test_case_a_peak_torques_beside_the_papers(landing):
    s = landing("case_a").summary
    assert s["peak_tau_hip_nm"] == pytest.approx(PAPER_PEAK_HIP_NM, rel=0.10)
    assert s["peak_tau_knee_nm"] == pytest.approx(PAPER_PEAK_KNEE_NM, rel=0.10)
    # The Kelvin-Voigt force jumps to b_i v at contact, so the peaks are at the touchdown tick,
    # not ~1 s later as in the paper (docs/model.md §7; docs/paper-comparison.md).
    assert s["peak_tau_hip_time_s"] == s["touchdown_tick_time_s"]
    assert s["peak_tau_knee_time_s"] == s["touchdown_tick_time_s"]
    assert s["saturated_ticks"] == 0  # the default limits do not bind


def test_case_b_escapes(landing):
    s = landing("case_b").summary
    assert s["verdict"] == "escape"
    assert s["touchdown_time_s"] == pytest.approx(PAPER_TOUCHDOWN_S, abs=0.01)
    assert s["max_airborne_com_velocity_mps"] > s["escape_velocity_mps"]
    assert not s["final_foot_down"] and s["final_body_height_m"] > 10.85


def test_short_drop_foot_in_the_air_from_half_a_second_to_17_7_s(landing):
    """The Gazebo drop of Section 6 with Case A: the foot rebounds once and is back at 17.7 s."""
    s = landing("short_drop_case_a").summary
    assert s["verdict"] == "soft"
    assert s["touchdown_time_s"] == pytest.approx(0.01 / 0.4243, abs=0.002)
    assert s["first_liftoff_time_s"] == pytest.approx(0.5, abs=0.05)
    assert s["last_touchdown_time_s"] == pytest.approx(17.7, abs=0.2)
    assert s["escape_velocity_mps"] == pytest.approx(math.sqrt(2 * 0.001 * 10.0))


def test_short_drop_case_b_escapes(scenario):
    from firmware_sim.leg.simulate import simulate
    from lander_rt import config

    sc = scenario("short_drop_case_a")
    gains_b = config.load_gains(sc.path.parent.parent / "gains" / "case_b.yaml")
    s = simulate(sc.with_overrides(gains=gains_b, duration_s=20.0)).summary
    assert s["verdict"] == "escape"


def test_paper_literal_sign_does_not_land_case_a(scenario):
    """docs/model.md §5: with the printed -f_ex,y the Case A leg extends under load."""
    from firmware_sim.leg.simulate import simulate
    from lander_rt import config

    sc = scenario("short_drop_case_a")
    data = sc.lander.model_dump()
    data["controller"]["force_convention"] = "paper_literal"
    literal = type(sc)(sc.path, sc.scenario, config.LanderConfig.model_validate(data), sc.gains, sc.ground)
    s = simulate(literal.with_overrides(duration_s=20.0)).summary
    assert s["verdict"] != "soft"
