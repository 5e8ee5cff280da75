"""How numbers are written in a report: one rule for p-values, used by every table and text.

A p-value below 1e-4 is written "< 1e-4" (never 0: no finite experiment shows
a probability of 0); from 1e-4 to 0.01 with two significant digits; above,
with three decimals. A table column holds p-values when its name is ``p``,
``p_value``, ``p-value`` or starts with ``p (`` (as in ``p (Holm)``).
"""

from __future__ import annotations

import math

FLOOR = 1e-4


def format_p(p: float | None) -> str:
    """A p-value as text: "< 1e-4", "0.0032" or "0.412"; "-" when there is none."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "-"
    p = float(p)
    if p < FLOOR:
        return "< 1e-4"
    if p < 0.01:
        return f"{p:.2g}"
    return f"{p:.3f}"


def p_equals(p: float) -> str:
    """"p = 0.012" or "p < 1e-4", for prose."""
    text = format_p(p)
    return f"p {text}" if text.startswith("<") else f"p = {text}"


def is_p_column(name: object) -> bool:
    """Whether a table column named ``name`` holds p-values."""
    text = str(name)
    return text in {"p", "p_value", "p-value"} or text.startswith("p (")
