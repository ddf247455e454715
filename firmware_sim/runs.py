"""What every kind of landing shares, whatever flies it: the run a kind's lockstep loop offers
(``LandingRun``; the single leg's ``LockstepRun``, the tripod's ``TripodRun``), the scenario it
was made from (``LandingScenario``'s loaded form), and the one path from a run to its record: the
series by a kind's column table (``series_of``), its C metrics struct as a dict (``metrics_of``),
the escape velocity its verdict compares with (``escape_velocity``). ``fly_logged``, the studies
and ``Landing`` are typed against these, not against one kind; a kind added later (four legs,
another plant) offers them and is flown, judged and drawn by the same code, adding only its own
columns, metrics and rules."""
from __future__ import annotations

import math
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


def series_of(log: np.ndarray, columns, integer_columns: dict) -> dict[str, np.ndarray]:
    """A landing's time series by public column name (series.csv) from its log rows: ``columns``,
    (name, log index) pairs; ``integer_columns``, name -> the integer dtype it is written as."""
    series = {name: log[:, col].copy() for name, col in columns}
    for name, dtype in integer_columns.items():
        series[name] = series[name].astype(dtype)
    return series


def metrics_of(metrics, fields, internal=()) -> dict:
    """A C metrics struct (cdata, or a pointer to one) as a dict of its ``fields`` (its cffi type's
    ``fields``), arrays as lists (of lists); ``internal``: the fields that are state kept between
    ticks, not metrics (left out)."""
    out = {}
    for name, field in fields:
        if name in internal:
            continue
        v = getattr(metrics, name)
        if field.type.kind == "array":
            v = [list(x) for x in v] if field.type.item.kind == "array" else list(v)
        out[name] = v
    return out


def escape_velocity(verdict_settings, gravity_mps2: float, fall_height_m: float, touched: bool) -> tuple[float, float]:
    """(H, escape velocity), m and m/s: sqrt(2 g H), H the height fallen to the first touchdown
    (``fall_height_m``, or the verdict settings' ``fall_height_m`` where they name it), unless they
    name the escape velocity itself; NaN before a touchdown."""
    v = verdict_settings
    h = v.fall_height_m if v.fall_height_m is not None else (fall_height_m if touched else math.nan)
    if v.escape_velocity_mps is not None:
        return h, v.escape_velocity_mps
    return h, math.sqrt(2.0 * gravity_mps2 * max(h, 0.0)) if touched else math.nan
