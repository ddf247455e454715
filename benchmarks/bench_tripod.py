#!/usr/bin/env python3
"""The tripod's lockstep tick in C (plant and three laws) against the single leg's (plant and one
law), side by side in one process: benchmarks/bench_tripod.c, built here with the flags of the
installed modules (gcc and lander_rt/_build_core.py's COMPILE_ARGS).

    .venv/bin/python benchmarks/bench_tripod.py [--repeats 15]

Two phases of the Case A short drop, each timed alternately for both, medians over repeats:
the first 0.5 s from release (24 ms of fall, then in contact: the compression and the rebound)
and the first 20 s (mostly the ballistic flight between the rebound at 0.5 s and the return at
17.7 s). The tripod twice: its fast engine (the default) and its fused one (LRT_ENGINE_FUSED).
Goal (issue 23): the tripod within 4x of the single leg's fast engine.
"""
from __future__ import annotations

import argparse
import pathlib
import subprocess
import tempfile

from lander_rt._build_core import COMPILE_ARGS

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCES = ["benchmarks/bench_tripod.c", "csrc/lrt_model.c", "csrc/lrt_impedance.c",
           "firmware_sim/csrc/lrt_plant.c", "firmware_sim/csrc/lrt_tripod.c"]
PHASES = {"contact (first 0.5 s)": (500, 40), "landing (first 20 s)": (20_000, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        exe = pathlib.Path(tmp) / "bench_tripod"
        subprocess.run(["gcc", *COMPILE_ARGS, "-I", str(ROOT / "csrc"), "-I", str(ROOT / "firmware_sim" / "csrc"),
                        *(str(ROOT / s) for s in SOURCES), "-lm", "-o", str(exe)], check=True)
        print(f"lockstep tick in C, ns (median of {args.repeats} repeats, all three timed alternately in this run; "
              "tripod: its fast engine, the default; fused: LRT_ENGINE_FUSED, the engine before it)")
        print(f"  {'phase':24s} {'single leg':>11s} {'tripod':>9s} {'ratio':>7s} {'fused':>9s} {'ratio':>7s} "
              f"{'fused / tripod':>15s} {'tripod x real time':>19s}")
        for phase, (ticks, runs) in PHASES.items():
            out = subprocess.run([str(exe), str(ticks), str(runs), str(args.repeats)], check=True,
                                 capture_output=True, text=True).stdout.split()
            single, tripod, fused = float(out[0]), float(out[1]), float(out[2])
            print(f"  {phase:24s} {single:11.0f} {tripod:9.0f} {tripod / single:6.2f}x {fused:9.0f} "
                  f"{fused / single:6.2f}x {fused / tripod:14.2f}x {1e6 / tripod:18.0f}x")
        print("  goal (issue 23): the tripod's ratio <= 4x the single leg's")


if __name__ == "__main__":
    main()
