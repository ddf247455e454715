#!/usr/bin/env python3
"""The batch engine's landings per second: the fused engine against the reference one, side by side.

    .venv/bin/python benchmarks/bench_engine.py [--landings 20] [--repeats 5] [--previous DIR]

Each landing is Case A touching down at a descent velocity between -0.4 and -1.4 m/s, integrated
for 30 s after touchdown (the sweep file's; no early verdict: every landing costs the same), as a sweep or a
robustness study flies it (firmware_sim/simulate.py LockstepRun, one process). Two engines, timed
alternately in this run, medians over repeats:

- fused (the default): each RK4 stage's M, C, J^T and foot position from one sine and cosine of
  q1, q2, q1 + q2, with sqrt(M11) once per tick, and each tick's contact force, log row and the
  law's terms likewise (firmware_sim/csrc/lrt_plant.c, lrt_sim.c; csrc/lrt_model.c);
- reference (``reference_engine``): each stage through the core's model functions one call each,
  as the plant did before.

Every verdict, metric and logged value must agree to the bit (checked here). ``--previous DIR``
also times an older installation of the package (``pip install --no-deps --target DIR <commit>``)
in subprocesses alternating with this one, and checks its landings give the same bits.
Goal: at least 2x the landings per second of the engine before the fused one.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
SWEEP = ROOT / "configs" / "sweeps" / "case_a_velocities.yaml"


def scenarios(n: int):
    from firmware_sim import sweep as sw

    sweep = sw.load_sweep(SWEEP)
    gains = sweep.gain_sets()[0]
    return [sw.landing_scenario(sweep, round(-0.4 - i / max(n - 1, 1), 6), gains) for i in range(n)]


def fly(scs, reference: bool | None) -> tuple[float, list[np.ndarray]]:
    """Wall time of flying every scenario whole, and the last rows (state, forces, torques)."""
    from firmware_sim.simulate import LockstepRun

    kw = {} if reference is None else {"reference_engine": reference}
    t0 = time.perf_counter()
    ends = []
    for sc in scs:
        run = LockstepRun(sc, **kw)
        run.run(run.n_ticks)
        ends.append(run.last_row())
    return time.perf_counter() - t0, ends


def child(n: int) -> None:
    """--child: one timing of this process's installation, JSON on stdout."""
    scs = scenarios(n)
    fly(scs[:1], None)
    wall, ends = fly(scs, None)
    print(json.dumps({"wall": wall, "ends": [e.tolist() for e in ends]}))


def run_child(n: int, pythonpath: str | None) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    out = subprocess.run([sys.executable, __file__, "--child", "--landings", str(n)], env=env, capture_output=True,
                         text=True, check=True, cwd="/")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--landings", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--previous", type=pathlib.Path, default=None,
                    help="an older installation (pip install --target DIR) to time beside this one")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.landings)
        return
    scs = scenarios(args.landings)
    ticks = sum(int(round(sc.scenario.duration_s / 1e-3)) for sc in scs) / len(scs)
    fly(scs[:2], False)
    fly(scs[:2], True)
    times = {"fused": [], "reference": []}
    for _ in range(args.repeats):
        for name, ref in (("reference", True), ("fused", False)):
            wall, ends = fly(scs, ref)
            times[name].append(wall)
            if name == "reference":
                reference_ends = ends
            else:
                assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(ends, reference_ends)), \
                    "the engines disagree"
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.landings} landings of Case A, 30 s after touchdown ({ticks:.0f} ticks each), one process, "
          f"median of {args.repeats}; every final state equal to the bit")
    for name in ("reference", "fused"):
        print(f"  {name:<10} {med[name]:6.3f} s  {args.landings / med[name]:6.1f} landings/s  "
              f"{med[name] / args.landings / ticks * 1e9:6.0f} ns per tick")
    print(f"  fused / reference: {med['reference'] / med['fused']:.2f}x")
    if args.previous is not None:
        prev, now = [], []
        for _ in range(args.repeats):
            p = run_child(args.landings, str(args.previous))
            c = run_child(args.landings, None)
            prev.append(p["wall"])
            now.append(c["wall"])
            assert p["ends"] == c["ends"], "the previous installation's landings differ"
        mp, mc = statistics.median(prev), statistics.median(now)
        print(f"  previous installation ({args.previous}): {mp:6.3f} s  {args.landings / mp:6.1f} landings/s; "
              f"this one {mc:6.3f} s  {args.landings / mc:6.1f} landings/s: {mp / mc:.2f}x, the same bits   "
              f"goal >= 2x")


if __name__ == "__main__":
    main()
