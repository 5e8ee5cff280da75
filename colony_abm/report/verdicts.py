"""How a claim's verdict is written: one rule for every section that prints claims (issue 24, item 4).

- Four verdicts: ``supported`` and ``not supported`` (decided), ``inconclusive``
  (the interval decides neither way) and ``not tested`` (the experiment has no
  data for the claim; never "inconclusive").
- Power is shown only for an inconclusive claim, and then as the smallest
  effect detectable with 80 % power at the runs it had. A decided claim, or one
  not tested, shows none: power computed after the fact says nothing about a
  verdict the interval already gives.
- A verdict of "not supported" reached because the interval excludes every
  effect beyond a margin is the *equivalence rule*, named so, with its margin.
"""

from __future__ import annotations

import math

SUPPORTED, NOT_SUPPORTED, INCONCLUSIVE, NOT_TESTED = "supported", "not supported", "inconclusive", "not tested"
DETECTABLE = "detectable (80 % power)"  # the column holding it


def decide(supported: bool, refuted: bool) -> str:
    """``supported`` if its rule holds, ``not supported`` if the refuting one does, else ``inconclusive``."""
    return SUPPORTED if supported else NOT_SUPPORTED if refuted else INCONCLUSIVE


def detectable_text(verdict: str, smallest: float, unit: str = "", sign: str = "") -> str:
    """The detectable column: for an inconclusive claim the smallest effect detectable with 80 % power
    (``sign`` before it, ``unit`` after; "none at this size" when no effect in range is); "-" otherwise."""
    if verdict != INCONCLUSIVE:
        return "-"
    if smallest is None or math.isnan(smallest):
        return "none at this size"
    return f"{sign}{smallest:.2f}{unit}"


def undecided_note(verdict: str, smallest: float, unit: str = "", sign: str = "") -> str:
    """For evidence text: "; smallest effect detectable with 80 % power: 0.12" if inconclusive, else ""."""
    if verdict != INCONCLUSIVE:
        return ""
    return f"; smallest effect detectable with 80 % power: {detectable_text(verdict, smallest, unit, sign)}"


def equivalence_rule(margin: float) -> str:
    """The name of the rule that decides "not supported" by excluding effects beyond ``margin``."""
    return f"equivalence rule (margin {margin:g})"
