"""The tripod plant (firmware_sim/csrc/lrt_tripod.c) proved: it reduces exactly to the single leg,
it conserves energy, and an independent engine (MuJoCo, with its own RK4 and an independent
contact law) flies the same landings (docs/tripod.md)."""
from __future__ import annotations

import math
import pathlib
import sys

import numpy as np
import pytest

from firmware_sim.plant import Plant
from firmware_sim.plant.tripod import TripodModel, TripodPlant, load_tripod, quaternion_about
from lander_rt import config
from lander_rt.core import Controller

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
LANDER = config.load_lander(CONFIGS / "lander.yaml")
GAINS = config.load_gains(CONFIGS / "gains" / "case_a.yaml")
GROUND = config.load_ground(CONFIGS / "ground.yaml")
TRIPOD = load_tripod(CONFIGS / "tripod.yaml")
Q0 = LANDER.controller.reference_pose.hip_rad  # the Case A pose, both joints
RELEASE = (0.8486, -0.4243)  # short_drop_case_a.yaml: the body 0.01 m above contact, the 10.85 m fall's speed


def model(leg=LANDER.leg, **changes) -> TripodModel:
    return TripodModel.build(leg, TRIPOD, GROUND, **changes)


def law_torques(controller: Controller, q, dq, feet) -> list[float]:
    """The single-leg Case A law on each leg: its joints and its foot force in its leg frame."""
    tau = []
    for i in range(3):
        r = controller.torque(q[2 * i], q[2 * i + 1], dq[2 * i], dq[2 * i + 1], feet[i][0], feet[i][1])
        tau += [r.tau_hip, r.tau_knee]
    return tau


# ---------------------------------------------------------------------- the exact reduction
def test_a_level_vertical_landing_equals_the_single_leg_with_a_third_of_the_body():
    """Released level, vertical velocity only, flat uniform ground, each leg under the single-leg Case A
    law: the tripod is the single-leg simulation with m_b = m_l / 3, over short_drop_case_a's 60 s."""
    leg = LANDER.leg.model_copy(update={"body_mass_kg": TRIPOD.body.mass_kg / 3.0})
    single = Plant(leg, GROUND, "kelvin_voigt")
    single.reset(RELEASE[0], RELEASE[1], (Q0, Q0))
    tripod = TripodPlant(model())
    tripod.reset((0.0, RELEASE[0], 0.0), velocity_mps=(0.0, RELEASE[1], 0.0), q=[Q0] * 6)
    law = Controller(LANDER, GAINS)
    n = 60_000
    one = np.empty((n, 7))
    three = np.empty((n, 3, 7))
    out_of_plane = rate = 0.0
    for k in range(n):
        f = single.contact_force()
        qs, dqs = single.q, single.dq
        r = law.torque(qs[1], qs[2], dqs[1], dqs[2], f.f_imp, f.f_f)
        one[k] = (qs[0], qs[1], qs[2], r.tau_hip, r.tau_knee, f.f_imp, f.f_f)
        feet = tripod.feet()
        q, dq = tripod.q, tripod.dq
        tau = law_torques(law, q, dq, [(ft.f_imp, ft.f_f) for ft in feet])
        for i in range(3):
            three[k, i] = (tripod.position[1], q[2 * i], q[2 * i + 1], tau[2 * i], tau[2 * i + 1], feet[i].f_imp,
                           feet[i].f_f)
        out_of_plane = max(out_of_plane, max(abs(ft.f_out_of_plane) for ft in feet))
        rate = max(rate, float(np.abs(tripod.rate).max()))
        single.advance(r.tau_hip, r.tau_knee)
        tripod.advance(tau)
    assert single.in_contact and all(tripod.in_contact)  # landed, and the run covered contact and flight
    relative = {name: max(np.abs(three[:, i, j] - one[:, j]).max() for i in range(3)) / np.abs(one[:, j]).max()
                for j, name in enumerate(("y_b", "q1", "q2", "tau_hip", "tau_knee", "f_imp", "f_f"))}
    print({**relative, "out_of_plane_n": out_of_plane, "rate_radps": rate})
    assert all(relative[k] <= 1e-9 for k in ("y_b", "q1", "q2", "tau_hip", "tau_knee", "f_imp")), relative
    assert relative["f_f"] <= 1e-8, relative
    assert rate <= 1e-12
    # k_fr (1e4 N/m) times a stretch formed from world coordinates 1.6 m from the axis would be
    # ~3e-12 N of rounding along legs 1 and 2 (sin 120 deg is no binary fraction); the anchor is
    # kept relative to the body and the leg's plane instead (docs/tripod.md, "The exact reduction").
    assert out_of_plane <= 1e-12
    # docs/tripod.md's table of this run is this run's, as printed (two significant digits).
    docs = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "tripod.md").read_text()
    table = docs[docs.index("| y_b | q1 | q2 |"):].splitlines()[2]
    assert table == "| " + " | ".join(f"{relative[k]:.1e}" for k in relative) + " |", (
        f"docs/tripod.md's reduction row is stale; this run's: {table} -> "
        + " | ".join(f"{relative[k]:.1e}" for k in relative))


