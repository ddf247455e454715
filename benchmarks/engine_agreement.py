#!/usr/bin/env python3
"""The fast engine against the fused one, landing by landing: every verdict and every metric.

    .venv/bin/python benchmarks/engine_agreement.py [--processes 2] [--samples 2000]

Flies each landing twice, with the fast engine (LRT_ENGINE_FAST, the default) and the fused one
(LRT_ENGINE_FUSED: bit for bit the engine before it), each as its study flies it (early verdicts
on), and compares their summaries with firmware_sim.leg.landing.summaries_disagree: the verdict and
every count equal, lengths within 1 µm, torques within 0.01 N·m, forces within 0.01 N, speeds
within 1 µm/s, times within 1 µs. Two samples:

- the Section 4 map, configs/sweeps/figure2_map.yaml (150 gain sets x 11 descent velocities);
- the robustness study configs/robustness/case_a.yaml, its draws (--samples of them) for Case A,
  Case B, the optimised set and the gain schedule (common random numbers: each draw's noisy,
  biased, delayed sensors, ground, gravity, mismatch and torque limits).

Each landing is also flown by the fused engine released one ulp (math.nextafter) higher: a landing
whose contact chatters (the foot lifting off tens to hundreds of times under noisy force feedback)
is chaotic, and 1e-16 of difference, of engine or of initial state, changes it macroscopically.
Prints, per sample, the verdicts that differ and the landings outside the tolerances for both
comparisons, P(soft) by engine with McNemar's exact test between them, the largest difference of
each metric, and exits 1 if any landing disagrees.
"""
from __future__ import annotations

import argparse
import collections
import math
import pathlib
import sys
from multiprocessing import Pool

ROOT = pathlib.Path(__file__).resolve().parent.parent
MAP = ROOT / "configs" / "sweeps" / "figure2_map.yaml"
STUDY = ROOT / "configs" / "robustness" / "case_a.yaml"
EXTRA = {"optimised": ROOT / "configs" / "gains" / "optimised_case_a.yaml",
         "schedule": ROOT / "configs" / "schedules" / "case_a_bands.yaml"}


def both(sc, early) -> tuple[dict, dict, dict]:
    """The landing's summaries: fast engine, fused engine, and fused engine released one ulp higher
    (math.nextafter of the body's height: how far the fused engine disagrees with itself)."""
    from firmware_sim.leg.simulate import LockstepRun

    nudged = sc.with_overrides(initial={"body_height_m": math.nextafter(sc.scenario.initial.body_height_m, 1.0)})
    out = []
    for s, fused in ((sc, False), (sc, True), (nudged, True)):
        run = LockstepRun(s, early, fused_engine=fused)
        run.run(run.n_ticks)
        out.append(run.summary())
    return tuple(out)


def map_landing(i: int):
    from firmware_sim.studies import sweep as sw
    from firmware_sim.leg.simulate import EarlyVerdict

    sweep = sw.load_sweep(MAP)
    c = sweep.config
    _, v, g = sweep.points()[i]
    early = EarlyVerdict(c.fall_height_m, c.criteria.max_foot_lift_m, c.criteria.max_body_rise_m, c.settle_hold_s)
    return ("map", i) + both(sw.landing_scenario(sweep, v, g), early)


_STUDY = None


def study(samples: int):
    global _STUDY
    if _STUDY is None:
        from firmware_sim.studies import robustness as rb

        s = rb.load_study(STUDY).with_draws(samples=samples)
        _STUDY = s.with_candidates({name: rb.load_candidate(path) for name, path in EXTRA.items()})
    return _STUDY


