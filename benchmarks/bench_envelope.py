#!/usr/bin/env python3
"""Envelope throughput: tripod landings per second per core, beside the single leg's in the same run.

    .venv/bin/python benchmarks/bench_envelope.py [--landings 20] [--repeats 3]

Both kinds of landing are Case A with the short drop (the first foot 0.01 m above contact),
touching down at descent velocities from -0.3 to -1.2 m/s and integrated for the full 20 s
after touchdown (early verdicts off, so every landing costs the same), each through its own
sweep's code path in one process: the tripod's envelope (studies.envelope.run_envelope, tilt 10
degrees toward leg 0) and the single leg's gain sweep (sweep.run_sweep). Medians over repeats.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import tempfile
import time

import yaml

from firmware_sim.studies import sweep as sw
from firmware_sim.studies import envelope as ts
from lander_rt.loop import PERIOD_S

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--landings", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    step = 0.9 / max(args.landings - 1, 1)
    velocities = [round(-0.3 - i * step, 6) for i in range(args.landings)]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        single = yaml.safe_load((ROOT / "configs/sweeps/case_a_velocities.yaml").read_text())
        single.update({"scenario": str((ROOT / "configs/sweeps" / single["scenario"]).resolve()),
                       "descent_velocities": velocities, "after_touchdown_s": 20.0, "early_verdict": False})
        (tmp / "single.yaml").write_text(yaml.safe_dump(single))
        tripod = {"tripod_scenario": str(ROOT / "configs/scenarios/tripod_tilt10.yaml"),
                  "x": {"key": "tilt_deg", "values": [10.0]}, "y": {"key": "descent_velocity_mps", "values": velocities},
                  "after_touchdown_s": 20.0, "early_verdict": False}
        (tmp / "tripod.yaml").write_text(yaml.safe_dump(tripod))
        sweep, env = sw.load_sweep(tmp / "single.yaml"), ts.load_envelope(tmp / "tripod.yaml")
        runs = {"single leg": lambda out: sw.run_sweep(sweep, out, workers=1, progress=False),
                "tripod": lambda out: ts.run_envelope(env, out, workers=1, progress=False)}
        times: dict[str, list[float]] = {k: [] for k in runs}
        ticks = {}
        for name, run in runs.items():
            run(tmp / f"warm-{name}")  # imports, caches
        for r in range(args.repeats):
            for name, run in runs.items():
                t0 = time.perf_counter()
                rows = run(tmp / f"{name}-{r}")
                times[name].append(time.perf_counter() - t0)
                assert len(rows) == args.landings
                ticks[name] = sum(x["simulated_s"] for x in rows) / len(rows) / PERIOD_S
    print(f"{args.landings} landings each, 20 s after touchdown, one process, median of {args.repeats}")
    for name in runs:
        t = statistics.median(times[name])
        print(f"  {name:10s} {t:6.2f} s   {args.landings / t:6.1f} landings/s per core   "
              f"{t / args.landings / ticks[name] * 1e9:6.0f} ns per tick")
    ratio = statistics.median(times["tripod"]) / statistics.median(times["single leg"])
    print(f"  a tripod landing costs {ratio:.2f}x a single leg's")


if __name__ == "__main__":
    main()
