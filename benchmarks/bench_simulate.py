#!/usr/bin/env python3
"""Lockstep landing speed: simulated seconds per wall-clock second, full Case A scenario.

    .venv/bin/python benchmarks/bench_simulate.py [--repeats 5] [--scenario FILE]

Medians over repeats, all measured in this run: the C tick loop alone (with logging),
the whole ``simulate()`` (configuration, loop, summary), and, once, the command's
report (CSV and four figures), which is not part of the simulation speed.
Goal: at least 100x real time.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import tempfile
import time

import numpy as np

from firmware_sim.cli import report
from firmware_sim.leg.landing import N_COLUMNS
from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import LockstepRun, simulate
from lander_rt.loop import PERIOD_S

ROOT = pathlib.Path(__file__).resolve().parent.parent


def c_loop_seconds(sc) -> float:
    run = LockstepRun(sc)
    log = np.empty((run.n_ticks, N_COLUMNS))
    t0 = time.perf_counter()
    run.run(run.n_ticks, log)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", type=pathlib.Path, default=ROOT / "configs/scenarios/case_a.yaml")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    sim_s = sc.scenario.duration_s
    ticks = int(round(sim_s / PERIOD_S))

    loop = statistics.median(c_loop_seconds(sc) for _ in range(args.repeats))
    whole = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        landing = simulate(sc)
        whole.append(time.perf_counter() - t0)
    whole_s = statistics.median(whole)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        report.write_all(landing, pathlib.Path(tmp))
        report_s = time.perf_counter() - t0

    print(f"{sc.name}: {sim_s:g} s simulated, {ticks} ticks of 1 ms, "
          f"{sc.scenario.substeps_per_tick} RK4 substeps each (median of {args.repeats})")
    print(f"  C tick loop               {loop:8.3f} s wall  {sim_s / loop:8.0f}x real time  "
          f"{loop / ticks * 1e9:7.0f} ns per tick")
    print(f"  simulate() (whole)        {whole_s:8.3f} s wall  {sim_s / whole_s:8.0f}x real time   goal >= 100x")
    print(f"  report (CSV + 4 figures)  {report_s:8.3f} s wall  (once; not part of the simulation)")


if __name__ == "__main__":
    main()
