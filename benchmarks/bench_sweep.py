#!/usr/bin/env python3
"""Sweep throughput: landings per second per core, and the speed-up from 1 to 2 processes.

    .venv/bin/python benchmarks/bench_sweep.py [--landings 40] [--repeats 3]

Each landing is Case A touching down at a descent velocity between -0.4 and -1.4 m/s and
integrated for the full 20 s after touchdown (early verdicts off, so every landing costs
the same: about 20 000 ticks at the default 2 substeps), through the sweep's own code path
(run_sweep: workers, chunks, the table). Medians over repeats, both measured in this run.
Goals: at least 20 landings per second per core; at least 1.8x on 2 cores.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import tempfile
import time

import yaml

from firmware_sim.studies import sweep as sw
from lander_rt.loop import PERIOD_S

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--landings", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        data = yaml.safe_load((ROOT / "configs/sweeps/case_a_velocities.yaml").read_text())
        step = 1.0 / max(args.landings - 1, 1)
        data.update({"scenario": str((ROOT / "configs/sweeps" / data["scenario"]).resolve()),
                     "descent_velocities": [round(-0.4 - i * step, 6) for i in range(args.landings)],
                     "after_touchdown_s": 20.0, "early_verdict": False})
        path = tmp / "bench.yaml"
        path.write_text(yaml.safe_dump(data))
        sweep = sw.load_sweep(path)
        sw.run_sweep(sweep, tmp / "warm", workers=1, progress=False)  # imports, caches
        times = {1: [], 2: []}
        for r in range(args.repeats):
            for workers in (1, 2):
                t0 = time.perf_counter()
                rows = sw.run_sweep(sweep, tmp / f"w{workers}-{r}", workers=workers, progress=False)
                times[workers].append(time.perf_counter() - t0)
                assert len(rows) == args.landings
        ticks = sum(r["simulated_s"] for r in rows) / len(rows) / PERIOD_S
    t1, t2 = statistics.median(times[1]), statistics.median(times[2])
    print(f"{args.landings} landings, 20 s after touchdown each ({ticks:.0f} ticks on average), "
          f"median of {args.repeats}")
    print(f"  1 process   {t1:6.2f} s   {args.landings / t1:6.1f} landings/s per core   "
          f"{t1 / args.landings / ticks * 1e9:6.0f} ns per tick   goal >= 20 per core")
    print(f"  2 processes {t2:6.2f} s   {args.landings / t2:6.1f} landings/s            speed-up {t1 / t2:.2f}x"
          f"   goal >= 1.8x")


if __name__ == "__main__":
    main()
