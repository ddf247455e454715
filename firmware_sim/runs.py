"""What every kind of landing shares, whatever flies it: the run a kind's lockstep loop offers
(``LandingRun``; the single leg's ``LockstepRun``, the tripod's ``TripodRun``) and the scenario it
was made from (``LandingScenario``'s loaded form). ``fly_logged``, the studies and ``Landing`` are
typed against these, not against one kind; a kind added later (four legs, another plant) offers
them and is flown, judged and drawn by the same code."""
from __future__ import annotations

import pathlib
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class LandingRun(Protocol):
    """A kind's lockstep landing, flown a chunk of ticks at a time into a log of its columns."""

    n_ticks: int   # ticks of the whole landing
    ticks: int     # ticks flown so far

    def run(self, n_ticks: int, log: np.ndarray | None = None) -> int:
        """Fly up to n_ticks more (rows into log, when given); the ticks flown."""
        ...

    @property
    def stop(self) -> str:
        """Why the loop stopped: "end", "diverged", or an early verdict's reason."""
        ...

    def summary(self) -> dict:
        """The landing's summary (summary.json's keys) from what has been flown."""
        ...


@runtime_checkable
class LoadedLandingScenario(Protocol):
    """A kind's scenario with the files it names, loaded (LoadedScenario, LoadedTripodScenario)."""

    path: pathlib.Path

    @property
    def name(self) -> str:
        ...
