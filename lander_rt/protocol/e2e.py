"""AUTOSAR E2E Profile 1: CRC-8 (SAE J1850, polynomial 0x1D) and the 4-bit alive counter.

Layout used by every control frame: byte 0 the CRC, the low nibble of byte 1 the
counter (0..14), data ID = the frame's CAN ID, both of its bytes in the CRC
(E2E_P01_DATAID_BOTH). Checked against the ``autosar-e2e`` package in the tests.
"""
from __future__ import annotations

from lander_rt.protocol.rejection import Rejection

COUNTER_MODULO = 15  # Profile 1 counters run 0..14; 15 is invalid


def _crc8_table(poly: int = 0x1D) -> bytes:
    table = bytearray(256)
    for i in range(256):
        c = i
        for _ in range(8):
            c = ((c << 1) ^ poly) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table[i] = c
    return bytes(table)


CRC8_TABLE = _crc8_table()


def crc8_sae_j1850(data: bytes, start: int = 0xFF, first_call: bool = True) -> int:
    """AUTOSAR Crc_CalculateCRC8: initial value 0xFF, final XOR 0xFF, chainable."""
    crc = 0xFF if first_call else start ^ 0xFF
    t = CRC8_TABLE
    for b in data:
        crc = t[crc ^ b]
    return crc ^ 0xFF


def data_id_start(data_id: int) -> int:
    """The CRC register after the data ID's two bytes (constant per frame: precomputed)."""
    crc = crc8_sae_j1850(bytes([data_id & 0xFF]), 0xFF, False)
    return crc8_sae_j1850(bytes([(data_id >> 8) & 0xFF]), crc, False)


EPOCH_MODULO = 1 << 16  # a lockstep tick's epoch: its high part, two bytes


def tick_epoch(tick: int) -> int:
    """A lockstep tick's epoch: the part of the tick its 4-bit alive counter does not carry (tick div 15,
    two bytes), which the CRC of the tick's frames covers without sending it."""
    return (tick // COUNTER_MODULO) % EPOCH_MODULO


def epoch_start(start: int, epoch: int) -> int:
    """The CRC register after a data ID's start (``data_id_start``) and an epoch's two bytes."""
    return crc8_sae_j1850(bytes((epoch & 0xFF, epoch >> 8)), start, False)


# Two bytes per step: PAIR_TABLE[(r ^ b0) << 8 | b1] = T[T[r ^ b0] ^ b1] (64 KiB, built once).
PAIR_TABLE = bytes(CRC8_TABLE[CRC8_TABLE[x] ^ b] for x in range(256) for b in range(256))


def p01_crc(data: bytes, start: int) -> int:
    """Profile 1 CRC of an 8-byte frame (byte 0 excluded) from a data ID's precomputed start.

    Bytes 1..7: three pair steps and one single step (the hot path of every frame)."""
    t2 = PAIR_TABLE
    crc = t2[((start ^ 0xFF ^ data[1]) << 8) | data[2]]
    crc = t2[((crc ^ data[3]) << 8) | data[4]]
    crc = t2[((crc ^ data[5]) << 8) | data[6]]
    return CRC8_TABLE[crc ^ data[7]]


def p01_crc_any(data: bytes, start: int) -> int:
    """Profile 1 CRC of a frame of any length (byte 0 excluded)."""
    crc = start ^ 0xFF
    t = CRC8_TABLE
    for b in data[1:]:
        crc = t[crc ^ b]
    return crc


class CounterCheck:
    """The receiving side of the alive counter in real time, one per frame kind.

    accept(counter) -> Rejection.NONE (accepted), COUNTER (not a Profile 1 counter: 15),
    REPEATED (the last accepted counter again: a replay or a duplicate), or SEQUENCE (a jump of
    more than max_delta: old or reordered frames, or a sender that lost its sequence). Every
    counter is compared with the last *accepted* one: a rejected frame never becomes the
    reference, so it never costs a valid successor. ``lost`` counts the frames skipped by
    accepted jumps (lost in sequence), which receivers publish.

    Resynchronisation (as AUTOSAR E2E's SyncCounter): a frame beyond the window is rejected and its
    counter kept as a candidate; the next frame whose counter follows the candidate by one is
    accepted and becomes the reference (``resyncs`` counts them). So after a gap longer than the
    window the second valid frame is accepted, while a lone frame beyond the window (a babbled one
    that passed the CRC, a replayed one) costs nothing: the sender's next frame still follows the
    old reference and clears the candidate.
    """

    def __init__(self, max_delta: int = 4):
        if not 1 <= max_delta < COUNTER_MODULO:
            raise ValueError(f"max_delta must be in [1, {COUNTER_MODULO - 1}], got {max_delta}")
        self.max_delta = max_delta
        self.last: int | None = None
        self.lost = 0
        self.resyncs = 0
        self._candidate: int | None = None

    def accept(self, counter: int) -> Rejection:
        if not 0 <= counter < COUNTER_MODULO:
            return Rejection.COUNTER
        if self.last is None:
            self.last = counter
            return Rejection.NONE
        delta = (counter - self.last) % COUNTER_MODULO
        if delta == 0:
            return Rejection.REPEATED
        if delta <= self.max_delta:
            self.lost += delta - 1
            self.last = counter
            self._candidate = None
            return Rejection.NONE
        if self._candidate is not None and (counter - self._candidate) % COUNTER_MODULO == 1:
            self.last = counter
            self._candidate = None
            self.resyncs += 1
            return Rejection.NONE
        self._candidate = counter
        return Rejection.SEQUENCE

    def reset(self) -> None:
        """Forget the last accepted counter (after a reset: the next frame is the reference)."""
        self.last = None
        self._candidate = None


def previous_counter(counter: int) -> int:
    """The alive counter one frame before ``counter``."""
    return (counter - 1) % COUNTER_MODULO
