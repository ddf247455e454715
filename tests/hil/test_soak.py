"""The short fault soaks (the full ones: ``tools/soak.py --ticks 1000000 [--realtime]``), and soaks of
mutants that must fail: a soak that would pass a broken receiver is not strong enough."""
from __future__ import annotations

import pathlib

import pytest

from firmware_sim.emulator.soak import SOAK_FAULTS, soak, soak_realtime

SCENARIO = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "short_drop_case_a.yaml"


def test_short_lockstep_soak_keeps_every_invariant():
    figures = soak(SCENARIO, 10_000, seed=1, rate=0.01)
    assert figures["invariants"] == {name: True for name in figures["invariants"]}, figures
    assert set(figures["faults_injected"]) == {f.value for f in SOAK_FAULTS}  # every class, both ways
    node = figures["detected_by_receivers"]["plant->node"]
    # What the receivers counted, class by class: every frame a fault made refused under its reason.
    assert set(node["flip1"]) == set(node["flip2"]) == {"crc"} and set(node["wrong_length"]) == {"length"}
    # (a duplicate that comes after the node asked for the tick again is one of the copies asked for:
    # the same bits; then the plant's copy is the one refused as repeated)
    assert "repeated" in node["duplicate"] and set(node["duplicate"]) <= {"repeated", "copy_asked_for"}
    assert "taken" not in node["babble"] and "taken" not in node["replay"]
    # (a stuck counter on a PlantStatus whose previous frame was lost is that frame's counter with the
    # sender's values: taken, a copy of what was sent; forged_taken below counts every other frame taken)
    plant = figures["detected_by_receivers"]["node->plant"]
    assert "repeated" in plant["duplicate"] and set(plant["duplicate"]) <= {"repeated", "copy_asked_for"}
    assert figures["asked"] > 0 and figures["forged_taken"] == 0
    assert figures["latched"] == {"STALE_INPUT": figures["resets"]} and figures["resets"] >= 2
    assert figures["ticks_to_zero_torque_after_a_dropout_past_the_budget"]["max"] == 3  # the stale budget
    assert figures["ticks_active"] >= figures["ticks"] / 2


@pytest.mark.realtime
def test_short_real_time_soak_keeps_every_invariant(tmp_path):
    """Node and plant as two processes at 1 kHz on udp_multicast, 3 s."""
    figures = soak_realtime(SCENARIO, 3000, seed=2, rate=0.01, dropouts_per_tick=2e-3, workdir=tmp_path)
    assert figures["invariants"] == {name: True for name in figures["invariants"]}, figures
    assert figures["forged_taken_unexposed"] == 0  # a replay inside the counter's window: taken, and exposed


@pytest.mark.parametrize("mutant, invariants", [
    # issue 21: a replayed reset + arm cleared a latched fault and re-armed the node
    ("acts_on_any_command", {"node_commands_acted_on_once_each_a_ground_send"}),
    # issue 21: a duplicated command made the plant run ahead of the node
    ("steps_on_every_command_frame", {"node_ticks_equal_plant_ticks",
                                      "every_tick_what_was_taken_was_sent: commands"}),
])
def test_the_lockstep_soak_fails_a_broken_receiver(mutant, invariants):
    figures = soak(SCENARIO, 3000, seed=3, rate=0.02, dropouts_per_tick=3e-3, mutant=mutant)
    failed = {name for name, ok in figures["invariants"].items() if not ok}
    assert not figures["ok"] and failed & invariants, figures["invariants"]


@pytest.mark.realtime
def test_the_real_time_soak_fails_a_receiver_that_takes_a_repeated_counter(tmp_path):
    """Issue 21: with the injector's own log as "detected", a mutant accepting repeated counters passed."""
    figures = soak_realtime(SCENARIO, 3000, seed=4, rate=0.02, workdir=tmp_path, mutant="accepts_repeated_counters")
    assert not figures["invariants"]["no_frame_a_fault_made_was_acted_on"], figures["invariants"]
    assert figures["detected_by_receivers"]["plant->node"]["duplicate"].get("taken", 0) > 0
