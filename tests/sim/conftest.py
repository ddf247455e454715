"""Fixtures of the ground-side tests: scenarios and their landings, run once per session."""
from __future__ import annotations

import pathlib

import pytest

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"


@pytest.fixture(scope="session")
def scenario():
    from firmware_sim.leg.scenario import load_scenario

    return lambda name: load_scenario(SCENARIOS / f"{name}.yaml")


@pytest.fixture(scope="session")
def landing(scenario):
    """landing(name) -> the simulated Landing of configs/scenarios/NAME.yaml (cached)."""
    from firmware_sim.leg.simulate import simulate

    cache = {}

    def get(name: str):
        if name not in cache:
            cache[name] = simulate(scenario(name))
        return cache[name]

    return get
