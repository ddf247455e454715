#!/usr/bin/env python3
"""The tripod's fast engine against its fused one, landing by landing: every verdict and every metric.

    .venv/bin/python benchmarks/tripod_engine_agreement.py [--processes 2] [--samples 200]

Flies each landing three times: with the fast engine (LRT_ENGINE_FAST, the default), with the
fused one (LRT_ENGINE_FUSED: bit for bit the engine before it), and with the fused one released one
ulp faster (math.nextafter of the release's descent velocity: how far the engine disagrees
with itself), each as its study flies it (early verdicts on), and compares their summaries with
firmware_sim.tripod.landing.tripod_summaries_disagree (the single leg's ENGINE_TOLERANCES, every
foot's value apart). Two samples:

- the envelopes configs/sweeps/tripod_tilt_envelope.yaml (tilt toward leg 0 x descent velocity)
  and configs/sweeps/tripod_sideways_envelope.yaml (sideways drift x descent velocity);
- the robustness study configs/robustness/tripod_case_a.yaml, --samples of its draws for each
  candidate (common random numbers: sensors, grounds, gravity, masses, release).

The rule (issue 23, the single leg's): the fast engine's verdicts may differ from the fused one's
no more often than the fused one's differ from itself one ulp away; P(soft) of the two engines by
McNemar's exact test (p >= 0.05). Prints, per sample, the verdicts that differ and the landings
outside the tolerances for both comparisons, P(soft) by engine with the test, the largest
difference of each metric; exits 1 if the rule fails for any sample.
"""
from __future__ import annotations

import argparse
import collections
import math
import pathlib
import sys
from multiprocessing import Pool

ROOT = pathlib.Path(__file__).resolve().parent.parent
ENVELOPES = {"tilt envelope": ROOT / "configs" / "sweeps" / "tripod_tilt_envelope.yaml",
             "sideways envelope": ROOT / "configs" / "sweeps" / "tripod_sideways_envelope.yaml"}
STUDY = ROOT / "configs" / "robustness" / "tripod_case_a.yaml"


def three(sc, early) -> tuple[dict, dict, dict]:
    """The landing's summaries: fast engine, fused engine, fused engine released one ulp higher."""
    from firmware_sim.tripod.landing import TripodRun

    v = sc.scenario.initial.descent_velocity_mps
    nudged = sc.with_overrides(initial={"descent_velocity_mps": math.nextafter(v, -math.inf)})
    out = []
    for s, fused in ((sc, False), (sc, True), (nudged, True)):
        run = TripodRun(s, early, fused_engine=fused)
        run.run(run.n_ticks)
        out.append(run.summary())
    return tuple(out)


def envelope_landing(args):
    from firmware_sim.studies import envelope as ts
    from firmware_sim.tripod.landing import TripodEarlyVerdict

    name, i = args
    env = ts.load_envelope(ENVELOPES[name])
    _, x, y = env.points()[i]
    early = TripodEarlyVerdict(env.config.settle_hold_s) if env.config.early_verdict else None
    return (name, i) + three(ts.point_scenario(env, x, y), early)


_STUDY = None


