"""The impedance law of Eqs. (9)-(14) in the C core: reference, closed loop, guards."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import reference
from lander_rt import config
from lander_rt.cfields import GAIN_FIELDS
from lander_rt.core import Controller, LegModel, Status
from strategies import angles, forces, gains, knee_regular, legs, positive, rates

BIG = 1e6  # N m: torque limits that do not bind


def lander_with(lander, *, leg=None, torque_nm=BIG, sin_min=0.05, convention=None, ref=None):
    """A copy of the paper's lander config with some fields replaced (validated again)."""
    data = lander.model_dump()
    if leg is not None:
        data["leg"] = leg.model_dump()
    data["torque_limits"] = {"hip_nm": torque_nm, "knee_nm": torque_nm}
    data["controller"]["singular_sin_min"] = sin_min
    if convention is not None:
        data["controller"]["force_convention"] = convention
    if ref is not None:
        data["controller"]["reference_pose"] = {"hip_rad": ref[0], "knee_rad": ref[1]}
        data["joint_limits"] = {"hip_min_rad": -math.pi, "hip_max_rad": math.pi,
                                "knee_min_rad": -math.pi, "knee_max_rad": math.pi}
    return config.LanderConfig.model_validate(data)


def gains_dict(g: config.GainsConfig) -> dict:
    """The gains by their C names, as the numpy reference takes them."""
    return {f.c_name: f.value(g) for f in GAIN_FIELDS}


SIGN = {"compress_under_load": 1.0, "paper_literal": -1.0}


@given(leg=legs(), g=gains(), ref=st.tuples(angles, angles), q1=angles, q2=knee_regular,
       dq=st.tuples(rates, rates), f=st.tuples(forces, forces),
       convention=st.sampled_from(["compress_under_load", "paper_literal"]))
