"""Hypothesis strategies shared by the tests: leg parameters, gains, states."""
from __future__ import annotations

import math

from hypothesis import strategies as st

from lander_rt import config
from lander_rt.cfields import GAIN_FIELDS


def positive(lo: float, hi: float):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def legs(draw) -> config.Leg:
    def segment():
        return config.Segment(mass_kg=draw(positive(0.1, 50.0)), length_m=draw(positive(0.1, 3.0)),
                              inertia_kgm2=draw(positive(0.0, 20.0)))

    return config.Leg(body_mass_kg=draw(positive(1.0, 500.0)), hip_segment=segment(),
                      knee_segment=segment(), gravity_mps2=draw(positive(0.0, 25.0)))


# Test ranges of the gains by unit: physically sensible, inside the schema's bounds.
GAIN_RANGES = {"kg": (0.5, 100.0), "N s/m": (0.0, 5000.0), "N/m": (0.0, 5000.0), "N": (-1000.0, 1000.0),
               "m": (-0.5, 0.5), "1": (0.0, 1.0)}


@st.composite
def gains(draw) -> config.GainsConfig:
    """Every gain of the schema, each drawn over its unit's test range."""
    return config.GainsConfig(**{f.key: draw(positive(*GAIN_RANGES[f.unit])) for f in GAIN_FIELDS})


angles = positive(-math.pi, math.pi)
rates = positive(-5.0, 5.0)
forces = positive(-3000.0, 3000.0)
# Knee angles at least 0.1 rad away from straight (0) and folded (+-pi).
knee_regular = st.one_of(positive(0.1, math.pi - 0.1), positive(-math.pi + 0.1, -0.1))
