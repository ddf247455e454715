"""Frames <-> physical values, precompiled from ``lander.dbc``.

cantools reads the DBC once; each message becomes a ``MessageCodec`` whose hot path is one
call of the C core's codec (csrc/lrt_codec.c: the signals' bits, their range, and the E2E
Profile 1 CRC from a precomputed start), the codec a flight computer runs too. Encoding refuses values outside a signal's DBC
range; decoding rejects wrong length, wrong CRC and out-of-range values with
``FrameError``, whose ``reason`` (a :class:`Rejection`) the receiver counts.
Pure functions of bytes: no bus here.
"""
from __future__ import annotations

import functools
import pathlib
from dataclasses import dataclass
from typing import Sequence

from lander_rt import core
from lander_rt.protocol import e2e
from lander_rt.protocol.rejection import Rejection

DBC_PATH = pathlib.Path(__file__).resolve().parent / "lander.dbc"
E2E_SIGNALS = ("Crc", "Counter")
# The plant's sensor frames of one tick, in the order they are sent (one alive counter for the three).
STATE_FRAMES = ("HipState", "KneeState", "FootForce")
# The body's IMU frames (the tripod's plant sends them on the buses their Buses attribute names).
IMU_FRAMES = ("ImuAttitude", "ImuRate")
# The navigation estimate a gain schedule reads (every leg's bus; the newest valid copy counts).
NAV_FRAME = "NavEstimate"


# The DBC attribute naming the buses a frame travels on ("0,1,2": every leg's; leg i on bus i).
BUSES_ATTRIBUTE = "Buses"


def _bus_list(text: str, what: str) -> tuple[int, ...]:
    try:
        buses = tuple(int(b) for b in str(text).split(","))
    except ValueError:
        raise ValueError(f"lander.dbc: {what}'s {BUSES_ATTRIBUTE} {text!r} is not a list of bus numbers") from None
    if not buses or min(buses) < 0:
        raise ValueError(f"lander.dbc: {what}'s {BUSES_ATTRIBUTE} {text!r} is not a list of bus numbers")
    return buses


class FrameError(ValueError):
    """A received frame that must not be acted on; ``reason``: LENGTH, CRC or RANGE."""

    def __init__(self, reason: Rejection, message: str):
        self.reason = reason
        super().__init__(message)


@dataclass(frozen=True)
class SignalCodec:
    name: str
    start: int
    length: int
    signed: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    unit: str

    @property
    def resolution(self) -> float:
        return self.scale


