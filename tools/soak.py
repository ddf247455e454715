#!/usr/bin/env python3
"""The fault soak (firmware_sim/soak.py): node and plant in lockstep with random faults.

    .venv/bin/python tools/soak.py --ticks 1000000 [--seed 1] [--rate 0.01] [--json out/soak.json]

Prints the figures (ticks, ticks ACTIVE, faults injected and detected by class, ticks to the safe
state) and the invariants; exit status 1 if one failed. tests/hil/test_soak.py runs a short one.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

from firmware_sim.soak import soak

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rate", type=float, default=0.01, help="chance of a fault per state frame")
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--scenario", type=pathlib.Path, default=ROOT / "configs" / "scenarios" / "short_drop_case_a.yaml")
    args = ap.parse_args()
    figures = soak(args.scenario, args.ticks, seed=args.seed, rate=args.rate)
    text = json.dumps(figures, indent=2)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    return 0 if figures["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
