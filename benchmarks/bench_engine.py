#!/usr/bin/env python3
"""The batch engine's landings per second: the fast engine against the fused one, side by side.

    .venv/bin/python benchmarks/bench_engine.py [--landings 20] [--repeats 5] [--previous DIR]

Each landing is Case A touching down at a descent velocity between -0.4 and -1.4 m/s, integrated
for 30 s after touchdown (the sweep file's; no early verdict: every landing costs the same), as a sweep or a
robustness study flies it (firmware_sim/leg/simulate.py LockstepRun, one process). Two engines, timed
alternately in this run, medians over repeats:

- fast (the default, LRT_ENGINE_FAST): each RK4 stage's sines and cosines from the step start's,
  turned by the stage's angle increment, and the solve by eliminating y_b (one division);
- fused (``fused_engine``, LRT_ENGINE_FUSED): each stage's sines and cosines from libm and a
  Cholesky solve, bit for bit the engine of the releases before the fast one.

The fast engine's landings must agree with the fused one's: the same verdict, every metric within
the tolerances of firmware_sim.leg.landing.ENGINE_TOLERANCES (checked here). ``--previous DIR`` also
times an older installation of the package (``pip install --no-deps --target DIR <commit>``) in
subprocesses alternating with this one, and checks that its landings are the fused engine's to the
bit and the fast engine's within the tolerances. Goal (issue 14): at least 2x the landings per
second of the engine before.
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
    from firmware_sim.studies import sweep as sw

    sweep = sw.load_sweep(SWEEP)
    gains = sweep.gain_sets()[0]
    return [sw.landing_scenario(sweep, round(-0.4 - i / max(n - 1, 1), 6), gains) for i in range(n)]


def fly(scs, fused: bool | None) -> tuple[float, list[np.ndarray], list[dict]]:
    """Wall time of flying every scenario whole, the last rows (state, forces, torques) and the
    summaries. fused None: the installation's default engine (an older one has no choice)."""
    from firmware_sim.leg.simulate import LockstepRun

    kw = {} if fused is None else {"fused_engine": fused}
    t0 = time.perf_counter()
    runs = []
    for sc in scs:
        run = LockstepRun(sc, **kw)
        run.run(run.n_ticks)
        runs.append(run)
    wall = time.perf_counter() - t0
    return wall, [r.last_row() for r in runs], [r.summary() for r in runs]


def child(n: int, fused: bool | None) -> None:
    """--child: one timing of this process's installation, JSON on stdout."""
    scs = scenarios(n)
    fly(scs[:1], fused)
    wall, ends, summaries = fly(scs, fused)
    print(json.dumps({"wall": wall, "ends": [e.tolist() for e in ends], "summaries": summaries}))


def run_child(n: int, pythonpath: str | None, fused: bool | None = None) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    cmd = [sys.executable, __file__, "--child", "--landings", str(n)] + (["--fused"] if fused else [])
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd="/")
    return json.loads(out.stdout.strip().splitlines()[-1])


def assert_agree(fast: list[dict], fused: list[dict], what: str) -> None:
    from firmware_sim.leg.landing import summaries_disagree

    for i, (a, b) in enumerate(zip(fast, fused)):
        diff = summaries_disagree(a, b)
        assert not diff, f"{what}, landing {i}: " + "; ".join(diff)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--landings", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--previous", type=pathlib.Path, default=None,
                    help="an older installation (pip install --target DIR) to time beside this one")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--fused", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.previous is not None and not (args.previous / "firmware_sim").is_dir():
        ap.error(f"--previous {args.previous}: not an installation of the package (pip install --no-deps --target DIR "
                 "<commit>: DIR/firmware_sim)")
    if args.child:
        child(args.landings, True if args.fused else None)
        return
    scs = scenarios(args.landings)
    ticks = sum(int(round(sc.scenario.duration_s / 1e-3)) for sc in scs) / len(scs)
    fly(scs[:2], False)
    fly(scs[:2], True)
    times = {"fast": [], "fused": []}
    for _ in range(args.repeats):
        for name, fused in (("fused", True), ("fast", False)):
            wall, _, summaries = fly(scs, fused)
            times[name].append(wall)
            if name == "fused":
                fused_summaries = summaries
            else:
                assert_agree(summaries, fused_summaries, "fast against fused")
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.landings} landings of Case A, 30 s after touchdown ({ticks:.0f} ticks each), one process, "
          f"median of {args.repeats}; every verdict the same, every metric within the tolerances")
    for name in ("fused", "fast"):
        print(f"  {name:<10} {med[name]:6.3f} s  {args.landings / med[name]:6.1f} landings/s  "
              f"{med[name] / args.landings / ticks * 1e9:6.0f} ns per tick")
    print(f"  fast / fused: {med['fused'] / med['fast']:.2f}x")
    if args.previous is not None:
        prev, now = [], []
        for _ in range(args.repeats):
            p = run_child(args.landings, str(args.previous))
            c = run_child(args.landings, None)
            prev.append(p["wall"])
            now.append(c["wall"])
            assert_agree(c["summaries"], p["summaries"], "this installation against the previous one")
        f = run_child(args.landings, None, fused=True)
        assert p["ends"] == f["ends"], "the previous installation's landings differ from the fused engine's bits"
        mp, mc = statistics.median(prev), statistics.median(now)
        print(f"  previous installation ({args.previous}): {mp:6.3f} s  {args.landings / mp:6.1f} landings/s; "
              f"this one {mc:6.3f} s  {args.landings / mc:6.1f} landings/s: {mp / mc:.2f}x   goal >= 2x; the previous "
              f"installation's landings are the fused engine's to the bit")


if __name__ == "__main__":
    main()
