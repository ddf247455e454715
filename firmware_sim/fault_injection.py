"""Frames a faulty or hostile peer would send, for tests of the receivers' rejections.

A receiver must reject a frame whose CRC is wrong, whose counter repeats or jumps, whose
signal lies outside the DBC range, whose length is wrong. The codec refuses to encode an
out-of-range value, so such frames are built raw here and given a valid E2E header.
"""
from __future__ import annotations

from lander_rt.protocol import e2e


def protect(frame: bytearray, frame_id: int, counter: int) -> None:
    """Give raw frame bytes a valid E2E Profile 1 header: the counter into byte 1's low
    nibble, then the CRC (data ID = the frame ID) into byte 0."""
    start = e2e.data_id_start(frame_id)
    frame[1] = (frame[1] & 0xF0) | (counter % e2e.COUNTER_MODULO)
    frame[0] = e2e.p01_crc(frame, start) if len(frame) == 8 else e2e.p01_crc_any(frame, start)
