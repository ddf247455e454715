#!/usr/bin/env python3
"""Step-halving study of the tripod: the C plant and MuJoCo, each at h = 0.5, 0.25, 0.125 ms.

    .venv/bin/python tools/tripod_step_study.py [--seconds 2]

The two landings of tests/sim/test_tripod.py's MuJoCo tests, each engine under the Case A law on
its own state: the asymmetric one (10 degrees of tilt toward leg 0, 0.05 m/s sideways along +z,
foot 0 first) and the slipping one (0.1 m/s across a 20-degree slope). Printed: for each engine,
the largest difference from its own run at half the step (how far h is from converged), and
between the engines at each h. Information beside the tests' tolerances, not a tolerance.
MuJoCo is a test dependency (pip install '.[test]').
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests" / "sim"))

from mujoco_tripod import MujocoTripod  # noqa: E402

from firmware_sim.plant.tripod import TripodModel, TripodPlant, load_tripod, quaternion_about  # noqa: E402
from lander_rt import config  # noqa: E402
from lander_rt.core import Controller  # noqa: E402

CONFIGS = ROOT / "configs"


def attitude_difference_rad(a, b) -> float:
    w = a[0] * b[0] + np.dot(a[1:], b[1:])
    v = a[0] * np.asarray(b[1:]) - b[0] * np.asarray(a[1:]) - np.cross(a[1:], b[1:])
    return 2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w)))


LANDINGS = {  # slope (deg), attitude, release velocity (m/s)
    "asymmetric": (0.0, quaternion_about((0.0, 0.0, 1.0), -math.radians(10.0)), (0.0, -0.4243, 0.05)),
    "20-degree slope, slipping": (20.0, (1.0, 0.0, 0.0, 0.0), (0.0, -0.4243, 0.1)),
}


def fly(landing: str, engine: str, substeps: int, ticks: int) -> np.ndarray:
    """Per tick: body position (3), attitude (4), joints (6), each foot's leg-frame force (9)."""
    slope, tilt, velocity = LANDINGS[landing]
    lander = config.load_lander(CONFIGS / "lander.yaml")
    law = Controller(lander, config.load_gains(CONFIGS / "gains" / "case_a.yaml"))
    model = TripodModel.build(lander.leg, load_tripod(CONFIGS / "tripod.yaml"),
                              config.load_ground(CONFIGS / "ground.yaml"), slope_deg=slope)
    q0 = lander.controller.reference_pose.hip_rad
    probe = TripodPlant(model)
    probe.reset((0.0, 2.0, 0.0), tilt, velocity, (0.0, 0.0, 0.0), [q0] * 6)
    start = (0.0, 2.0 + (max(f.penetration_m for f in probe.feet()) + 0.01) / model.ground_normal[1], 0.0)
    plant = TripodPlant(model, substeps=substeps) if engine == "C" else MujocoTripod(model, substeps=substeps)
    plant.reset(start, tilt, velocity, (0.0, 0.0, 0.0), [q0] * 6)
    out = np.empty((ticks, 22))
    for k in range(ticks):
        if engine == "C":
            forces = np.array([[f.f_f, f.f_imp, f.f_out_of_plane] for f in plant.feet()])
        else:
            forces = plant.leg_frame_forces()
        out[k] = [*plant.position, *plant.attitude, *plant.q, *forces.ravel()]
        q, dq = plant.q, plant.dq
        tau = []
        for i in range(3):
            r = law.torque(q[2 * i], q[2 * i + 1], dq[2 * i], dq[2 * i + 1], forces[i, 1], forces[i, 0])
            tau += [r.tau_hip, r.tau_knee]
        plant.advance(tau)
    return out


def differences(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float, float]:
    position = float(np.abs(a[:, 0:3] - b[:, 0:3]).max())
    attitude = max(attitude_difference_rad(x[3:7], y[3:7]) for x, y in zip(a, b))
    joints = float(np.abs(a[:, 7:13] - b[:, 7:13]).max())
    force = float(np.abs(a[:, 13:] - b[:, 13:]).max())
    return position, attitude, joints, force


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args()
    ticks = int(round(args.seconds * 1000))
    steps = (2, 4, 8)
    print(f"tripod step-halving study, {args.seconds:g} s of each landing (largest differences)")
    for landing in LANDINGS:
        runs = {(e, n): fly(landing, e, n, ticks) for e in ("C", "MuJoCo") for n in steps}
        print(f"{landing:34s} {'position m':>11s} {'attitude rad':>13s} {'joints rad':>11s} {'force N':>10s}")
        for engine in ("C", "MuJoCo"):
            for a, b in zip(steps, steps[1:]):
                d = differences(runs[engine, a], runs[engine, b])
                label = f"  {engine}: h={1.0 / a:.3g} ms vs h={1.0 / b:.3g} ms"
                print(f"{label:34s} {d[0]:11.2e} {d[1]:13.2e} {d[2]:11.2e} {d[3]:10.2e}")
        for n in steps:
            d = differences(runs["C", n], runs["MuJoCo", n])
            label = f"  C vs MuJoCo, both h={1.0 / n:.3g} ms"
            print(f"{label:34s} {d[0]:11.2e} {d[1]:13.2e} {d[2]:11.2e} {d[3]:10.2e}")


if __name__ == "__main__":
    main()
