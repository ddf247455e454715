"""The true plant: energy, convergence, contact and friction, and the Python stepping face."""
from __future__ import annotations

import numpy as np
import pytest

from firmware_sim.plant import Plant
from firmware_sim.leg.simulate import simulate
from lander_rt import config
from lander_rt.core import Controller, Supervisor


def ground(k=1e4, b=1e3, mu=0.5, k_fr=1e4, b_fr=1e3) -> config.GroundConfig:
    return config.GroundConfig(contact={"stiffness_npm": k, "damping_nspm": b},
                               friction={"coefficient": mu, "stiffness_npm": k_fr, "damping_nspm": b_fr})


def leg_with_gravity(lander, g: float) -> config.Leg:
    return lander.leg.model_copy(update={"gravity_mps2": g})


def contact_energy(plant: Plant, k: float) -> float:
    f = plant.contact_force()
    return plant.energy() + (0.5 * k * f.penetration**2 if plant.in_contact else 0.0)


@pytest.mark.parametrize("substeps", [1, 2, 8])
def test_unforced_free_flight_and_swing_conserve_energy(lander, substeps):
    plant = Plant(leg_with_gravity(lander, 9.81), ground(), substeps=substeps)
    plant.reset(100.0, 0.5, (0.3, 1.2), dq_joint=(1.5, -2.5))
    e0 = plant.energy()
    energies = []
    for _ in range(2000):  # 2 s of tumbling legs, falling 20 m, never touching
        plant.advance(0.0, 0.0)
        energies.append(plant.energy())
    assert plant.q[0] > 50.0 and not plant.in_contact
    assert np.max(np.abs(np.array(energies) - e0)) < 1e-9 * abs(e0) + 1e-9


def test_conservative_contact_conserves_energy_through_bounces(lander):
    """b_i = 0 and no friction: T + V + k y_g^2 / 2 stays constant across located touchdowns."""
    k = 1e4
    plant = Plant(leg_with_gravity(lander, 9.81), ground(k=k, b=0.0, mu=0.0, k_fr=0.0, b_fr=0.0),
                  contact_law="kelvin_voigt", substeps=2)
    plant.reset(0.8386 + 0.05, 0.0, (0.7068583470577035, 0.7068583470577035))
    e0 = contact_energy(plant, k)
    contacts, was = 0, False
    drift = 0.0
    for _ in range(3000):
        plant.advance(0.0, 0.0)
        drift = max(drift, abs(contact_energy(plant, k) - e0))
        now = bool(plant.in_contact)
        contacts += now and not was
        was = now
    assert contacts >= 1
    assert drift < 1e-7 * abs(e0)


def test_trajectory_converges_as_the_step_halves(scenario):
    sc = scenario("short_drop_case_a").with_overrides(duration_s=3.0)
    ref = simulate(sc.with_overrides(substeps_per_tick=128)).series
    errors = {}
    for n in (1, 2, 4, 8):
        s = simulate(sc.with_overrides(substeps_per_tick=n)).series
        errors[n] = max(np.max(np.abs(s["y_b_m"] - ref["y_b_m"])), np.max(np.abs(s["y_f_m"] - ref["y_f_m"])))
    assert errors[1] < 1e-6  # docs/convergence.md: even one RK4 step per tick is below 1 um
    assert errors[8] < errors[2] < errors[1]


def test_default_step_is_converged_on_the_full_case_a(scenario, landing):
    fine = simulate(scenario("case_a").with_overrides(substeps_per_tick=32))
    default = landing("case_a")
    for key in ("touchdown_time_s", "max_foot_lift_m", "max_body_rebound_m", "peak_tau_hip_nm", "peak_tau_knee_nm"):
        assert default.summary[key] == pytest.approx(fine.summary[key], rel=1e-5, abs=1e-6), key
    assert default.summary["verdict"] == fine.summary["verdict"]


def test_friction_stays_inside_the_cone(landing):
    for name in ("case_a", "case_b"):
        s = landing(name).series
        mu = landing(name).scenario.ground.friction.coefficient
        assert np.all(np.abs(s["f_friction_n"]) <= mu * np.abs(s["f_normal_n"]) + 1e-12)


