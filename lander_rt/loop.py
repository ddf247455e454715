"""A fixed-rate loop on absolute deadlines, and the timing statistics of its ticks.

Each cycle sleeps with ``clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`` until its
deadline, then runs read, update and write, timing each phase. The next deadline is
the previous one plus one period (never "now + period", which drifts); after an
overrun the missed cycles are counted and skipped, as ros2_control's
``sleep_for_periodic_cycle`` does. The statistics are data (``TimingStats.summary()``),
kept in preallocated arrays, not log lines.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import gc
import os
import time
from typing import Callable, Iterator

import numpy as np

PERIOD_S = 1e-3            # the control period: 1 kHz (lander.dbc's 1 ms frames follow it)
STATUS_EVERY_TICKS = 100   # status frames every 100 ticks: 10 Hz (lander.dbc's 100 ms frames)

CLOCK_MONOTONIC = time.CLOCK_MONOTONIC
TIMER_ABSTIME = 1
MCL_CURRENT, MCL_FUTURE = 1, 2
STATS_CAPACITY = 1 << 21  # ticks of timing kept per run (35 min at 1 kHz); later ticks are counted only


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


_libc = ctypes.CDLL(None, use_errno=True)
_clock_nanosleep = _libc.clock_nanosleep
_clock_nanosleep.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Timespec), ctypes.c_void_p]
monotonic_ns = time.monotonic_ns


def sleep_until_ns(deadline_ns: int, _ts=_Timespec()) -> None:
    """Sleep until CLOCK_MONOTONIC reaches deadline_ns (absolute; retried on EINTR)."""
    _ts.tv_sec, _ts.tv_nsec = divmod(deadline_ns, 1_000_000_000)
    while _clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, ctypes.byref(_ts), None) == errno.EINTR:
        pass


def request_realtime(priority: int = 80) -> list[str]:
    """Try SCHED_FIFO and mlockall; return one line per thing that was or was not granted."""
    notes = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        notes.append(f"SCHED_FIFO priority {priority}: granted")
    except (PermissionError, OSError) as err:
        notes.append(f"SCHED_FIFO not permitted ({err.strerror or err}): running at normal priority; "
                     "run as root or grant CAP_SYS_NICE for real-time scheduling")
    if _libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
        notes.append("mlockall: memory locked")
    else:
        e = ctypes.get_errno()
        notes.append(f"mlockall not permitted ({os.strerror(e)}): pages may be swapped; "
                     "raise RLIMIT_MEMLOCK or run with CAP_IPC_LOCK")
    return notes


@contextlib.contextmanager
def no_gc_pauses() -> Iterator[None]:
    """Collect once, freeze what exists, and keep the cyclic collector off inside (a gen-2
    collection stalls for milliseconds; a 1 kHz loop allocates no reference cycles)."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


class TimingStats:
    """Per-tick timings in ns (wake-up lateness, read, update, write) and missed cycles."""

    PHASES = ("wake_late", "read", "update", "write")

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.data = np.zeros((len(self.PHASES), capacity), dtype=np.int64)
        self.ticks = 0
        self.misses = 0

    def record(self, wake_late: int, read: int, update: int, write: int) -> None:
        i = self.ticks
        if i < self.capacity:
            d = self.data
            d[0, i] = wake_late
            d[1, i] = read
            d[2, i] = update
            d[3, i] = write
        self.ticks = i + 1

    def summary(self) -> dict:
        n = min(self.ticks, self.capacity)
        out: dict = {"ticks": self.ticks, "misses": self.misses}
        for j, phase in enumerate(self.PHASES):
            v = self.data[j, :n] / 1e3
            if n == 0:
                out[phase] = None
                continue
            edges = [0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, np.inf]
            counts, _ = np.histogram(v, bins=edges)
            out[phase] = {
                "p50_us": float(np.percentile(v, 50)),
                "p99_us": float(np.percentile(v, 99)),
                "max_us": float(v.max()),
                "mean_us": float(v.mean()),
                "histogram_us": {f"<{e:g}": int(c) for e, c in zip(edges[1:], counts)},
            }
        return out


class PeriodicLoop:
    """Run read -> update -> write every period on absolute deadlines."""

    def __init__(self, period_s: float = PERIOD_S, capacity: int = STATS_CAPACITY):
        self.period_ns = int(round(period_s * 1e9))
        self.stats = TimingStats(capacity)

    def run(self, read: Callable[[int, int], object], update: Callable[[int, int, object], object],
            write: Callable[[int, object], None], n_ticks: int | None = None,
            stop: Callable[[], bool] = lambda: False) -> TimingStats:
        """Call the three phases with (tick, deadline_ns) until n_ticks or stop()."""
        with no_gc_pauses():
            return self._run(read, update, write, n_ticks, stop)

    def _run(self, read, update, write, n_ticks, stop) -> TimingStats:
        period = self.period_ns
        stats = self.stats
        deadline = monotonic_ns() + period
        tick = 0
        while (n_ticks is None or tick < n_ticks) and not stop():
            sleep_until_ns(deadline)
            t0 = monotonic_ns()
            data = read(tick, deadline)
            t1 = monotonic_ns()
            command = update(tick, deadline, data)
            t2 = monotonic_ns()
            write(tick, command)
            t3 = monotonic_ns()
            stats.record(t0 - deadline, t1 - t0, t2 - t1, t3 - t2)
            tick += 1
            deadline += period
            if t3 > deadline:  # overrun: count the cycles that cannot be kept, skip ahead
                missed = (t3 - deadline) // period + 1
                stats.misses += missed
                deadline += missed * period
        return stats
