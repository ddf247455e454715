"""The short fault soak (about 10^4 ticks; the full one: ``tools/soak.py --ticks 1000000``)."""
from __future__ import annotations

import pathlib

from firmware_sim.fault_injection import FaultClass
from firmware_sim.soak import COMMAND_FAULTS, STATE_FAULTS, soak

SCENARIO = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "short_drop_case_a.yaml"


def test_short_soak_keeps_every_invariant():
    figures = soak(SCENARIO, 10_000, seed=1, rate=0.01)
    assert figures["invariants"] == {name: True for name in figures["invariants"]}, figures
    # Every class the soak draws was injected, and every one a receiver can see was counted.
    assert set(figures["faults_injected"]) == {f.value for f in STATE_FAULTS + COMMAND_FAULTS}
    assert set(figures["faults_detected"]) == set(figures["faults_injected"]) - {FaultClass.DELAY.value,
                                                                              FaultClass.REORDER.value}
    assert figures["latched"] == {"STALE_INPUT": figures["resets"]} and figures["resets"] >= 3
    assert figures["ticks_active"] >= figures["ticks"] / 2
    assert figures["ticks_to_safe_state"]["max"] == 3  # the stale budget
