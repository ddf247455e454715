"""Every verdict a landing can be given, declared once: its name, its meaning, its severity, how
figures draw it. The landings, the studies' tables and summaries, the figures and the reports read
it; none spells a verdict's list of its own.

**Precedence** is the order of ``REGISTRY``: a landing's verdict is the first of its kind's that
applies (a kind judges only those its rules can give: ``LEG``, ``TRIPOD``). **Severity** orders
failed landings in a study's worst-first list (0 is the worst: a landing that is no landing).
**Table order** (``TABLE_ORDER``) is the order studies count and draw verdicts in: soft first.

Adding a verdict: one ``Verdict`` here, in its place of precedence, named by the kinds that give
it, and its rule in that kind's ``verdict()`` (firmware_sim/leg/landing.py, firmware_sim/tripod/landing.py);
tests/sim/test_verdicts.py checks that every consumer knows every verdict.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Verdict:
    name: str
    meaning: str          # one line: what the landing did (docs/model.md §11, docs/tripod.md "Verdicts")
    severity: int         # a study's worst-first order of failed landings (0: worst); soft: none
    colour: str           # matplotlib colour in every figure
    marker: str           # matplotlib marker where the verdict is a point
    kinds: tuple[str, ...]  # the landing kinds that give it ("leg", "tripod")
    table: int            # its place in a study's tables, summaries and stacked bars (soft 0: first)


REGISTRY: tuple[Verdict, ...] = (  # in order of precedence
    Verdict("diverged", "the integration left the plant's physical bounds or turned non-finite: not a landing",
            0, "tab:pink", "D", ("leg", "tripod"), 5),
    Verdict("through_ground", "the body ends below the ground: the leg folded and the body went through",
            1, "tab:brown", "v", ("leg",), 4),
    Verdict("no_touchdown", "no foot reached the ground", 5, "k", "x", ("leg", "tripod"), 6),
    Verdict("escape", "airborne after a touchdown, the CoM rose faster than the escape velocity",
            2, "tab:red", "^", ("leg", "tripod"), 2),
    Verdict("tip_over", "the body tilted past its limit, or its CoM left the feet's triangle for too long",
            3, "tab:purple", "X", ("tripod",), 3),
    Verdict("bounce", "a foot lifted, the body rose, or it had not settled at the end", 4, "tab:orange", "s",
            ("leg", "tripod"), 1),
    Verdict("soft", "down and settled: no lift, no rise beyond the limits", -1, "tab:green", "o", ("leg", "tripod"), 0),
)

BY_NAME = {v.name: v for v in REGISTRY}
NAMES = tuple(v.name for v in REGISTRY)                 # every verdict, in order of precedence
KNOWN = frozenset(NAMES)
SOFT = "soft"
LEG = tuple(v.name for v in REGISTRY if "leg" in v.kinds)        # the single leg's, in order of precedence
TRIPOD = tuple(v.name for v in REGISTRY if "tripod" in v.kinds)  # the tripod's, in order of precedence
# The order studies count and draw verdicts in (tables, summaries, stacked bars): soft first, the
# landings that are none last.
TABLE_ORDER = tuple(v.name for v in sorted(REGISTRY, key=lambda v: v.table))
COLOURS = {v.name: v.colour for v in REGISTRY}


def severity(name: str) -> int:
    """A failed landing's place in a worst-first list (an unknown name last)."""
    v = BY_NAME.get(name)
    return v.severity if v is not None else len(REGISTRY)


def table_order(kind: str) -> tuple[str, ...]:
    """The verdicts a landing kind gives, in table order."""
    return tuple(n for n in TABLE_ORDER if kind in BY_NAME[n].kinds)
