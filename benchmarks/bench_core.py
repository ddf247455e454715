#!/usr/bin/env python3
"""Cost of one impedance-torque evaluation: C loop, Python through cffi, numpy reference.

    .venv/bin/python benchmarks/bench_core.py [--repeats 7]

All three are measured in this one run, medians over repeats, and printed side by
side with their ratios (the machine is shared and noisy: compare ratios, not runs).
Goals: < 1 us in C, < 3 us per Python call, cffi >= 30x the numpy reference.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import subprocess
import sys
import tempfile
import timeit

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))  # the numpy reference lives with the tests

import reference  # noqa: E402

from lander_rt import config  # noqa: E402
from lander_rt._build_core import COMPILE_ARGS  # noqa: E402
from lander_rt.core import Controller  # noqa: E402


def c_loop_ns(repeats: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        exe = pathlib.Path(tmp) / "bench_core"
        subprocess.run(["gcc", *COMPILE_ARGS, "-I", str(ROOT / "csrc"), str(ROOT / "benchmarks" / "bench_core.c"),
                        str(ROOT / "csrc" / "lrt_model.c"), str(ROOT / "csrc" / "lrt_impedance.c"), "-lm",
                        "-o", str(exe)], check=True)
        out = subprocess.run([str(exe), "2000000", str(repeats)], check=True, capture_output=True, text=True)
        return float(out.stdout)


def per_call_ns(fn, number: int, repeats: int) -> float:
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeats)) / number * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()

    lander = config.load_lander(ROOT / "configs" / "lander.yaml")
    gains = config.load_gains(ROOT / "configs" / "gains" / "case_a.yaml")
    ctl = Controller(lander, gains)
    leg = reference.Leg.from_config(lander.leg)
    g = {"m_fx": gains.m_fx_kg, "m_fy": gains.m_fy_kg, "b_fx": gains.b_fx_nspm, "b_fy": gains.b_fy_nspm,
         "k_fx": gains.k_fx_npm, "k_fy": gains.k_fy_npm}
    ref = ctl.reference_pose
    torque = ctl.torque

    c_ns = c_loop_ns(args.repeats)
    cffi_ns = per_call_ns(lambda: torque(0.70, 0.71, 0.01, -0.02, 424.3, 1.0), 100_000, args.repeats)
    empty_ns = per_call_ns(lambda: None, 100_000, args.repeats)
    numpy_ns = per_call_ns(lambda: reference.impedance_torque(leg, g, ref, (0.70, 0.71), (0.01, -0.02),
                                                              (424.3, 1.0)), 2_000, args.repeats)
    print(f"impedance torque, one evaluation (median of {args.repeats} repeats, this run)")
    print(f"  C loop (COMPILE_ARGS)          {c_ns:10.1f} ns   goal < 1000 ns")
    print(f"  Python -> cffi (Controller)    {cffi_ns:10.1f} ns   goal < 3000 ns"
          f"   (of which an empty Python call: {empty_ns:.1f} ns)")
    print(f"  numpy reference                {numpy_ns:10.1f} ns")
    print(f"  ratio cffi / C                 {cffi_ns / c_ns:10.1f} x")
    print(f"  ratio numpy / cffi             {numpy_ns / cffi_ns:10.1f} x   goal >= 30 x")


if __name__ == "__main__":
    main()
