"""The IMU frames' attitude: a unit quaternion [w, x, y, z] sent as x, y, z with w >= 0.

q and -q are the same rotation, so the sign is chosen to make w non-negative and w is not sent:
w = sqrt(1 - x^2 - y^2 - z^2) (ImuAttitude, lander.dbc). Pure functions: no bus here.
"""
from __future__ import annotations

import math
from typing import Sequence


def attitude_signals(q: Sequence[float]) -> tuple[float, float, float]:
    """ImuAttitude's (QuatX, QuatY, QuatZ) of a quaternion [w, x, y, z] (normalised here)."""
    w, x, y, z = (float(v) for v in q)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not norm > 0.0 or not math.isfinite(norm):
        raise ValueError(f"not an attitude quaternion: {tuple(q)!r}")
    sign = -1.0 if w < 0.0 else 1.0
    return (sign * x / norm, sign * y / norm, sign * z / norm)


def attitude_from_signals(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """The quaternion [w, x, y, z] of received (QuatX, QuatY, QuatZ); w >= 0 (a quantized vector part
    just beyond unit length gives w = 0)."""
    return (math.sqrt(max(0.0, 1.0 - x * x - y * y - z * z)), x, y, z)
