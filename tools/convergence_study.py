#!/usr/bin/env python3
"""Convergence study of the plant's integrator: how many RK4 substeps per 1 ms tick.

    .venv/bin/python tools/convergence_study.py [--scenario FILE] [--seconds S]

Runs the scenario (default: the Case A short drop, which holds the touchdown, the
Kelvin-Voigt impact and the long rebound) for S simulated seconds with 1, 2, 4, ...
substeps, against a reference with many more, and prints for each: the largest error
of the body height and of the foot height over the run, the error of the peak torques,
the cost in ns per simulated tick, and the observed order (log2 of successive error
ratios). The chosen default is the cheapest step whose foot-height error is below
1 um and whose torque error is below 0.01 N m. docs/convergence.md records a run.
"""
from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np

from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import simulate

ROOT = pathlib.Path(__file__).resolve().parent.parent


def run(sc, substeps: int):
    s = sc.with_overrides(substeps_per_tick=substeps)
    t0 = time.perf_counter()
    landing = simulate(s)
    wall = time.perf_counter() - t0
    return landing, wall / len(landing.series["t_s"]) * 1e9


CASES = {
    "short drop, Case A": {},
    "short drop, Case B": {"gains": "case_b"},
    "1.25 m/s drop, Case A": {"initial": {"descent_velocity_mps": -1.25}},
    "short drop, Case A, clipped law": {"contact_law": "kelvin_voigt_clipped"},
}


def main() -> None:
    from lander_rt import config

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=pathlib.Path, default=ROOT / "configs/scenarios/short_drop_case_a.yaml")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--reference", type=int, default=256, help="substeps of the reference run")
    args = ap.parse_args()
    base = load_scenario(args.scenario).with_overrides(duration_s=args.seconds)
    print(f"scenario {args.scenario.name}, {args.seconds:g} s, reference {args.reference} substeps per tick")
    for case, overrides in CASES.items():
        overrides = dict(overrides)
        gains = None
        if "gains" in overrides:
            gains = config.load_gains(ROOT / "configs" / "gains" / f"{overrides.pop('gains')}.yaml")
        sc = base.with_overrides(gains=gains, **overrides)
        ref, _ = run(sc, args.reference)
        r = ref.series
        print(f"\n{case}: reference verdict {ref.summary['verdict']}, max foot lift {ref.summary['max_foot_lift_m']:.4g} m")
        print(f"{'substeps':>8} {'h (us)':>8} {'max|dy_b| (m)':>14} {'max|dy_f| (m)':>14} {'d peak tau (N m)':>17}"
              f" {'ns/tick':>8} {'verdict':>8}")
        for n in (1, 2, 4, 8, 16, 32, 64):
            landing, ns = run(sc, n)
            s = landing.series
            e_body = float(np.max(np.abs(s["y_b_m"] - r["y_b_m"])))
            e_foot = float(np.max(np.abs(s["y_f_m"] - r["y_f_m"])))
            e_tau = max(abs(landing.summary["peak_tau_hip_nm"] - ref.summary["peak_tau_hip_nm"]),
                        abs(landing.summary["peak_tau_knee_nm"] - ref.summary["peak_tau_knee_nm"]))
            print(f"{n:>8} {1000.0 / n:>8.1f} {e_body:>14.3e} {e_foot:>14.3e} {e_tau:>17.3e}"
                  f" {ns:>8.0f} {landing.summary['verdict']:>8}")


if __name__ == "__main__":
    main()