def study_landing(args):
    global _STUDY
    from firmware_sim.studies import tripod_robustness as tr
    from firmware_sim.tripod.landing import TripodEarlyVerdict

    samples, draw, candidate = args
    if _STUDY is None:
        _STUDY = tr.load_study(STUDY).with_draws(samples=samples)
    s = _STUDY
    sc = tr.landing_scenario(s, s.sample(draw), s.candidates[candidate], int(s.sensor_seeds[draw]))
    return (f"study {candidate}", draw) + three(sc, TripodEarlyVerdict(s.config.settle_hold_s))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--processes", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--samples", type=int, default=200, help="the study's draws per candidate (default 200)")
    ap.add_argument("--show", type=int, default=5, help="landings outside the tolerances to print (default 5)")
    args = ap.parse_args()
    from scipy.stats import binomtest

    from firmware_sim.studies import envelope as ts
    from firmware_sim.studies import tripod_robustness as tr
    from firmware_sim.tripod.landing import tripod_summaries_disagree

    names = list(tr.load_study(STUDY).candidates)
    env_jobs = [(name, i) for name, path in ENVELOPES.items() for i in range(len(ts.load_envelope(path).points()))]
    jobs = [(args.samples, d, name) for name in names for d in range(args.samples)]
    largest: dict[str, float] = collections.defaultdict(float)
    counts: collections.Counter = collections.Counter()
    soft: collections.Counter = collections.Counter()
    bad = []
    with Pool(args.processes) as pool:
        results = list(pool.imap_unordered(envelope_landing, env_jobs, chunksize=4))
        results += list(pool.imap_unordered(study_landing, jobs, chunksize=8))
    ulp_largest: dict[str, float] = collections.defaultdict(float)
    for kind, i, fast, fused, nudged in results:
        counts[kind] += 1
        for name, other in (("fast", fast), ("nudged", nudged)):
            if other["verdict"] != fused["verdict"]:
                counts[f"{kind}: {name} verdict differs"] += 1
            soft[f"{kind}: {name} soft, fused not"] += other["verdict"] == "soft" and fused["verdict"] != "soft"
            soft[f"{kind}: fused soft, {name} not"] += fused["verdict"] == "soft" and other["verdict"] != "soft"
            if tripod_summaries_disagree(other, fused):
                counts[f"{kind}: {name} outside"] += 1
        soft[f"{kind}: fused soft"] += fused["verdict"] == "soft"
        soft[f"{kind}: fast soft"] += fast["verdict"] == "soft"
        diff = tripod_summaries_disagree(fast, fused)
        if diff:
            bad.append(f"{kind} #{i}: " + "; ".join(diff[:4]))
        for into, other in ((largest, fast), (ulp_largest, nudged)):
            for key, x in other.items():
                y = fused.get(key)
                xs, ys = (x, y) if isinstance(x, list) else ([x], [y])
                for a, b in zip(xs, ys if isinstance(ys, list) else [ys]):
                    if isinstance(a, float) and isinstance(b, float) and not (math.isnan(a) or math.isnan(b)):
                        into[key] = max(into[key], abs(a - b))
    kinds = list(ENVELOPES) + [f"study {n}" for n in names]
    print(f"{len(results)} tripod landings compared ({len(env_jobs)} of the two envelopes, {len(jobs)} of the "
          f"robustness study: {args.samples} draws x {len(names)} candidates): the fast engine against the fused "
          "one, and the fused one released 1 ulp higher against itself")
    print(f"{'':<22} {'landings':>8} {'fast: verdict differs':>22} {'outside tolerance':>18} "
          f"{'1 ulp: verdict differs':>23} {'outside tolerance':>18} {'P(soft) fused':>14} {'fast':>7} "
          f"{'McNemar p':>10} {'1 ulp p':>8}")
    failed = False
    for k in kinds:
        n = counts[k]
        p = {}
        for name in ("fast", "nudged"):
            b, c = soft[f"{k}: {name} soft, fused not"], soft[f"{k}: fused soft, {name} not"]
            p[name] = binomtest(min(b, c), b + c, 0.5).pvalue if b + c else 1.0
        # The rule: no significant change of P(soft), and verdict flips not beyond the ulp's own
        # (as many as the ulp's, or within its binomial spread at 5 %).
        flips, ulp_flips = counts[k + ": fast verdict differs"], counts[k + ": nudged verdict differs"]
        excess = flips > ulp_flips and binomtest(ulp_flips, flips + ulp_flips, 0.5).pvalue < 0.05
        failed |= p["fast"] < 0.05 or excess
        print(f"{k:<22} {n:>8} {flips:>22} {counts[k + ': fast outside']:>18} {ulp_flips:>23} "
              f"{counts[k + ': nudged outside']:>18} {soft[k + ': fused soft'] / n:>14.4f} "
              f"{soft[k + ': fast soft'] / n:>7.4f} {p['fast']:>10.3g} {p['nudged']:>8.3g}")
    print(f"largest difference of each metric: {'fast against fused':>20} {'fused 1 ulp away':>18}")
    for key in sorted(largest):
        if largest[key] or ulp_largest[key]:
            print(f"  {key:<36} {largest[key]:>20.3g} {ulp_largest[key]:>18.3g}")
    for line in bad[:args.show]:
        print("  " + line)
    print("rule (fast's verdict flips not significantly beyond the fused engine's own at 1 ulp, McNemar p >= 0.05): "
          + ("FAILED" if failed else "met"))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