def study_landing(args):
    from firmware_sim.studies import robustness as rb
    from firmware_sim.leg.simulate import EarlyVerdict

    samples, draw, candidate = args
    s = study(samples)
    c = s.config
    sc = rb.landing_scenario(s, s.sample(draw), s.candidates[candidate], int(s.sensor_seeds[draw]))
    v = sc.scenario.verdict
    early = EarlyVerdict(c.fall_height_m, v.max_foot_lift_m, v.max_body_rise_m, c.settle_hold_s)
    return ("study " + candidate, draw) + both(sc, early)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--processes", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--samples", type=int, default=2000, help="the study's draws per gain set (default 2000)")
    ap.add_argument("--show", type=int, default=5, help="landings outside the tolerances to print (default 5)")
    args = ap.parse_args()
    from scipy.stats import binomtest

    from firmware_sim.studies import sweep as sw
    from firmware_sim.leg.landing import summaries_disagree

    n_map = len(sw.load_sweep(MAP).points())
    names = ["case_a", "case_b", *EXTRA]
    jobs = [(args.samples, d, name) for name in names for d in range(args.samples)]
    largest: dict[str, float] = collections.defaultdict(float)
    counts: collections.Counter = collections.Counter()
    soft: collections.Counter = collections.Counter()
    bad, liftoffs_bad, liftoffs_all = [], [], collections.Counter()
    with Pool(args.processes) as pool:
        results = list(pool.imap_unordered(map_landing, range(n_map), chunksize=8))
        results += list(pool.imap_unordered(study_landing, jobs, chunksize=16))
    for kind, i, fast, fused, nudged in results:
        counts[kind] += 1
        for name, other in (("fast", fast), ("nudged", nudged)):
            if other["verdict"] != fused["verdict"]:
                counts[f"{kind}: {name} verdict differs"] += 1
                soft[f"{kind}: {name} soft, fused not"] += other["verdict"] == "soft"
                soft[f"{kind}: fused soft, {name} not"] += fused["verdict"] == "soft"
            if summaries_disagree(other, fused):
                counts[f"{kind}: {name} outside"] += 1
        soft[f"{kind}: fused soft"] += fused["verdict"] == "soft"
        soft[f"{kind}: fast soft"] += fast["verdict"] == "soft"
        diff = summaries_disagree(fast, fused)
        liftoffs_all[kind] += fused["liftoffs"] >= 10
        if diff:
            bad.append(f"{kind} #{i}: " + "; ".join(diff))
            liftoffs_bad.append(min(fast["liftoffs"], fused["liftoffs"]))
        for key, x in fast.items():
            y = fused.get(key)
            if isinstance(x, float) and isinstance(y, float) and not (math.isnan(x) or math.isnan(y)):
                largest[key] = max(largest[key], abs(x - y))
    kinds = ["map"] + [f"study {n}" for n in names]
    print(f"{len(results)} landings compared ({counts['map']} of the Section 4 map, {len(jobs)} of the robustness "
          f"study: {args.samples} draws x {len(names)} gain sets): the fast engine against the fused one, and "
          "the fused one released 1 ulp higher against itself")
    print(f"{'':<18} {'landings':>8} {'fast: verdict differs':>22} {'outside tolerance':>18} "
          f"{'1 ulp: verdict differs':>23} {'outside tolerance':>18} {'P(soft) fused':>14} {'fast':>7} "
          f"{'McNemar p':>10} {'>= 10 liftoffs':>15}")
    for k in kinds:
        n = counts[k]
        b, c = soft[f"{k}: fast soft, fused not"], soft[f"{k}: fused soft, fast not"]
        p = binomtest(min(b, c), b + c, 0.5).pvalue if b + c else 1.0
        print(f"{k:<18} {n:>8} {counts[k + ': fast verdict differs']:>22} {counts[k + ': fast outside']:>18} "
              f"{counts[k + ': nudged verdict differs']:>23} {counts[k + ': nudged outside']:>18} "
              f"{soft[k + ': fused soft'] / n:>14.4f} {soft[k + ': fast soft'] / n:>7.4f} {p:>10.3g} "
              f"{liftoffs_all[k]:>15}")
    if liftoffs_bad:
        print(f"every landing outside the tolerances lifted off at least {min(liftoffs_bad)} times in both engines")
    print("largest difference of each metric, fast against fused:")
    for key in sorted(largest):
        print(f"  {key:<36} {largest[key]:.3g}")
    for line in bad[:args.show]:
        print("  " + line)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
