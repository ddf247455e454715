"""Worst-case CAN bus load of every frame the DBC puts on a bus, bus by bus.

A classic standard (11-bit) data frame with n data bytes takes at most
47 + 8n + floor((34 + 8n - 1) / 4) bits, interframe space and worst-case bit
stuffing included: 135 bits for n = 8. Cyclic frames count at their GenMsgCycleTime
(the 1 ms ones at the control rate); on-demand frames (no cycle time: NodeCommand) at
ON_DEMAND_HZ.
"""
from __future__ import annotations

from dataclasses import dataclass

from lander_rt.protocol.codec import Protocol

MAX_LOAD = 0.70      # a leg's bus must keep 30 % headroom
ON_DEMAND_HZ = 10.0  # the rate an on-demand frame is counted at (a ground station's commands)


def frame_bits(n_bytes: int) -> int:
    return 47 + 8 * n_bytes + (34 + 8 * n_bytes - 1) // 4


@dataclass(frozen=True)
class BusLoad:
    bus: int
    bitrate: int
    rows: tuple[tuple[str, int, float, float], ...]  # name, bits per frame, frames/s, bits/s

    @property
    def bits_per_second(self) -> float:
        return sum(r[3] for r in self.rows)

    @property
    def load(self) -> float:
        return self.bits_per_second / self.bitrate

    def table(self) -> str:
        lines = [f"{'frame':<18} {'bits':>5} {'per s':>7} {'bit/s':>9}"]
        lines += [f"{n:<18} {b:>5} {r:>7g} {bps:>9.0f}" for n, b, r, bps in self.rows]
        lines.append(f"bus {self.bus}: worst-case load {self.load * 100:.1f} % of {self.bitrate / 1e6:g} Mbit/s "
                     f"(limit {MAX_LOAD * 100:.0f} %)")
        return "\n".join(lines)


class BusOverloaded(ValueError):
    pass


def bus_load(protocol: Protocol, bitrate: int = 1_000_000, control_rate_hz: float = 1000.0, bus: int = 0) -> BusLoad:
    """Load of every frame the DBC puts on one bus; the 1 ms frames scale with the control rate."""
    rows = []
    for m in protocol.on_bus(bus):
        if not m.cycle_time_ms:
            rate = ON_DEMAND_HZ
        else:
            rate = control_rate_hz if m.cycle_time_ms == 1 else 1000.0 / m.cycle_time_ms
        bits = frame_bits(m.length)
        rows.append((m.name, bits, rate, bits * rate))
    return BusLoad(bus, bitrate, tuple(rows))


def bus_loads(protocol: Protocol, bitrate: int = 1_000_000, control_rate_hz: float = 1000.0) -> list[BusLoad]:
    """Every bus's load (the DBC's buses), bus 0 first."""
    return [bus_load(protocol, bitrate, control_rate_hz, b) for b in protocol.buses]


def check_bus_load(protocol: Protocol, bitrate: int = 1_000_000, control_rate_hz: float = 1000.0) -> BusLoad:
    """The most loaded bus's load, or BusOverloaded when any bus exceeds MAX_LOAD."""
    load = max(bus_loads(protocol, bitrate, control_rate_hz), key=lambda b: b.load)
    if load.load > MAX_LOAD:
        raise BusOverloaded(f"bus {load.bus} load {load.load * 100:.1f} % exceeds {MAX_LOAD * 100:.0f} % at "
                            f"{bitrate / 1e6:g} Mbit/s and {control_rate_hz:g} Hz:\n{load.table()}")
    return load
