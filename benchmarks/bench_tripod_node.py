#!/usr/bin/env python3
"""The node's per-tick CPU for a tripod's three legs on three buses against one leg on one bus.

    .venv/bin/python benchmarks/bench_tripod_node.py                 # natively: python-can's virtual bus
    tools/vcan_vm.sh --run .venv/bin/python benchmarks/bench_tripod_node.py --interface socketcan

On SocketCAN the tripod uses vcan0..vcan2 and the single leg vcan3 (created if missing: every
socket of an interface hears every frame on it, so the two nodes must not share one).

One process, the two nodes interleaved tick by tick in the same run. The test plays the plant:
each tick it sends every leg's three state frames on that leg's bus (and, for the tripod, the
IMU's two frames on bus 0 every 10th tick, as the tripod plant does); then each node does what
its real-time loop does in one tick, timed by phase:

- read: drain its bus or buses (FrameIO.recv_any or MultiFrameIO.recv_any: on SocketCAN the
  raw sockets, one poll over the three) and ingest every frame (E2E CRC, counter, range);
- update: the laws (one cffi call per leg) and the lifecycle step (lrt_supervisor_step, or
  lrt_tripod_lifecycle_step over three);
- write: each bus's TorqueCommand (and the 10 Hz ControllerStatus on its ticks).

No phase waits: every frame is queued before the node reads. Prints the medians over repeats of
the per-tick median (us) of each phase and of the sum, and the ratio of the tripod's sum to the
single leg's. Goal (issue 13): the three legs within 3.5x of one leg.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import subprocess
import time

from lander_rt import bus as canbus
from lander_rt import config
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings
from lander_rt.protocol.codec import default_protocol
from lander_rt.protocol.imu import attitude_signals

ROOT = pathlib.Path(__file__).resolve().parent.parent
LEGS = 3
ns = time.perf_counter_ns


def state_frames(proto, counter: int, leg: int) -> list[tuple[int, bytes]]:
    """One leg's three state frames of a tick (slightly different per leg: the legs differ)."""
    d = 0.01 * leg
    return [(proto["HipState"].frame_id, proto["HipState"].encode((0.70 + d, 0.01, 1.0), counter)),
            (proto["KneeState"].frame_id, proto["KneeState"].encode((0.71 - d, -0.02, 1.0), counter)),
            (proto["FootForce"].frame_id, proto["FootForce"].encode((120.0 + 10 * leg, 2.0, 1.0), counter))]


def imu_frames(proto, counter: int) -> list[tuple[int, bytes]]:
    return [(proto["ImuAttitude"].frame_id, proto["ImuAttitude"].encode(attitude_signals((1.0, 0.0, 0.0, 0.05)), counter)),
            (proto["ImuRate"].frame_id, proto["ImuRate"].encode((0.001, -0.002, 0.0), counter))]


def ensure_vcan(name: str) -> None:
    """A vcan interface for the single leg (root: tools/vcan_vm.sh runs this as root in its VM)."""
    if subprocess.run(["ip", "link", "show", name], capture_output=True).returncode == 0:
        return
    for cmd in (["ip", "link", "add", "dev", name, "type", "vcan"], ["ip", "link", "set", "up", name]):
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"cannot create {name} ({done.stderr.strip()}): create it as root, or give "
                             f"--single-channel an up vcan interface that the tripod's channels do not use")


def open_pair(interface: str, channels: list[str]):
    """The plant's buses and the node's transport on the same channels."""
    plant = [canbus.open_frame_io(interface, c) for c in channels]
    if len(channels) == 1:
        node = canbus.open_frame_io(interface, channels[0])
    else:
        node = canbus.open_buses(interface, channels)
    return plant, node


