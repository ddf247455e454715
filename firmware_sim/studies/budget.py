"""The one size budget: every size a file asks for, counted before anything is allocated.

A study's landings (a sweep's gain sets x velocities, an envelope's points, a robustness study's
draws x candidates, an optimisation's evaluations x draws, a comparison's variants x velocities) are
counted from the file's numbers alone, and a file that asks for more than MAX_LANDINGS is refused in
one line with the number it would have been, before a list of them is made. (A landing's series has
its own budget, by memory: landing.allocate_series.)
"""
from __future__ import annotations

from lander_rt import config

# One study's landings at most: about 2 GB of points and records, and at some 80 landings a second
# per core about 3.5 hours on 2 cores. Split a larger study into several files.
MAX_LANDINGS = 1_000_000


def check_landings(path, what: str, n: int, lower: str) -> int:
    """``n`` (the landings ``what`` makes) if within the budget, else ConfigError naming the number and
    what to lower."""
    if n > MAX_LANDINGS:
        raise config.ConfigError(str(path), [
            f"{what} = {n:,} landings; one study flies at most {MAX_LANDINGS:,} (split it into several files): "
            f"lower {lower}"])
    return n


def range_count(start: float, stop: float, step: float) -> int:
    """How many values start, start +- step, ... up to stop make (step > 0), without making them."""
    return int(abs(stop - start) / step + 1e-9) + 1