# ---------------------------------------------------------------------- energy
def test_energy_is_conserved_without_dampers_friction_or_control():
    """g = 9.81, mu = 0, every damper zero, no torque; released tilted 10 degrees and spinning at
    0.5 rad/s onto the ground: T + V + the contact springs stay within 1e-6 of the largest kinetic
    energy over 10 s. (The body's own contact, clipped and damped, is off: the limp legs fold and
    the body would reach the ground.)"""
    import dataclasses

    leg = LANDER.leg.model_copy(update={"gravity_mps2": 9.81})
    frictionless = {"damping_nspm": 0.0, "friction_coefficient": 0.0, "friction_damping_nspm": 0.0}
    tripod = TripodPlant(dataclasses.replace(model(leg, feet=(frictionless,) * 3), body_radius_m=0.0))
    tripod.reset((0.0, 1.15, 0.0), quaternion_about((0.0, 0.0, 1.0), math.radians(10.0)), (0.0, 0.0, 0.0),
                 (0.0, 0.5, 0.0), [Q0] * 6)
    e0 = sum(tripod.energy())
    worst = kinetic_max = 0.0
    contact_ticks = 0
    for _ in range(10_000):
        tripod.advance([0.0] * 6)
        kinetic, potential, springs = tripod.energy()
        kinetic_max = max(kinetic_max, kinetic)
        worst = max(worst, abs(kinetic + potential + springs - e0))
        contact_ticks += any(tripod.in_contact)
    print({"max_abs_drift_j": worst, "max_kinetic_j": kinetic_max, "ratio": worst / kinetic_max})
    assert contact_ticks > 1000  # it did land, repeatedly
    assert worst <= 1e-6 * kinetic_max
    # docs/tripod.md, "Energy", says this run's figures (two significant digits; the energy to the joule).
    said = (f"at most {worst:.1e} J against\na largest kinetic energy of {kinetic_max:.0f} J: "
            f"{worst / kinetic_max:.1e} of it")
    docs = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "tripod.md").read_text()
    assert said.replace("e-0", "e-") in docs, f"docs/tripod.md's energy figures are stale; this run's: {said}"
    assert abs(np.linalg.norm(tripod.attitude) - 1.0) < 1e-15


# ---------------------------------------------------------------------- MuJoCo
def attitude_difference_rad(a, b) -> float:
    """The angle of the rotation between two attitudes (quaternions [w, x, y, z]), accurate when tiny."""
    w1, v1 = a[0], np.asarray(a[1:])
    w2, v2 = b[0], np.asarray(b[1:])
    w = w1 * w2 + v1 @ v2                               # conj(a) * b
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    return 2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w)))


def _fly_both(m: TripodModel, attitude, sideways, ticks: int, substeps: int = 2, check=None):
    """The C tripod and MuJoCo's, each under the Case A law on its own state, released at the short
    drop's speed plus a horizontal `sideways` velocity (x, z; m/s), the lowest foot 0.01 m above its
    ground; the largest differences and each foot's first tick in contact."""
    from mujoco_tripod import MujocoTripod

    c = TripodPlant(m, substeps=substeps)
    j = MujocoTripod(m, substeps=substeps)
    velocity = (sideways[0], RELEASE[1], sideways[1])
    c.reset((0.0, 2.0, 0.0), attitude, velocity, (0.0, 0.0, 0.0), [Q0] * 6)
    lowest = max(f.penetration_m for f in c.feet())  # the least negative: the lowest foot
    start = (0.0, 2.0 + (lowest + 0.01) / m.ground_normal[1], 0.0)
    c.reset(start, attitude, velocity, (0.0, 0.0, 0.0), [Q0] * 6)
    j.reset(start, attitude, velocity, (0.0, 0.0, 0.0), [Q0] * 6)
    law = Controller(LANDER, GAINS)
    worst = {"position_m": 0.0, "attitude_rad": 0.0, "joints_rad": 0.0, "foot_force_n": 0.0}
    first_touch = [None] * 3
    for k in range(ticks):
        feet = c.feet()
        cf = np.array([[f.f_f, f.f_imp, f.f_out_of_plane] for f in feet])
        jf = j.leg_frame_forces()
        worst["position_m"] = max(worst["position_m"], float(np.abs(c.position - j.position).max()))
        worst["attitude_rad"] = max(worst["attitude_rad"], attitude_difference_rad(c.attitude, j.attitude))
        worst["joints_rad"] = max(worst["joints_rad"], float(np.abs(c.q - j.q).max()))
        worst["foot_force_n"] = max(worst["foot_force_n"], float(np.abs(cf - jf).max()))
        if check is not None:
            check(c, j, feet)
        c.advance(law_torques(law, c.q, c.dq, cf[:, [1, 0]]))
        j.advance(law_torques(law, j.q, j.dq, jf[:, [1, 0]]))
        for i in range(3):
            if first_touch[i] is None and c.in_contact[i]:
                first_touch[i] = k
    return worst, first_touch