def one_tick(node: ControllerNode, io, plant, proto, tick: int, legs: int) -> tuple[int, int, int]:
    counter = tick % 15
    expected = 0
    for leg in range(legs):
        frames = state_frames(proto, counter, leg)
        if legs > 1 and leg == 0 and tick % 10 == 0:
            frames += imu_frames(proto, (tick // 10) % 15)
        for fid, data in frames:
            plant[leg].send(fid, data)
        expected += len(frames)
    t0 = ns()
    n = 0
    while n < expected:
        got = io.recv_any(0.0)
        if got is not None:
            bus, f = got
            node.ingest(f.frame_id, f.data, tick, bus=bus)
            n += 1
    t1 = ns()
    tau = node.update(tick)
    t2 = ns()
    node.send_tick(io, tick, tau, tick % 100 == 0)
    t3 = ns()
    for p in plant:  # the plant's side drains the commands (not timed)
        while p.recv(0.0) is not None:
            pass
    return t1 - t0, t2 - t1, t3 - t2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--interface", default="virtual", choices=["virtual", "socketcan"])
    ap.add_argument("--channels", default=None, help="three channels (default: vcan0,vcan1,vcan2 on socketcan; "
                    "three virtual channels otherwise); the single leg has its own (--single-channel)")
    ap.add_argument("--single-channel", default="vcan3", help="socketcan: the single leg's bus (created as a vcan "
                    "if missing; default vcan3)")
    ap.add_argument("--ticks", type=int, default=2000, help="ticks per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    channels = (args.channels.split(",") if args.channels else
                ["vcan0", "vcan1", "vcan2"] if args.interface == "socketcan" else [f"bench-{i}" for i in range(LEGS)])
    # The single leg on a bus of its own (on SocketCAN every socket of an interface hears every frame).
    single_channels = [args.single_channel] if args.interface == "socketcan" else ["bench-single"]
    if args.interface == "socketcan":
        ensure_vcan(args.single_channel)
    proto = default_protocol()
    lander = config.load_lander(ROOT / "configs/lander.yaml")
    gains = config.load_gains(ROOT / "configs/gains/case_a.yaml")
    settings = NodeSettings(watchdog_s=3600.0, peer_limit_s=3600.0, stale_budget_ticks=13)
    single_plant, single_io = open_pair(args.interface, single_channels)
    tripod_plant, tripod_io = open_pair(args.interface, channels)
    medians = {"single leg": [], "tripod": []}
    try:
        for _ in range(args.repeats):
            nodes = {"single leg": (ControllerNode(Controller(lander, gains), proto, settings, armed=True), single_io,
                                    single_plant, 1),
                     "tripod": (ControllerNode(Controller(lander, gains), proto, settings, armed=True, legs=LEGS),
                                tripod_io, tripod_plant, LEGS)}
            rows = {name: [] for name in nodes}
            for tick in range(args.ticks):
                for name, (node, io, plant, legs) in nodes.items():
                    rows[name].append(one_tick(node, io, plant, proto, tick, legs))
            for name, (node, *_rest) in nodes.items():
                assert node.state.name == "ACTIVE" and node.report.rejected.total == 0, \
                    (name, node.state, node.report.rejected.by_frame())
                r = rows[name]
                medians[name].append([statistics.median(x[i] for x in r) / 1e3 for i in range(3)]
                                     + [statistics.median(sum(x) for x in r) / 1e3])
    finally:
        for io in (single_io, tripod_io, *single_plant, *tripod_plant):
            io.close()
    print(f"node per-tick CPU on {args.interface} ({','.join(channels)}), {args.repeats} repeats x {args.ticks} "
          f"ticks, interleaved; medians over repeats of per-tick medians (us)")
    sums = {}
    for name, reps in medians.items():
        read, update, write, total = (statistics.median(r[i] for r in reps) for i in range(4))
        sums[name] = total
        spread = f"{min(r[3] for r in reps):.1f}-{max(r[3] for r in reps):.1f}"
        print(f"  {name:<11} read {read:7.1f}  update {update:7.1f}  write {write:7.1f}   tick {total:7.1f} "
              f"(repeats {spread})")
    ratios = [t[3] / s[3] for s, t in zip(medians["single leg"], medians["tripod"])]
    print(f"  tripod / single leg: {sums['tripod'] / sums['single leg']:.2f}x (per repeat "
          f"{min(ratios):.2f}-{max(ratios):.2f}x; goal <= 3.5x)")


if __name__ == "__main__":
    main()