def test_torque_equals_numpy_reference(lander, leg, g, ref, q1, q2, dq, f, convention):
    cfg = lander_with(lander, leg=leg, convention=convention, ref=ref)
    ctl = Controller(cfg, g)
    out = ctl.evaluate((q1, q2), dq, f)
    tau, tau_demand, qdd, near = reference.impedance_torque(
        reference.Leg.from_config(leg), gains_dict(g), ref, (q1, q2), dq, f,
        force_sign=SIGN[convention], torque_limit=(BIG, BIG), singular_sin_min=0.05)
    saturated = bool(np.any(np.abs(tau_demand) > BIG))
    assert not near
    assert out["status"] == (Status.TORQUE_SATURATED if saturated else Status.OK)
    scale = 1.0 + np.abs(tau_demand).max()
    np.testing.assert_allclose(out["tau_demand"], tau_demand, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(out["tau"], tau, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(out["qdd_desired"], qdd, rtol=1e-9, atol=1e-9 * (1 + np.abs(qdd).max()))


def filter_balance(g, axis: str, state: dict[str, float]) -> float:
    """Eq. (9)'s left side on one axis, m x~'' + b x~' + k x~, gain by gain as the schema names them
    (m_fx_kg: the mass on x, ...): a gain of a kind Eq. (9) has no term for fails here by name."""
    import re

    total = 0.0
    for name in type(g).model_fields:
        m = re.fullmatch(r"([mbk])_f([xy])_[a-z]+", name)
        assert m, f"gain {name}: not a term of Eq. (9) this test knows (m, b or k on x or y): spell out its term"
        if m.group(2) == axis:
            total += getattr(g, name) * state[m.group(1)]
    return total


@given(g=gains(), ref=st.tuples(angles, angles), q1=angles, q2=knee_regular, dq=st.tuples(rates, rates),
       yb=positive(-5, 20), dyb=positive(-2, 2), f=st.tuples(forces, forces),
       convention=st.sampled_from(["compress_under_load", "paper_literal"]))
def test_closed_loop_foot_follows_impedance_filter(lander, g, ref, q1, q2, dq, yb, dyb, f, convention):
    """The core's torque applied to Eq. (1) makes (x~, y~) obey Eq. (9) to rounding."""
    cfg = lander_with(lander, convention=convention, ref=ref)
    ctl = Controller(cfg, g)
    model = LegModel(cfg.leg)
    r = ctl.torque(q1, q2, dq[0], dq[1], f[0], f[1])
    assume(r.status == Status.OK)  # unsaturated: the filter is exact only then
    q, dqf = np.array([yb, q1, q2]), np.array([dyb, dq[0], dq[1]])
    M, C, JT = model.mass_matrix(q), model.bias_vector(q, dqf), model.contact_jacobian_t(q)
    qdd = np.linalg.solve(M, np.array([0.0, r.tau_hip, r.tau_knee]) + JT @ np.array(f) - C)  # Eq. (1)
    fk = model.foot_kinematics(ref, (q1, q2), dq)
    xdd, ydd = fk.a @ qdd[1:] + fk.n  # Eq. (12)
    s = SIGN[convention]
    state = {"x": {"m": xdd, "b": fk.dx_rel, "k": fk.x_rel}, "y": {"m": ydd, "b": fk.dy_rel, "k": fk.y_rel}}
    res_x = filter_balance(g, "x", state["x"])
    res_y = filter_balance(g, "y", state["y"]) - s * f[0]
    # Rounding: relative to the largest term that enters the balance.
    terms = [abs(r.tau_hip), abs(r.tau_knee), *np.abs(JT @ np.array(f)), *np.abs(C)]
    tol = 1e-9 * (1.0 + max(terms)) * max(g.m_fx_kg, g.m_fy_kg)
    assert abs(res_x) < tol
    assert abs(res_y) < tol


def test_touchdown_torques_of_case_a_near_paper_peak(lander, case_a):
    """At the reference pose, at rest, with the KV touchdown force b_i v = 1000 * 0.4243 N."""
    ctl = Controller(lander, case_a)
    r = ctl.torque(*ctl.reference_pose, 0.0, 0.0, 424.3, 0.0)
    assert r.status == Status.OK
    # Paper, Figure 7: peaks 486 N m (hip) and 875.5 N m (knee); the law alone, before the
    # leg moves, gives values of that size; tests/sim/test_paper.py compares the simulated peaks.
    assert 400.0 < r.tau_hip < 600.0
    assert 700.0 < r.tau_knee < 1000.0


def test_force_conventions_differ_only_in_filter_sign(lander, case_a):
    """docs/model.md §5: flipping the convention flips only the force term of Eq. (13)."""
    compress = Controller(lander_with(lander, convention="compress_under_load"), case_a)
    literal = Controller(lander_with(lander, convention="paper_literal"), case_a)
    args = (0.6, 0.9, 0.2, -0.1)
    a0, b0 = compress.evaluate(args[:2], args[2:], (0.0, 30.0)), literal.evaluate(args[:2], args[2:], (0.0, 30.0))
    np.testing.assert_allclose(a0["tau"], b0["tau"], rtol=1e-15)  # no normal force: identical
    f = 300.0
    a1 = compress.evaluate(args[:2], args[2:], (f, 30.0))
    b1 = literal.evaluate(args[:2], args[2:], (f, 30.0))
    # The two differ by M_g A^-1 [0, 2f]: symmetric about the force-free torque plus -J_g^T f.
    model = LegModel(lander.leg)
    gd = model.generalized_dynamics(args[:2], args[2:])
    fk = model.foot_kinematics(compress.reference_pose, args[:2], args[2:])
    A = np.diag([case_a.m_fx_kg, case_a.m_fy_kg]) @ fk.a
    np.testing.assert_allclose(a1["tau"] - b1["tau"], gd.mass @ np.linalg.solve(A, [0.0, 2 * f]), rtol=1e-10)
    # Compress-under-load: the vertical filter is pushed toward y~ > 0 (a shorter leg).
    assert (a1["qdd_desired"] - a0["qdd_desired"]) @ fk.a[1] * case_a.m_fy_kg == pytest.approx(f, rel=1e-9)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("slot", range(6))
def test_non_finite_input_gives_status_and_zero_torque(lander, case_a, bad, slot):
    ctl = Controller(lander, case_a)
    args = [0.7, 0.7, 0.1, -0.1, 300.0, 5.0]
    args[slot] = bad
    out = ctl.evaluate(args[:2], args[2:4], args[4:])
    assert out["status"] & Status.NONFINITE_INPUT
    assert np.all(out["tau"] == 0.0) and np.all(np.isfinite(out["qdd_desired"]))


def test_overflowing_input_gives_status_and_finite_zero_torque(lander, case_a):
    ctl = Controller(lander, case_a)
    out = ctl.evaluate((0.7, 0.7), (1e200, 1e200), (1e300, 0.0))
    assert out["status"] & Status.NONFINITE_OUTPUT
    assert np.all(out["tau"] == 0.0)


@given(q1=angles, q2=st.one_of(positive(-0.0499, 0.0499), positive(math.pi - 0.0499, math.pi),
                               positive(-math.pi, -math.pi + 0.0499)),
       dq=st.tuples(rates, rates), f=st.tuples(forces, forces))
def test_near_singular_knee_is_guarded_and_bounded(lander, case_a, q1, q2, dq, f):
    """docs/model.md §6: |sin q2| < 0.05 holds det at the threshold: status raised, torque bounded."""
    cfg = lander_with(lander, ref=(0.7, 0.7))
    ctl = Controller(cfg, case_a)
    out = ctl.evaluate((q1, q2), dq, f)
    assert out["status"] & Status.NEAR_SINGULAR
    tau, tau_demand, qdd, near = reference.impedance_torque(
        reference.Leg.from_config(cfg.leg), gains_dict(case_a), (0.7, 0.7), (q1, q2), dq, f,
        singular_sin_min=0.05)
    assert near
    np.testing.assert_allclose(out["qdd_desired"], qdd, rtol=1e-9, atol=1e-9 * (1 + np.abs(qdd).max()))
    # Bounded by the held determinant: |A^-1| <= |adj A| / (m_fx m_fy l1 l2 * 0.05).
    assert np.all(np.isfinite(out["tau"]))
    assert np.abs(out["qdd_desired"]).max() < 1e7


def test_exactly_singular_knee_gives_finite_torque(lander, case_a):
    cfg = lander_with(lander, ref=(0.7, 0.7))
    for q2 in (0.0, -0.0, math.pi, -math.pi):
        out = Controller(cfg, case_a).evaluate((0.3, q2), (0.1, 0.1), (500.0, 10.0))
        assert out["status"] & Status.NEAR_SINGULAR
        assert np.all(np.isfinite(out["tau"])) and np.all(np.isfinite(out["qdd_desired"]))


def test_torque_saturates_at_limits_with_status(lander, case_a):
    ctl = Controller(lander_with(lander, torque_nm=100.0), case_a)
    out = ctl.evaluate(ctl.reference_pose, (0.0, 0.0), (424.3, 0.0))
    assert out["status"] & Status.TORQUE_SATURATED
    np.testing.assert_array_equal(out["tau"], np.clip(out["tau_demand"], -100.0, 100.0))
    assert np.abs(out["tau_demand"]).max() > 100.0


def test_default_limits_do_not_bind_at_case_a_touchdown(lander, case_a):
    ctl = Controller(lander, case_a)
    assert ctl.torque(*ctl.reference_pose, 0.0, 0.0, 1250.0, 0.0).status == Status.OK


def test_joint_limit_flag_raised_outside_range_only(lander, case_a):
    ctl = Controller(lander, case_a)
    inside = ctl.torque(0.5, 1.0, 0.0, 0.0, 0.0, 0.0)
    outside = ctl.torque(2.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    assert not inside.status & Status.JOINT_LIMIT
    assert outside.status & Status.JOINT_LIMIT
    assert math.isfinite(outside.tau_hip)


def test_c_check_rejects_what_the_schema_would_not_build(lander, case_a):
    """The core checks its own struct at configure time (defence for C-only flight use)."""
    from lander_rt.core import ffi, lib

    ctl = Controller(lander, case_a)
    for field, value, code in [
        ("gains.m_fx", 0.0, lib.LRT_CONFIG_BAD_GAINS),
        ("leg.length_2", -1.0, lib.LRT_CONFIG_BAD_LEG),
        ("torque_limit", 0.0, lib.LRT_CONFIG_BAD_TORQUE_LIMIT),
        ("singular_sin_min", 1.5, lib.LRT_CONFIG_BAD_SINGULAR_GUARD),
        ("force_convention", 0, lib.LRT_CONFIG_BAD_FORCE_CONVENTION),
        ("q_ref", 3.0, lib.LRT_CONFIG_BAD_REFERENCE),
        ("joint_min", 5.0, lib.LRT_CONFIG_BAD_JOINT_LIMIT),
    ]:
        c = ffi.new("lrt_controller *", ctl._c[0])
        obj, _, attr = field.rpartition(".")
        target = getattr(c, obj) if obj else c
        if attr in ("torque_limit", "q_ref", "joint_min"):
            getattr(target, attr)[1] = value
        else:
            setattr(target, attr, value)
        assert lib.lrt_controller_check(c) == code, field
    assert lib.lrt_controller_check(ctl._c) == lib.LRT_CONFIG_OK


def test_filter_drive_force_is_the_one_sign_switch():
    from lander_rt.core import lib

    assert lib.lrt_filter_drive_force(lib.LRT_FORCE_COMPRESS_UNDER_LOAD, 10.0) == 10.0
    assert lib.lrt_filter_drive_force(lib.LRT_FORCE_PAPER_LITERAL, 10.0) == -10.0


@settings(deadline=None, max_examples=200)
@given(q=st.tuples(st.floats(-1.5, 1.5), st.floats(0.01, 2.6)), dq=st.tuples(st.floats(-5, 5), st.floats(-5, 5)))
def test_the_laws_fused_terms_are_the_separate_calls_bit_for_bit(lander, q, dq):
    """lrt_law_terms_eval (the law's tick) equals lrt_foot_kinematics_eval and
    lrt_generalized_dynamics_eval called apart, to the bit."""
    from lander_rt.core import ffi, leg_struct_values, lib

    leg = ffi.new("lrt_leg_params *", leg_struct_values(lander.leg))
    ref = ffi.new("double[2]", [lander.controller.reference_pose.hip_rad, lander.controller.reference_pose.knee_rad])
    s = ffi.new("lrt_joint_state *", {"q": list(q), "dq": list(dq)})
    fk, gd, fk2, gd2 = (ffi.new("lrt_foot_kinematics *"), ffi.new("lrt_generalized_dynamics *"),
                        ffi.new("lrt_foot_kinematics *"), ffi.new("lrt_generalized_dynamics *"))
    sin_q2 = ffi.new("double *")
    lib.lrt_law_terms_eval(leg, ref, s, fk, gd, sin_q2)
    lib.lrt_foot_kinematics_eval(leg, ref, s, fk2)
    lib.lrt_generalized_dynamics_eval(leg, s, gd2)
    assert bytes(ffi.buffer(fk)) == bytes(ffi.buffer(fk2)) and bytes(ffi.buffer(gd)) == bytes(ffi.buffer(gd2))
    assert sin_q2[0] == math.sin(q[1])
