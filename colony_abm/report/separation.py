"""Which terms of a logistic regression are estimated from separation, not from the data's variation.

A 0/1 term is *separated* when its rows (term = 1), or the other rows (term = 0), all fail or all
survive: maximum likelihood puts its coefficient at infinity, and only Firth's penalty makes it
finite, so the number is an artefact of the penalty and is flagged, never printed as an effect.
"""

from __future__ import annotations

import pandas as pd


def separated_terms(design: pd.DataFrame, events: pd.Series, trials: pd.Series) -> set[str]:
    """The 0/1 terms (not the intercept) whose rows, or the rows without them, all fail or all survive."""
    out = set()
    for term in design.columns:
        column = design[term]
        if term == "intercept" or not column.isin([0.0, 1.0]).all():
            continue
        for rows in (column.to_numpy() == 1.0, column.to_numpy() == 0.0):
            k, n = float(events[rows].sum()), float(trials[rows].sum())
            if n and k in (0.0, n):
                out.add(term)
    return out
