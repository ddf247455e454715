"""The Appendix's M, C, J^T and Eq. (6), against references the core did not write."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import reference
import symbolic
from lander_rt.core import LegModel
from strategies import angles, legs, positive, rates


state3 = st.tuples(positive(-20.0, 20.0), angles, angles)
rate3 = st.tuples(positive(-3.0, 3.0), rates, rates)


def test_mass_bias_jacobian_equal_lagrangian_at_200_random_states(lander):
    """docs/model.md §2: the Appendix (a_c2 read as l_c2) equals a Lagrangian derivation."""
    rng = np.random.default_rng(20261214)
    leg = reference.Leg.from_config(lander.leg)
    model = LegModel(lander.leg)
    for _ in range(200):
        q = np.array([rng.uniform(-5, 15), *rng.uniform(-math.pi, math.pi, 2)])
        dq = rng.uniform(-3, 3, 3)
        M_ref = symbolic.evaluate("M", leg.as_tuple(), q, dq)
        C_ref = symbolic.evaluate("C", leg.as_tuple(), q, dq).ravel()
        JT_ref = symbolic.evaluate("JT", leg.as_tuple(), q, dq)
        np.testing.assert_allclose(model.mass_matrix(q), M_ref, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(model.bias_vector(q, dq), C_ref, rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(model.contact_jacobian_t(q), JT_ref, rtol=1e-13, atol=1e-13)


@given(leg=legs(), q=state3, dq=rate3)
def test_dynamics_equal_lagrangian_for_any_leg(leg, q, dq):
    p = reference.Leg.from_config(leg).as_tuple()
    model = LegModel(leg)
    M_ref = symbolic.evaluate("M", p, q, dq)
    scale_m = np.abs(M_ref).max()
    np.testing.assert_allclose(model.mass_matrix(q), M_ref, rtol=1e-12, atol=1e-12 * scale_m)
    C_ref = symbolic.evaluate("C", p, q, dq).ravel()
    np.testing.assert_allclose(model.bias_vector(q, dq), C_ref, rtol=1e-11, atol=1e-11 * (1 + np.abs(C_ref).max()))


def test_foot_position_is_eq_11_and_matches_lagrangian_geometry(lander):
    leg = reference.Leg.from_config(lander.leg)
    model = LegModel(lander.leg)
    q = np.array([10.85, 0.7068583470577035, 0.7068583470577035])
    x_f, y_f = model.foot_position(q, x_b=0.0)
    # docs/model.md §8: at q10 = q20 = 40.5 deg the foot is 0.8386 m below the body CoM.
    assert y_f == pytest.approx(10.85 - 0.8386, abs=1e-4)
    np.testing.assert_allclose([x_f, y_f], symbolic.evaluate("foot", leg.as_tuple(), q).ravel(), atol=1e-14)
    assert model.foot_position(q, x_b=2.0)[0] == pytest.approx(x_f + 2.0)


@given(q=state3)
def test_contact_jacobian_is_finite_difference_of_foot_position(lander, q):
    model = LegModel(lander.leg)
    h = 1e-6
    fd = np.zeros((3, 2))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        x_p, y_p = model.foot_position(np.array(q) + e)
        x_m, y_m = model.foot_position(np.array(q) - e)
        fd[i] = [(y_p - y_m) / (2 * h), (x_p - x_m) / (2 * h)]  # column 0: y_f, column 1: x_f
    np.testing.assert_allclose(model.contact_jacobian_t(q), fd, atol=1e-8)


def test_mass_matrix_symmetric_positive_definite_over_joint_range(lander):
    lim = lander.joint_limits
    model = LegModel(lander.leg)
    hips = np.linspace(lim.hip_min_rad, lim.hip_max_rad, 41)
    knees = np.linspace(lim.knee_min_rad, lim.knee_max_rad, 41)
    smallest = np.inf
    for q1 in hips:
        for q2 in knees:
            M = model.mass_matrix([0.0, q1, q2])
            np.testing.assert_array_equal(M, M.T)
            eig = np.linalg.eigvalsh(M)
            smallest = min(smallest, eig.min())
            assert eig.min() > 0.0, (q1, q2, eig)
    assert smallest > 1.0  # kg or kg m^2: far from singular for the paper's leg


@given(leg=legs(), q=st.tuples(angles, angles))
def test_mass_matrix_positive_definite_for_any_leg(leg, q):
    M = LegModel(leg).mass_matrix([0.0, *q])
    assert np.all(np.linalg.eigvalsh(M) > 0.0)


@given(leg=legs(), q=st.tuples(angles, angles), dq=st.tuples(rates, rates))
def test_generalized_dynamics_equal_numpy_eq6(leg, q, dq):
    gd = LegModel(leg).generalized_dynamics(q, dq)
    Mg, JgT, Cg = reference.generalized(reference.Leg.from_config(leg), q, dq)
    np.testing.assert_allclose(gd.mass, Mg, rtol=1e-12, atol=1e-12 * np.abs(Mg).max())
    np.testing.assert_allclose(gd.jacobian_t, JgT, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(gd.bias, Cg, rtol=1e-11, atol=1e-11 * (1 + np.abs(Cg).max()))
    # M_g is the Schur complement of a positive definite M: symmetric positive definite.
    np.testing.assert_allclose(gd.mass, gd.mass.T, atol=1e-12 * np.abs(gd.mass).max())
    assert np.all(np.linalg.eigvalsh(gd.mass) > 0.0)


@given(q_ref=st.tuples(angles, angles), q=st.tuples(angles, angles), dq=st.tuples(rates, rates))
def test_foot_kinematics_equal_finite_differences(lander, q_ref, q, dq):
    """Eq. (12): a = d(x~, y~)/dq and n = (da/dt) dq, checked by differencing Eq. (10)."""
    model = LegModel(lander.leg)
    fk = model.foot_kinematics(q_ref, q, dq)
    q, dq = np.array(q), np.array(dq)

    def rel(qq):
        k = model.foot_kinematics(q_ref, qq, dq)
        return np.array([k.x_rel, k.y_rel])

    h = 1e-6
    a_fd = np.column_stack([(rel(q + h * e) - rel(q - h * e)) / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(fk.a, a_fd, atol=1e-8)
    np.testing.assert_allclose([fk.dx_rel, fk.dy_rel], fk.a @ dq, atol=1e-12)
    # Along the path q(t) = q + dq t, d^2 rel/dt^2 = n (no joint acceleration).
    n_fd = (rel(q + h * 10 * dq) - 2 * rel(q) + rel(q - h * 10 * dq)) / (h * 10) ** 2
    np.testing.assert_allclose(fk.n, n_fd, atol=1e-3 * (1 + np.abs(fk.n).max()))
    rel_ref, drel_ref, a_ref, n_ref = reference.foot_relative(reference.Leg.from_config(lander.leg), q_ref, q, dq)
    np.testing.assert_allclose([fk.x_rel, fk.y_rel], rel_ref, atol=1e-14)
    np.testing.assert_allclose(fk.n, n_ref, atol=1e-12)


def test_reference_pose_gives_zero_relative_position(lander):
    model = LegModel(lander.leg)
    ref = (lander.controller.reference_pose.hip_rad, lander.controller.reference_pose.knee_rad)
    fk = model.foot_kinematics(ref, ref, (0.0, 0.0))
    assert (fk.x_rel, fk.y_rel, fk.dx_rel, fk.dy_rel) == (0.0, 0.0, 0.0, 0.0)


def test_determinant_of_eq13_is_proportional_to_sin_q2(lander):
    """docs/model.md §6: det a = -l1 l2 sin q2."""
    model = LegModel(lander.leg)
    for q2 in np.linspace(-3.0, 3.0, 25):
        a = model.foot_kinematics((0.7, 0.7), (0.3, q2), (0.0, 0.0)).a
        assert np.linalg.det(a) == pytest.approx(-1.0 * 0.5 * math.sin(q2), abs=1e-14)


def test_unforced_swing_conserves_energy(lander):
    """M and C are a consistent pair: a free leg integrated with M q'' = -C keeps T + V."""
    from scipy.integrate import solve_ivp

    model = LegModel(lander.leg)
    p = reference.Leg.from_config(lander.leg).as_tuple()

    def rhs(_, x):
        q, dq = x[:3], x[3:]
        return np.concatenate([dq, np.linalg.solve(model.mass_matrix(q), -model.bias_vector(q, dq))])

    x0 = np.array([5.0, 0.4, 1.1, -0.3, 1.5, -2.0])
    sol = solve_ivp(rhs, (0.0, 5.0), x0, rtol=1e-11, atol=1e-12)

    def energy(x):
        return float(symbolic.evaluate("T", p, x[:3], x[3:]) + symbolic.evaluate("V", p, x[:3], x[3:]))

    e0 = energy(sol.y[:, 0])
    drift = max(abs(energy(sol.y[:, i]) - e0) for i in range(sol.y.shape[1]))
    assert drift < 1e-7 * (1 + abs(e0))