def test_kelvin_voigt_pulls_and_clipped_law_does_not(scenario, landing):
    """docs/model.md §7: the literal law pulls as the foot rises; clipped, the foot goes ~10x higher."""
    literal = landing("short_drop_case_a")
    clipped = simulate(scenario("short_drop_case_a").with_overrides(contact_law="kelvin_voigt_clipped"))
    assert literal.summary["min_normal_force_n"] < -1.0
    assert np.all(clipped.series["f_normal_n"] >= 0.0)
    assert clipped.summary["max_foot_lift_m"] > 5.0 * literal.summary["max_foot_lift_m"]


def test_foot_sticks_with_high_friction_and_slides_without(lander):
    """A sideways push on a loaded foot: mu = 5 holds it on its spring, mu = 0.01 lets it slide."""
    slides = {}
    for mu in (5.0, 0.01):
        plant = Plant(leg_with_gravity(lander, 9.81), ground(mu=mu))
        plant.reset(0.8386 - 0.004, 0.0, (0.7068583470577035, 0.7068583470577035))
        plant.advance(0.0, 0.0)
        x0 = plant.anchor_x
        for _ in range(300):
            plant.advance(60.0, -60.0)
        slides[mu] = abs(plant.anchor_x - x0)
    assert slides[5.0] < 1e-9
    assert slides[0.01] > 1e-3


def test_com_velocity_is_the_derivative_of_the_com_height(lander):
    leg = leg_with_gravity(lander, 9.81)
    plant = Plant(leg, ground())
    plant.reset(50.0, -0.3, (0.4, 1.0), dq_joint=(0.8, -1.1))

    def com_height(q):
        lc1, lc2 = leg.hip_segment.length_m / 2, leg.knee_segment.length_m / 2
        m_b, m1, m2 = leg.body_mass_kg, leg.hip_segment.mass_kg, leg.knee_segment.mass_kg
        c1 = q[0] - lc1 * np.cos(q[1])
        c2 = q[0] - 2 * lc1 * np.cos(q[1]) - lc2 * np.cos(q[1] + q[2])
        return (m_b * q[0] + m1 * c1 + m2 * c2) / (m_b + m1 + m2)

    v0 = plant.com_velocity()
    h0 = com_height(plant.q)
    plant.advance(0.0, 0.0)
    v1 = plant.com_velocity()
    # Unforced: the CoM falls freely, so its velocity changes by -g dt and the height by the mean.
    assert v1 - v0 == pytest.approx(-9.81e-3, rel=1e-9)
    assert com_height(plant.q) - h0 == pytest.approx(0.5 * (v0 + v1) * 1e-3, rel=1e-9)


def test_python_stepping_reproduces_the_c_loop_exactly(scenario, landing):
    """The plant and controller stepped from Python (as the plant emulator does) give the C loop's run."""
    sc = scenario("short_drop_case_a")
    ref = landing("short_drop_case_a").series
    plant = Plant(sc.true_leg(), sc.ground, sc.scenario.contact_law, sc.scenario.substeps_per_tick)
    plant.reset(sc.scenario.initial.body_height_m, sc.scenario.initial.descent_velocity_mps,
                (sc.scenario.initial.hip_rad, sc.scenario.initial.knee_rad))
    ctl = Controller(sc.lander, sc.gains)
    supervisor = Supervisor(sc.lander.supervisor, ctl, armed=True)  # the scenario arms at tick 0
    for k in range(1500):
        f = plant.contact_force()
        q, dq = plant.q, plant.dq
        assert (q[0], q[1], dq[0], f.f_imp) == (ref["y_b_m"][k], ref["q1_rad"][k], ref["dy_b_mps"][k],
                                                 ref["f_normal_n"][k])
        r = ctl.torque(q[1], q[2], dq[1], dq[2], f.f_imp, f.f_f)
        tau = supervisor.step(r, q[1], q[2], (0, 0, 0), True)
        assert tau == (ref["tau_hip_nm"][k], ref["tau_knee_nm"][k])
        assert supervisor.lifecycle == ref["lifecycle"][k]
        plant.advance(*tau)


def test_model_mismatch_changes_the_plant_only(scenario):
    sc = scenario("short_drop_case_a")
    heavy = sc.with_overrides(plant={"body_mass_scale": 1.1})
    assert heavy.true_leg().body_mass_kg == pytest.approx(33.0)
    assert heavy.lander.leg.body_mass_kg == 30.0  # the controller's model is untouched
    a = simulate(sc.with_overrides(duration_s=2.0)).series
    b = simulate(heavy.with_overrides(duration_s=2.0)).series
    assert np.max(np.abs(a["y_b_m"] - b["y_b_m"])) > 1e-4