# Tilted 10 degrees toward leg 0 (its foot lowest) and drifting 0.05 m/s sideways along +z, across
# the plane of the tilt: no mirror symmetry is left (legs 1 and 2 move and touch apart).
ASYMMETRIC = {"attitude": quaternion_about((0.0, 0.0, 1.0), -math.radians(10.0)), "sideways": (0.0, 0.05)}


def _docs_agree(row_start: str, worst: dict) -> None:
    """docs/tripod.md's "largest difference at h = 0.5 ms" row is this run's, to two significant digits."""
    docs = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "tripod.md").read_text()
    row = next(line for line in docs.splitlines() if line.startswith(row_start))
    written = [float(cell.split()[0]) for cell in row.strip("|").split("|")[1:]]
    measured = [float(f"{worst[k]:.1e}") for k in ("position_m", "attitude_rad", "joints_rad", "foot_force_n")]
    assert written == measured, f"docs/tripod.md's row '{row_start}...' is stale; this run's: {measured}"


def test_mujoco_flies_the_same_asymmetric_landing():
    """10 degrees of tilt, 0.05 m/s sideways, foot 0 first; 2 s at h = 0.5 ms."""
    worst, first_touch = _fly_both(model(), ASYMMETRIC["attitude"], ASYMMETRIC["sideways"], 2000)
    print({**worst, "first_touch_ticks": first_touch})
    _docs_agree(f"| asymmetric landing, 2 s: 10° tilt toward leg 0, 0.05 m/s sideways along +z; feet touch at "
                f"{first_touch[0]}, {first_touch[1]} and {first_touch[2]} ms |", worst)
    assert None not in first_touch and first_touch[0] < min(first_touch[1:])
    assert first_touch[1] != first_touch[2]  # not a mirror image
    assert worst["position_m"] <= 1e-7
    assert worst["attitude_rad"] <= 1e-7
    assert worst["joints_rad"] <= 1e-7
    assert worst["foot_force_n"] <= 1e-2


def test_a_sideways_landing_on_a_20_degree_slope_slips_inside_the_friction_cone():
    """0.1 m/s sideways across a 20-degree slope (descending along +x; the drift along +z), body
    level: the feet slip.
    At every tick |f_t| <= mu f_n; while a foot slips its anchor (the contact point on the ground)
    moves against the tangential force; and MuJoCo flies the same landing."""
    m = model(slope_deg=20.0)
    n = np.asarray(m.ground_normal)
    seen = {"slip_ticks": 0, "cone_excess_n": -math.inf, "worst_cos": -1.0, "legs_1_2_apart_rad": 0.0}
    previous: dict = {}

    def check(c: TripodPlant, j, feet) -> None:
        anchors = c.anchors
        seen["legs_1_2_apart_rad"] = max(seen["legs_1_2_apart_rad"], float(np.abs(c.q[2:4] - c.q[4:6]).max()))
        for i, f in enumerate(feet):
            if not f.in_contact:
                previous.pop(i, None)
                continue
            f_n = float(n @ f.force_n)
            f_t = f.force_n - f_n * n
            seen["cone_excess_n"] = max(seen["cone_excess_n"], np.linalg.norm(f_t) - m.feet[i].friction_coefficient * abs(f_n))
            if i in previous:
                drag = anchors[i] - previous[i]
                drag -= (n @ drag) * n
                if np.linalg.norm(drag) > 1e-12:  # the anchor was dragged over the last tick: slipping
                    seen["slip_ticks"] += 1
                    cos = float(f_t @ drag) / (np.linalg.norm(f_t) * np.linalg.norm(drag))
                    seen["worst_cos"] = max(seen["worst_cos"], cos)
            previous[i] = anchors[i].copy()

    worst, first_touch = _fly_both(m, (1.0, 0.0, 0.0, 0.0), (0.0, 0.1), 3000, check=check)
    print({**worst, **seen, "first_touch_ticks": first_touch})
    _docs_agree("| 0.1 m/s sideways across a 20° slope (descending along +x), 3 s, slipping |", worst)
    assert seen["slip_ticks"] > 100 and seen["legs_1_2_apart_rad"] > 1e-3  # slipping, and not a mirror image
    assert seen["cone_excess_n"] <= 1e-9
    assert seen["worst_cos"] <= -0.999  # anti-parallel within 2.6 degrees
    assert worst["position_m"] <= 1e-7 and worst["joints_rad"] <= 1e-7 and worst["foot_force_n"] <= 1e-2


