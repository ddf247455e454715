#!/usr/bin/env python3
"""The tripod's envelope landings per second: the fast engine against the fused one, side by side.

    .venv/bin/python benchmarks/bench_tripod_engine.py [--landings 20] [--repeats 3] [--previous DIR]

The grid of benchmarks/bench_envelope.py: Case A short drops tilted 10 degrees toward leg 0
(configs/scenarios/tripod_tilt10.yaml) touching down at descent velocities from -0.3 to -1.2 m/s,
20 s after touchdown each, early verdicts off (every landing costs the same), each flown as the
envelope flies it (firmware_sim.studies.envelope.point_scenario, TripodRun, no log), one process.
Two engines (lrt_tripod_params.engine), timed alternately in this run, medians over repeats:

- fast (the default, LRT_ENGINE_FAST): each RK4 stage's sines and cosines of the joints turned from
  the step start's by the stage's increments, carried from step to step and tick to tick
  (lrt_tripod_state.trig, computed anew from libm every LRT_PLANT_TRIG_RESYNC_TICKS advances);
- fused (``fused_engine``, LRT_ENGINE_FUSED): libm's at every evaluation, bit for bit the engine of
  the releases before the fast one.

``--previous DIR`` also times an older installation of the package (``pip install --no-deps
--target DIR <commit>``) in subprocesses alternating with this one, and checks that its landings
are the fused engine's to the bit: every row of every landing's log (a SHA-256 of the log). The
agreement of the two engines' verdicts and metrics is benchmarks/tripod_engine_agreement.py's.
Goal (issue 23): at least 3x the envelope landings per second of the engine before.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parent.parent


def scenarios(n: int):
    from firmware_sim.studies import envelope as ts

    step = 0.9 / max(n - 1, 1)
    velocities = [round(-0.3 - i * step, 6) for i in range(n)]
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "tripod.yaml"
        path.write_text(yaml.safe_dump({
            "tripod_scenario": str(ROOT / "configs/scenarios/tripod_tilt10.yaml"),
            "x": {"key": "tilt_deg", "values": [10.0]}, "y": {"key": "descent_velocity_mps", "values": velocities},
            "after_touchdown_s": 20.0, "early_verdict": False}))
        env = ts.load_envelope(path)
        return [ts.point_scenario(env, 10.0, v) for v in velocities]


def fly(scs, fused: bool | None, logged: bool = False) -> tuple[float, list[str], int]:
    """Wall time of flying every scenario whole, each log's SHA-256 (logged) and the ticks flown.
    fused None: the installation's default engine (an older one has no choice)."""
    from firmware_sim.tripod.landing import N_COLUMNS, TripodRun

    kw = {} if fused is None else {"fused_engine": fused}
    hashes, ticks = [], 0
    t0 = time.perf_counter()
    for sc in scs:
        run = TripodRun(sc, **kw)
        log = np.empty((run.n_ticks, N_COLUMNS)) if logged else None
        ran = run.run(run.n_ticks, log)
        ticks += ran
        if logged:
            hashes.append(hashlib.sha256(log[:ran].tobytes()).hexdigest())
    return time.perf_counter() - t0, hashes, ticks


def child(n: int, fused: bool | None, logged: bool) -> None:
    """--child: one timing (or the logs' hashes) of this process's installation, JSON on stdout."""
    scs = scenarios(n)
    fly(scs[:1], fused)
    wall, hashes, _ = fly(scs, fused, logged)
    print(json.dumps({"wall": wall, "hashes": hashes}))


def run_child(n: int, pythonpath: str | None, fused: bool | None = None, logged: bool = False) -> dict:
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    else:
        env.pop("PYTHONPATH", None)
    cmd = [sys.executable, __file__, "--child", "--landings", str(n)] + (["--fused"] if fused else []) \
        + (["--logged"] if logged else [])
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd="/")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--landings", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--previous", type=pathlib.Path, default=None,
                    help="an older installation (pip install --target DIR) to time beside this one")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--fused", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--logged", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.previous is not None and not (args.previous / "firmware_sim").is_dir():
        ap.error(f"--previous {args.previous}: not an installation of the package (pip install --no-deps --target DIR "
                 "<commit>: DIR/firmware_sim)")
    if args.child:
        child(args.landings, True if args.fused else None, args.logged)
        return
    scs = scenarios(args.landings)
    fly(scs[:2], False)
    fly(scs[:2], True)
    times: dict[str, list[float]] = {"fused": [], "fast": []}
    for _ in range(args.repeats):
        for name, fused in (("fused", True), ("fast", False)):
            wall, _, ticks = fly(scs, fused)
            times[name].append(wall)
            if name == "fused":
                fused_ticks = ticks
            else:
                assert ticks == fused_ticks, "the engines flew different numbers of ticks"
    med = {k: statistics.median(v) for k, v in times.items()}
    per_landing = fused_ticks / args.landings
    print(f"{args.landings} tripod envelope landings, 20 s after touchdown ({per_landing:.0f} ticks each), one process, "
          f"median of {args.repeats}")
    for name in ("fused", "fast"):
        print(f"  {name:<10} {med[name]:6.3f} s  {args.landings / med[name]:6.1f} landings/s  "
              f"{med[name] / fused_ticks * 1e9:6.0f} ns per tick")
    print(f"  fast / fused: {med['fused'] / med['fast']:.2f}x")
    if args.previous is not None:
        prev, now = [], []
        for _ in range(args.repeats):
            prev.append(run_child(args.landings, str(args.previous))["wall"])
            now.append(run_child(args.landings, None)["wall"])
        p = run_child(args.landings, str(args.previous), logged=True)
        f = run_child(args.landings, None, fused=True, logged=True)
        same = p["hashes"] == f["hashes"]
        mp, mc = statistics.median(prev), statistics.median(now)
        print(f"  previous installation ({args.previous}): {mp:6.3f} s  {args.landings / mp:6.1f} landings/s; "
              f"this one {mc:6.3f} s  {args.landings / mc:6.1f} landings/s: {mp / mc:.2f}x   goal >= 3x")
        print(f"  the previous installation's logs are the fused engine's to the bit: {'yes' if same else 'NO'}")
        if not same:
            sys.exit(1)


if __name__ == "__main__":
    main()
