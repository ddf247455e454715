#!/usr/bin/env python3
"""The node's frame coding in Python: the core's codec (lrt_codec.c, through lander_rt.core) against the
DBC's rule written in Python (the codec before it moved into the core), side by side in one process.

    .venv/bin/python benchmarks/bench_codec.py [--calls 20000] [--repeats 7]

For HipState (three signals) and TorqueCommand (six): encode and decode, each timed alternately for
both, medians over repeats of the mean per call (us). The Python rule is tests/unit/test_protocol.py's
reference (the same bytes and values: that test proves it). Prints each and the ratio.
"""
from __future__ import annotations

import argparse
import statistics
import time

from lander_rt.protocol import e2e
from lander_rt.protocol.codec import default_protocol


def python_encode(m, values, counter, crc_start):
    raw = (counter % 15) << 8
    for s, v in zip(m.signals, values):
        if not s.minimum <= v <= s.maximum:
            raise ValueError("outside its DBC range")
        raw |= (round((v - s.offset) / s.scale) & ((1 << s.length) - 1)) << s.start
    body = raw.to_bytes(m.length, "little")
    return bytes((e2e.p01_crc(body, crc_start),)) + body[1:]


def python_decode(m, data, crc_start):
    if e2e.p01_crc(data, crc_start) != data[0]:
        raise ValueError("CRC")
    raw = int.from_bytes(data, "little")
    out = []
    for s in m.signals:
        v = (raw >> s.start) & ((1 << s.length) - 1)
        if s.signed and v & (1 << (s.length - 1)):
            v -= 1 << s.length
        phys = v * s.scale + s.offset
        if not s.minimum <= phys <= s.maximum:
            raise ValueError("RANGE")
        out.append(phys)
    return data[1] & 0x0F, tuple(out)


def per_call_us(fn, calls: int) -> float:
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    p = default_protocol()
    cases = {"HipState": (0.7, -1.2, 1), "TorqueCommand": (100.0, -200.0, 0, 0, 0, 0)}
    print(f"per call, us (median of {args.repeats} repeats of {args.calls} calls, both timed alternately in this run)")
    print(f"  {'':28s} {'Python rule':>12s} {'core':>8s} {'ratio':>7s}")
    for name, values in cases.items():
        m = p[name]
        start = m._start(7)
        frame = m.encode(values, 3, 7)
        assert python_encode(m, values, 3, start) == frame and python_decode(m, frame, start) == m.decode(frame, 7)
        pairs = {"encode": (lambda: python_encode(m, values, 3, start), lambda: m.encode(values, 3, 7)),
                 "decode": (lambda: python_decode(m, frame, start), lambda: m.decode(frame, 7))}
        for what, (py, core) in pairs.items():
            a, b = [], []
            for _ in range(args.repeats):
                a.append(per_call_us(py, args.calls))
                b.append(per_call_us(core, args.calls))
            ma, mb = statistics.median(a), statistics.median(b)
            print(f"  {name + ' ' + what:28s} {ma:12.2f} {mb:8.2f} {ma / mb:6.2f}x")


if __name__ == "__main__":
    main()
