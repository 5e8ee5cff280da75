"""Which regime a run belongs to, for the analyses that split by it (attribution, effort, phase).

The regime of a run is, in this order: the recipe's option ``parameter``
(any summary column, say a factor ``mechanism.params.gamma``); a ``regime``
column (an experiment's named regimes); ``mechanism_params`` (the run's
mechanism parameters as given, "kappa=0.0, lambda=30.0") when they vary; or,
when it varies, the theory's ``dominance_theta`` (rounded to 3 decimals).
None when none of these varies.
"""

from __future__ import annotations

import pandas as pd

from colony_abm.errors import ScenarioError

REGIME = "regime"
PARAMS = "mechanism_params"
DOMINANCE = "dominance_theta"


def regime_column(summary: pd.DataFrame, parameter: str | None = None) -> str | None:
    """The name of the column that gives each run's regime (None if nothing varies)."""
    if parameter:
        if parameter not in summary:
            raise ScenarioError(f"recipe.options: parameter {parameter!r} is not a column of the summary")
        return parameter
    for column in (REGIME, PARAMS, DOMINANCE):
        if column in summary and summary[column].nunique(dropna=False) > 1:
            return column
    return None


def with_regime(summary: pd.DataFrame, parameter: str | None = None) -> tuple[pd.DataFrame, str | None]:
    """The summary with a ``regime`` column ready to group by (numbers rounded), and its source column."""
    column = regime_column(summary, parameter)
    if column is None:
        return summary, None
    values = summary[column]
    if pd.api.types.is_float_dtype(values):
        values = values.round(3)
    return summary.assign(**{REGIME: values}), column
