#!/usr/bin/env python3
"""The node's wake-up lateness at 1 kHz, driven by a replayed recording, against an empty loop.

    .venv/bin/python benchmarks/bench_realtime.py [--seconds 5] [--rounds 3]

First records a real-time Case A short drop on python-can's virtual bus (node and plant as
two threads, --seconds of it). Then, alternating in rounds so that both see the same machine,
runs (a) the node in real time fed by that recording (ReplayFrameIO: frames released at their
recorded pace; no plant loop in the process) and (b) an empty PeriodicLoop with the same
period, and prints the wake-up lateness p50/p99/max of each and the ratio of the p99s.
Goal: the node's p99 within 1.2x of the empty loop's.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import tempfile
import threading
import time

import numpy as np

from firmware_sim.emulator.bus_plant import PlantEmulator, PlantSettings
from firmware_sim.leg.scenario import load_scenario
from lander_rt import bus as canbus
from lander_rt.core import Controller
from lander_rt.loop import PERIOD_S, PeriodicLoop
from lander_rt.node import ControllerNode, NodeSettings, run_realtime
from lander_rt.protocol.codec import default_protocol

ROOT = pathlib.Path(__file__).resolve().parent.parent
SETTINGS = NodeSettings(stale_budget_ticks=10, watchdog_s=0.5)


def record(sc, path: pathlib.Path) -> None:
    proto = default_protocol()
    b1, b2 = canbus.open_bus("virtual", "bench-rt"), canbus.open_bus("virtual", "bench-rt")
    try:
        node = ControllerNode(Controller(sc.lander, sc.gains), proto, SETTINGS, armed=True)
        io = canbus.frame_io(b1, record=str(path))
        plant = PlantEmulator(sc, canbus.frame_io(b2), proto, PlantSettings(stale_budget_ticks=10))
        done = threading.Event()
        th = threading.Thread(target=run_realtime, args=(node, io), kwargs={"stop": done.is_set}, daemon=True)
        th.start()
        time.sleep(0.05)
        plant.run_realtime()
        done.set()
        th.join(5)
        io.close()
    finally:
        b1.shutdown()
        b2.shutdown()


def lateness_us(stats) -> np.ndarray:
    return stats.data[0, : min(stats.ticks, stats.capacity)] / 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(ROOT / "configs/scenarios/short_drop_case_a.yaml").with_overrides(duration_s=args.seconds)
    ticks = int(args.seconds * 1000)
    proto = default_protocol()
    node_runs, empty_runs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        rec = pathlib.Path(tmp) / "run.log"
        record(sc, rec)
        for _ in range(args.rounds):
            node = ControllerNode(Controller(sc.lander, sc.gains), proto, SETTINGS, armed=True)
            replay = canbus.ReplayFrameIO(str(rec))
            loop = PeriodicLoop(PERIOD_S, capacity=ticks)
            run_realtime(node, replay, ticks, loop=loop)
            node_runs.append(lateness_us(loop.stats))
            empty = PeriodicLoop(PERIOD_S, capacity=ticks)
            empty.run(lambda t, d: None, lambda t, d, x: None, lambda t, c: None, n_ticks=ticks)
            empty_runs.append(lateness_us(empty.stats))
    print(f"wake-up lateness at 1 kHz, {ticks} ticks x {args.rounds} rounds, alternating (us)")
    rows = []
    for name, runs in (("node, replayed recording", node_runs), ("empty loop", empty_runs)):
        p50 = statistics.median(float(np.percentile(r, 50)) for r in runs)
        p99 = statistics.median(float(np.percentile(r, 99)) for r in runs)
        mx = statistics.median(float(r.max()) for r in runs)
        rows.append(p99)
        print(f"  {name:<26} p50 {p50:8.1f}   p99 {p99:8.1f}   max {mx:9.1f}   (medians over rounds)")
    print(f"  ratio of p99s (node / empty)  {rows[0] / rows[1]:.2f}   goal <= 1.2")


if __name__ == "__main__":
    main()
