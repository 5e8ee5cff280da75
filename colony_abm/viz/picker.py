"""Choosing a stored run to replay: the summary filtered by factor values and by outcome.

The levels of a factor are its summary cells as text (a table level is its
JSON), so any factor can be filtered, whatever its type. The outcomes are
``any``, ``failed``, ``survived`` and, when the store attributes failures,
each ``failure_kind`` that occurs (``coordination``, ``capacity`` ...).
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping

import pandas as pd
import solara

ANY = "any"
FAILED = "failed"
SURVIVED = "survived"
SHOWN = 12  # runs listed at once; narrower filters list the others
LABEL = {"font-weight": "bold", "display": "block", "margin-top": "6px"}
WRAP = {"flex-wrap": "wrap", "height": "auto"}


def factor_levels(summary: pd.DataFrame, factors: list[str]) -> dict[str, list[str]]:
    """Each factor's levels as text, in a stable order (numbers by value)."""
    out = {}
    for name in factors:
        if name in summary:
            out[name] = [str(v) for v in sorted(pd.unique(summary[name]), key=_order)]
    return out


def _order(value: object) -> tuple[int, float, str]:
    """Numbers first, by value; then text."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return 0, float(value), ""
    return 1, 0.0, str(value)


def outcomes(summary: pd.DataFrame) -> list[str]:
    """The outcome filters the summary offers: any, failed, survived, then each failure kind seen."""
    kinds = []
    if "failure_kind" in summary:
        failed = summary.loc[~summary["survived"].astype(bool), "failure_kind"].dropna().astype(str)
        kinds = sorted(set(failed) - {SURVIVED})
    return [ANY, FAILED, SURVIVED, *kinds]


def matching(summary: pd.DataFrame, levels: Mapping[str, str], outcome: str = ANY) -> pd.DataFrame:
    """The runs whose factors have the chosen ``levels`` (factor -> text; ANY: all) and ``outcome``."""
    keep = pd.Series(True, index=summary.index)
    for name, level in levels.items():
        if level != ANY:
            keep &= summary[name].astype(str) == level
    survived = summary["survived"].astype(bool)
    if outcome == FAILED:
        keep &= ~survived
    elif outcome == SURVIVED:
        keep &= survived
    elif outcome != ANY:
        keep &= ~survived & (summary["failure_kind"].astype(str) == outcome)
    return summary[keep]


def describe(row: Mapping, factors: list[str]) -> str:
    """One line for a run: its outcome, then its factor values and replicate."""
    if bool(row["survived"]):
        outcome = f"survived to {row['t_end']:.0f} s"
    else:
        kind = row.get("failure_kind")
        outcome = f"failed at {row['failure_time']:.1f} s" + (f" ({kind})" if isinstance(kind, str) else "")
    values = ", ".join(f"{name} = {row[name]}" for name in factors if name in row)
    return f"{outcome}; {values}, replicate {row['replicate']}"


def _setter(picked: solara.Reactive[dict[str, str]], name: str) -> Callable[[str], None]:
    """The callback that sets factor ``name``'s chosen level."""
    return lambda level: picked.set({**picked.value, name: level})


@solara.component
def Picker(summary: pd.DataFrame, factors: list[str], chosen: solara.Reactive[int | None],
           on_pick: Callable[[int], None]):
    """Filters (factor levels, outcome) and the matching runs, each a button that replays it."""
    levels = solara.use_memo(lambda: factor_levels(summary, factors), [summary])
    picked = solara.use_reactive({name: ANY for name in levels})
    outcome = solara.use_reactive(ANY)
    runs = matching(summary, picked.value, outcome.value)
    with solara.Card("Pick a run", classes=["colony-picker"]):
        solara.Text("outcome", style=LABEL)
        solara.ToggleButtonsSingle(value=outcome, values=outcomes(summary), dense=True, style=WRAP)
        for name, values in levels.items():
            solara.Text(name, style=LABEL)
            solara.ToggleButtonsSingle(value=picked.value[name], values=[ANY, *values], dense=True, style=WRAP,
                                       on_value=_setter(picked, name))
        solara.Text(f"{len(runs)} of {len(summary)} runs match", classes=["colony-matches"],
                    style={"display": "block", "margin": "8px 0"})
        for _, row in runs.head(SHOWN).iterrows():
            number = int(row["run"])
            with solara.Row(style={"align-items": "center"}):
                solara.Button(f"run {number}", small=True, color="primary" if number == chosen.value else None,
                              on_click=lambda n=number: on_pick(n))
                solara.Text(describe(row, factors), classes=["colony-run"])
        if len(runs) > SHOWN:
            solara.Text(f"... and {len(runs) - SHOWN} more: narrow the filters", style={"display": "block"})
