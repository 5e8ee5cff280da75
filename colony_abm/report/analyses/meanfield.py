"""The mean field against the agents: the tolerance the rate equations predict, and the one measured.

For each viable decentralised mechanism, regime and choice of the comparison
(:mod:`colony_abm.report.tolerance`), the scenario of one of its stored runs is
rebuilt (:func:`colony_abm.batch.replay.rebuild`: the tuned parameters, the
regime, the removal's time and choice) and the mean-field model
(:mod:`colony_abm.theory.meanfield`) predicts its tolerance: the largest count
removed after which the expected colony survives to the horizon, over every
count 0..N. The measured tolerance is the comparison's own (largest count on
the experiment's grid whose survival lower bound is >= the bound), so it says
"at least this, below the next count of the grid": the figure draws that
bracket, and a prediction *agrees* when it lies within one robot of it. The
centralised assignment has no p(n, theta) and is left out.
"""

from __future__ import annotations

import math
from typing import ClassVar

import matplotlib.figure
import pandas as pd

from colony_abm.errors import ScenarioError
from colony_abm.report import tolerance as tol
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, REGIME, ResultSet

COLUMNS = ["regime", "mechanism", "choice", "measured", "next", "predicted", "agrees"]


class MeanFieldTolerance:
    """Predicted (mean field) against measured tolerance, per regime, mechanism and choice."""

    name: ClassVar[str] = "meanfield"
    title: ClassVar[str] = "The mean field against the agents: predicted and measured tolerance"

    def applies(self, data: ResultSet) -> bool:
        return bool(data.manifest.get("viability")) and data.folder is not None

    def declined(self, data: ResultSet) -> str:
        return "Not run: it needs the store of a comparison with viability tuning (its runs' scenarios)."

    def run(self, data: ResultSet, context: Context) -> Section:
        bound = float(context.option(self.name, "bound", tol.BOUND))
        cells = tol.cells(data)
        per = tol.per_mechanism(cells, tol.viability_table(data.manifest), bound)
        robots = int((data.manifest.get("base_scenario") or {}).get("robots", {}).get("count", 12))
        table = comparison(data, per, sorted(set(cells["count"])), robots)
        agree = int(table["agrees"].sum())
        text = (f"The mean-field model's tolerance (docs/theory.md, *the mean-field model*) against the "
                f"comparison's, for the {len(table)} viable decentralised cells: the prediction lies within one "
                f"robot of the measured bracket in **{agree} of {len(table)}**. The measured tolerance is on "
                f"the grid {sorted(set(cells['count']))}: a value t means at least t and fewer than the next "
                "count (the bar). The model follows the expected colony, so it tends to predict where about "
                "half the colonies survive, while the measured bar needs a lower bound of "
                f"{bound:g}; docs/theory.md lists where else it misses and why.")
        return Section(self.title, text, tables=[("Predicted against measured tolerance", table)],
                       figures=[figure(table, robots)], results={"table": table}, appendix=True)


def comparison(data: ResultSet, per: pd.DataFrame, grid: list[int], robots: int) -> pd.DataFrame:
    """One row per viable decentralised (regime, mechanism, choice): measured, next, predicted, agrees."""
    from colony_abm.batch import replay
    from colony_abm.batch.store import open_store
    from colony_abm.theory import meanfield

    if data.folder is None:
        raise ValueError("the mean-field panel reads a store: the result set has no folder")
    store = open_store(data.folder, "RESULTS_DIR")
    runs = tol.with_choice(tol.tuned_runs(data))
    rows = []
    for r in per.itertuples(index=False):
        picked = runs[(runs[REGIME].astype(str) == str(r.regime)) & (runs[MECHANISM] == r.mechanism)
                      & (runs[CHOICE] == r.choice) & (runs[RECRUITED] > 0)]
        if picked.empty:
            continue
        scenario = replay.rebuild(store, picked.iloc[0].to_dict()).scenario
        try:
            predicted = meanfield.tolerance(meanfield.model(scenario))
        except ScenarioError:  # no p(n, theta): the centralised assignment
            continue
        measured = -1 if math.isnan(r.tolerance) else int(r.tolerance)
        upper = next((c for c in grid if c > measured), robots)
        rows.append((r.regime, r.mechanism, r.choice, measured, upper, predicted,
                     measured - 1 <= predicted <= upper))  # within one robot of [measured, upper - 1]
    return pd.DataFrame(rows, columns=COLUMNS)


def figure(table: pd.DataFrame, robots: int) -> Figure:
    """Small multiples, one panel per choice, one shared legend outside the data."""
    from colony_abm.theory.meanfield_plots import draw_tolerance_comparison

    choices = list(dict.fromkeys(table["choice"])) or ["random"]
    fig = matplotlib.figure.Figure(figsize=(4.2 * len(choices) + 1.6, 4.2), layout="constrained")
    axes = fig.subplots(1, len(choices), squeeze=False)[0]
    for ax, choice in zip(axes, choices, strict=True):
        draw_tolerance_comparison(ax, table[table["choice"] == choice], robots - 1)
        ax.set_title(f"removed: {choice}", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right center", fontsize=7)
    return Figure("meanfield_tolerance", fig, "Predicted (mean field) against measured tolerance; the bar is the "
                  "measured grid's bracket, the grey band one robot either side of the diagonal.")
