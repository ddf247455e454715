#!/usr/bin/env python3
"""The fault soak (firmware_sim/emulator/soak.py): node, plant and ground with random faults on every ID,
both ways, every frame audited by what its receiver did with it.

    .venv/bin/python tools/soak.py --ticks 1000000 [--seed 1] [--rate 0.01] [--json out/soak.json]
    .venv/bin/python tools/soak.py --ticks 1000000 --realtime     # two processes at 1 kHz (about 17 min)

Prints the figures (ticks, ticks ACTIVE, faults injected per class, what the receivers counted per
class and reason, forged frames taken, ticks to zero torque after a dropout past the stale budget)
and the invariants; exit status 1 if one failed. tests/hil/test_soak.py runs short ones.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys

from firmware_sim.emulator.soak import soak, soak_realtime

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rate", type=float, default=0.01, help="chance of a fault per frame sent (the ground's x10)")
    ap.add_argument("--dropouts", type=float, default=5e-4, help="chance per tick of a sensor dropout at the plant")
    ap.add_argument("--realtime", action="store_true", help="node and plant as two processes at 1 kHz on "
                    "udp_multicast (default: lockstep, three threads on python-can's virtual bus)")
    ap.add_argument("--json", type=pathlib.Path, default=None)
    ap.add_argument("--scenario", type=pathlib.Path, default=ROOT / "configs" / "scenarios" / "short_drop_case_a.yaml")
    args = ap.parse_args()
    run = soak_realtime if args.realtime else soak
    figures = run(args.scenario, args.ticks, seed=args.seed, rate=args.rate, dropouts_per_tick=args.dropouts)
    text = json.dumps(figures, indent=2)
    print(text)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    return 0 if figures["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
