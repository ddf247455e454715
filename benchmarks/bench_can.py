#!/usr/bin/env python3
"""Per-tick CAN I/O on SocketCAN: the node's hot path against python-can + cantools and raw sockets.

    tools/vcan_vm.sh --run .venv/bin/python benchmarks/bench_can.py [--ticks 2000]

Needs vcan0 (the VM here: inside the emulated VM everything is many times slower, so only
ratios measured in the same run mean anything). One process: a raw AF_CAN socket plays the
plant and sends one tick's three state frames; then three receivers, interleaved tick by
tick, each read the three frames and answer one command frame:

- raw: AF_CAN socket recv + struct unpack; struct pack + send (the floor);
- python-can + cantools: SocketcanBus.recv + Database.decode_message per frame;
  Database.encode_message + SocketcanBus.send;
- node: the node's SocketcanFrameIO (python-can's own socket, precompiled struct) with
  ControllerNode.ingest (E2E CRC, counter, range) = read; ControllerNode.update (the core's
  law, one cffi call) = update; command_frame + send = write.

Prints medians per tick (us) and the I/O (read + write) ratios against raw.
Goal: the node's I/O within 5x of raw (plain python-can with cantools: about 25x).
"""
from __future__ import annotations

import argparse
import pathlib
import socket
import statistics
import struct
import time

import can
import cantools

from lander_rt import bus as canbus
from lander_rt import config
from lander_rt.core import Controller
from lander_rt.node import ControllerNode, NodeSettings
from lander_rt.protocol.codec import DBC_PATH, STATE_FRAMES, default_protocol

ROOT = pathlib.Path(__file__).resolve().parent.parent
FRAME = struct.Struct("=IB3x8s")
ns = time.perf_counter_ns


def raw_socket(channel: str) -> socket.socket:
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((channel,))
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--channel", default="vcan0")
    args = ap.parse_args()
    proto = default_protocol()
    db = cantools.database.load_file(str(DBC_PATH))
    lander = config.load_lander(ROOT / "configs/lander.yaml")
    gains = config.load_gains(ROOT / "configs/gains/case_a.yaml")
    node = ControllerNode(Controller(lander, gains), proto, NodeSettings(watchdog_s=3600.0, peer_limit_s=3600.0, stale_budget_ticks=13),
                          armed=True)
    plant = raw_socket(args.channel)
    raw = raw_socket(args.channel)
    pc_bus = canbus.open_bus("socketcan", args.channel)
    node_bus = canbus.open_bus("socketcan", args.channel)
    node_io = canbus.frame_io(node_bus)
    assert type(node_io).__name__ == "SocketcanFrameIO"
    ids = [proto[n].frame_id for n in STATE_FRAMES]
    cmd_id = proto["TorqueCommand"].frame_id
    cmd_msg = db.get_message_by_frame_id(cmd_id)
    results = {"raw": [], "python-can + cantools": [], "node": []}
    try:
        for tick in range(args.ticks):
            counter = tick % 15
            frames = [proto["HipState"].encode((0.70, 0.01, 1.0), counter), proto["KneeState"].encode((0.71, -0.02, 1.0), counter),
                      proto["FootForce"].encode((120.0, 2.0, 1.0), counter)]
            for fid, data in zip(ids, frames):
                plant.send(FRAME.pack(fid, 8, data))
            # raw
            t0 = ns()
            got = [FRAME.unpack(raw.recv(16)) for _ in range(3)]
            t1 = ns()
            raw.send(FRAME.pack(cmd_id, 8, got[2][2]))
            t2 = ns()
            results["raw"].append((t1 - t0, 0, t2 - t1))
            # python-can + cantools
            t0 = ns()
            for _ in range(3):
                m = pc_bus.recv(1.0)
                db.decode_message(m.arbitration_id, m.data)
            t1 = ns()
            data = cmd_msg.encode({"Crc": 0, "Counter": counter, "TauHip": 1.0, "TauKnee": 2.0, "Saturated": 0,
                                   "NearSingular": 0, "JointLimit": 0, "Nonfinite": 0})
            pc_bus.send(can.Message(arbitration_id=cmd_id, data=data, is_extended_id=False))
            t2 = ns()
            results["python-can + cantools"].append((t1 - t0, 0, t2 - t1))
            # node
            t0 = ns()
            n = 0
            while n < 3:  # the node's drain: read what is queued
                f = node_io.recv(0.0)
                if f is not None:
                    node.ingest(f.frame_id, f.data, tick)
                    n += 1
            t1 = ns()
            tau = node.update(tick)
            t2 = ns()
            node_io.send(cmd_id, node.command_frame(tau))
            t3 = ns()
            results["node"].append((t1 - t0, t2 - t1, t3 - t2))
            while True:  # the plant side drains the three commands
                try:
                    plant.recv(16, socket.MSG_DONTWAIT)
                except BlockingIOError:
                    break
    finally:
        pc_bus.shutdown()
        node_bus.shutdown()
    assert node.state.name == "ACTIVE" and node.report.rejected.total == 0, (node.state, node.report.rejected.by_frame())
    print(f"per-tick CAN I/O on {args.channel}, {args.ticks} ticks, medians (us), interleaved in one run")
    floor = None
    for name, rows in results.items():
        read = statistics.median(r[0] for r in rows) / 1e3
        update = statistics.median(r[1] for r in rows) / 1e3
        write = statistics.median(r[2] for r in rows) / 1e3
        io = read + write
        floor = floor or io
        print(f"  {name:<22} read {read:8.1f}  update {update:7.1f}  write {write:7.1f}   "
              f"I/O {io:8.1f}   {io / floor:5.1f}x raw")


if __name__ == "__main__":
    main()