class MessageCodec:
    """One DBC message: its E2E header and its physical signals, in DBC order."""

    def __init__(self, message, buses: tuple[int, ...] = (0,)):
        self.name: str = message.name
        self.frame_id: int = message.frame_id
        self.length: int = message.length
        self.cycle_time_ms: int | None = message.cycle_time
        self.buses: tuple[int, ...] = buses  # the legs' buses it travels on (the DBC's "Buses" attribute)
        self.senders: tuple[str, ...] = tuple(message.senders)  # the DBC's transmitter (Controller, Plant, ...)
        names = [s.name for s in message.signals]
        if names[:2] != list(E2E_SIGNALS):
            raise ValueError(f"{self.name}: the first two signals must be Crc and Counter")
        for s in message.signals:
            if s.byte_order != "little_endian":
                raise ValueError(f"{self.name}.{s.name}: only little-endian (Intel) signals are supported")
        self.signals = tuple(
            SignalCodec(s.name, s.start, s.length, bool(s.is_signed), float(s.scale), float(s.offset),
                        float(s.minimum), float(s.maximum), s.unit or "")
            for s in message.signals[2:]
        )
        self.data_id = self.frame_id
        self._crc_start = e2e.data_id_start(self.data_id)
        self._epoch_cache: tuple[int | None, int] = (None, self._crc_start)  # the last lockstep epoch, its CRC start
        self._bounds = tuple((s.minimum, s.maximum) for s in self.signals)
        # The core's codec (lrt_codec.c): the node on the host and a flight computer code frames alike.
        self._core = core.FrameCodec(self.frame_id, self.length, [
            (s.start, s.length, s.signed, s.scale, s.offset, s.minimum, s.maximum) for s in self.signals])

    def _arity(self, values: Sequence[float]) -> None:
        if len(values) != len(self.signals):
            raise ValueError(f"{self.name} has {len(self.signals)} signals "
                             f"({', '.join(s.name for s in self.signals)}), got {len(values)} values")

    def _start(self, epoch: int | None) -> int:
        """The CRC's start: the data ID's, continued over a lockstep tick's epoch where one is given."""
        if epoch is None:
            return self._crc_start
        cached = self._epoch_cache  # one tuple, rebound whole: node and plant threads share a codec
        if cached[0] == epoch:
            return cached[1]
        start = e2e.epoch_start(self._crc_start, epoch)
        self._epoch_cache = (epoch, start)
        return start

    def encode(self, values: Sequence[float], counter: int, epoch: int | None = None) -> bytes:
        """The frame for physical values (one per signal, in signal order) and an alive counter
        (taken modulo 15); ``epoch``: a lockstep tick's (e2e.tick_epoch), which its CRC then covers.
        ValueError for a value outside its DBC range or a wrong count."""
        if len(values) != len(self.signals):
            self._arity(values)
        try:
            result, frame = self._core.encode(values, counter, self._start(epoch))
        except (OverflowError, TypeError):  # a value no double holds (an int beyond 1e308), or not a number
            raise self._out_of_range(values) from None
        if result != core.CODEC_OK:
            raise self._out_of_range(values)
        return frame

    def saturate(self, values: Sequence[float]) -> tuple[float, ...]:
        """Values clamped to their signals' DBC ranges (a sensor or an actuator command saturates).
        ValueError for a NaN (it has no side to saturate to) or a wrong count."""
        if len(values) != len(self.signals):
            self._arity(values)
        for v in values:
            if v != v:
                raise ValueError(f"{self.name}: cannot saturate NaN in {tuple(values)!r}")
        return tuple(min(max(v, lo), hi) for v, (lo, hi) in zip(values, self._bounds))

    def _out_of_range(self, values: Sequence[float]) -> ValueError:
        for s, v in zip(self.signals, values):
            if not s.minimum <= v <= s.maximum:
                return ValueError(f"{self.name}.{s.name} = {v!r} is outside its DBC range "
                                  f"[{s.minimum:g}, {s.maximum:g}] {s.unit}")
        return ValueError(f"{self.name}: out of range")

    def decode(self, data: bytes, epoch: int | None = None) -> tuple[int, tuple[float, ...]]:
        """(counter, physical values) of a received frame (``epoch``: a lockstep tick's, which its CRC
        covers); FrameError if it must be rejected."""
        if len(data) != self.length:
            raise FrameError(Rejection.LENGTH, f"{self.name}: {len(data)} bytes, expected {self.length}")
        crc_start = self._crc_start if epoch is None else self._start(epoch)
        result, at, values = self._core.decode(data, crc_start)
        if result == core.CODEC_OK:
            return at, tuple(values)
        if result == core.CODEC_CRC:
            raise FrameError(Rejection.CRC, f"{self.name}: CRC mismatch")
        s = self.signals[at]
        raise FrameError(Rejection.RANGE, f"{self.name}: {values[at]!r} outside [{s.minimum:g}, {s.maximum:g}]")

    def quantize(self, values: Sequence[float]) -> tuple[float, ...]:
        """What a receiver decodes for these values: the DBC's resolution applied."""
        return tuple(round((v - s.offset) / s.scale) * s.scale + s.offset for s, v in zip(self.signals, values))


class Protocol:
    """All messages of the DBC, by name and by frame ID."""

    def __init__(self, dbc_path: str | pathlib.Path = DBC_PATH):
        import cantools

        self.path = pathlib.Path(dbc_path)
        # Values travel in the DBC file's signal order (cantools would sort them by start bit).
        self.database = cantools.database.load_file(str(self.path), sort_signals=None)
        default = self.database.dbc.attribute_definitions[BUSES_ATTRIBUTE].default_value
        self.buses: tuple[int, ...] = _bus_list(default, "the default")  # every leg's bus: leg i on bus i
        self.messages = {m.name: MessageCodec(m, _bus_list(m.dbc.attributes[BUSES_ATTRIBUTE].value, m.name)
                                              if BUSES_ATTRIBUTE in m.dbc.attributes else self.buses)
                         for m in self.database.messages}
        self.by_id = {m.frame_id: m for m in self.messages.values()}

    def on_bus(self, bus: int) -> list[MessageCodec]:
        """The messages the DBC puts on one bus."""
        return [m for m in self.messages.values() if bus in m.buses]

    def __getitem__(self, name: str) -> MessageCodec:
        return self.messages[name]


@functools.lru_cache(maxsize=None)
def default_protocol() -> Protocol:
    return Protocol()