# ---------------------------------------------------------------------- the configuration
def test_the_tripod_config_refuses_inertias_no_body_has(tmp_path):
    bad = tmp_path / "tripod.yaml"
    bad.write_text("body:\n  inertia_kgm2: [1.0, 10.0, 1.0]\n")
    with pytest.raises(config.ConfigError, match=r"'body': inertia_kgm2 \[1.0, 10.0, 1.0\] kg m\^2 breaks the"):
        load_tripod(bad)
    bad.write_text("segments:\n  axial_inertia_kgm2: 25.0\n")  # 25, 10, 10 with the lander's I_i
    with pytest.raises(config.ConfigError, match="segment 1"):
        TripodModel.build(LANDER.leg, load_tripod(bad), GROUND)
    bad.write_text("hip_radius_m: -1\n")
    with pytest.raises(config.ConfigError, match="hip_radius_m"):
        load_tripod(bad)


def test_check_and_schema_cover_the_tripod(capsys):
    from lander_rt import cli

    assert cli.main(["check", "tripod", str(CONFIGS / "tripod.yaml")]) == 0
    assert "body 90 kg, inertia 7.5, 11.25, 7.5 kg m^2, hips at 0.5 m" in capsys.readouterr().out
    assert cli.main(["schema", "tripod"]) == 0
    out = capsys.readouterr().out
    assert "hip_radius_m" in out and "segments.axial_inertia_kgm2" in out and "body.inertia_kgm2" in out


def test_a_state_without_an_attitude_is_not_a_valid_state():
    plant = TripodPlant(model())
    plant.reset((0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 0.0), q=[Q0] * 6)
    assert not plant.state_valid()
    plant.reset((0.0, 1.0, 0.0), (2.0, 0.0, 0.0, 0.0), q=[Q0] * 6)  # normalised on the way in
    assert plant.state_valid() and np.allclose(plant.attitude, (1.0, 0.0, 0.0, 0.0))


def test_check_tripod_refuses_body_inertias_no_rigid_body_has(tmp_path, capsys):
    from lander_rt import cli

    bad = tmp_path / "tripod.yaml"
    bad.write_text("body:\n  inertia_kgm2: [1.0, 10.0, 1.0]\n")
    assert cli.main(["check", "tripod", str(bad)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'body': inertia_kgm2 [1.0, 10.0, 1.0] kg m^2 breaks the triangle" in err


def test_limp_legs_fold_onto_their_stops_and_the_body_comes_to_rest_on_the_ground():
    """No torque at all, g = 9.81 (quick): each joint stops at lander.yaml's joint limits (the stops
    push back, never pull), the body reaches the ground and rests on it and on the feet, and the
    ground carries the whole weight."""
    leg = LANDER.leg.model_copy(update={"gravity_mps2": 9.81})
    m = model(leg, joint_limits=LANDER.joint_limits)
    tripod = TripodPlant(m)
    tripod.reset((0.0, 0.86, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, -0.4, 0.0), q=[Q0] * 6)
    lim = LANDER.joint_limits
    worst_beyond = 0.0
    for _ in range(8000):
        tripod.advance([0.0] * 6)
        q = tripod.q
        worst_beyond = max(worst_beyond, *(q[0::2] - lim.hip_max_rad), *(q[1::2] - lim.knee_max_rad),
                           *(lim.hip_min_rad - q[0::2]), *(lim.knee_min_rad - q[1::2]))
    force, normal, lowest = tripod.body_contact()
    weight = m.total_mass_kg * 9.81
    carried = force[1] + sum(f.force_n[1] for f in tripod.feet())
    print({"beyond_stop_rad": worst_beyond, "body_normal_n": normal, "weight_n": weight, "lowest_m": lowest})
    assert worst_beyond < 0.1, "a joint went through its stop"
    assert normal > 0.2 * weight, "the body rests on the ground"
    assert carried == pytest.approx(weight, rel=1e-3)
    assert -0.2 < lowest < 0.0
    assert np.linalg.norm(tripod.velocity) < 1e-3
