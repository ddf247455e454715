"""AUTOSAR E2E Profile 1: CRC-8 (SAE J1850, polynomial 0x1D) and the 4-bit alive counter,
computed by the C core (csrc/lrt_e2e.c, through lander_rt.core): the node on the host and a flight
computer follow one rule.

Layout used by every control frame: byte 0 the CRC, the low nibble of byte 1 the
counter (0..14), data ID = the frame's CAN ID, both of its bytes in the CRC
(E2E_P01_DATAID_BOTH). Checked against the ``autosar-e2e`` package in the tests.
"""
from __future__ import annotations

from lander_rt import core
from lander_rt.protocol.rejection import Rejection

COUNTER_MODULO = 15  # Profile 1 counters run 0..14; 15 is invalid


def crc8_sae_j1850(data: bytes, start: int = 0xFF, first_call: bool = True) -> int:
    """AUTOSAR Crc_CalculateCRC8: initial value 0xFF, final XOR 0xFF, chainable (the core's lrt_e2e_crc8)."""
    return core.e2e_crc8(data, start, first_call)


def data_id_start(data_id: int) -> int:
    """The CRC register after the data ID's two bytes (constant per frame: precomputed)."""
    return core.e2e_data_id_start(data_id)


EPOCH_MODULO = 1 << 16  # a lockstep tick's epoch: its high part, two bytes


def tick_epoch(tick: int) -> int:
    """A lockstep tick's epoch: the part of the tick its 4-bit alive counter does not carry (tick div 15,
    two bytes), which the CRC of the tick's frames covers without sending it."""
    return (tick // COUNTER_MODULO) % EPOCH_MODULO


def epoch_start(start: int, epoch: int) -> int:
    """The CRC register after a data ID's start (``data_id_start``) and an epoch's two bytes."""
    return core.e2e_epoch_start(start, epoch)


# The Profile 1 CRC of a frame of any length (byte 0 excluded) from a data ID's precomputed start:
# the core's lrt_e2e_p01_crc, the one rule a flight computer runs too.
p01_crc = core.e2e_p01_crc
p01_crc_any = core.e2e_p01_crc


_VERDICTS = {r.value: r for r in (Rejection.NONE, Rejection.REPEATED, Rejection.SEQUENCE, Rejection.COUNTER)}


class CounterCheck(core.E2ECounterCheck):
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
        super().__init__(max_delta)
        self._accept = self.accept_counter

    def accept(self, counter: int) -> Rejection:
        if not -0x80000000 <= counter <= 0x7FFFFFFF:
            counter = -1  # (any int: outside the core's int32, as outside 0..14: COUNTER)
        return _VERDICTS[self._accept(counter)]


def previous_counter(counter: int) -> int:
    """The alive counter one frame before ``counter``."""
    return (counter - 1) % COUNTER_MODULO
