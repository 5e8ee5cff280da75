"""A phase diagram: P(fail) over robots recruited x the regime parameter, per mechanism, with the theory.

The regime parameter is the recipe's ``[options.phase] parameter``, else a
``regime`` column, else the theory's ``dominance_theta``
(colony_abm.report.analyses.regime). The theory's boundaries, from the runs'
own columns (colony_abm.theory.regimes, the same as ``colony-abm game --cascade``):

- the capacity limit K: beyond N - K robots recruited, fewer than K remain,
  and every failure is a capacity failure (a dashed vertical line);
- forage dominance theta_d = 1: in the rows above the dotted line foraging
  never becomes dominant before the colony fails (rows are sorted by
  theta_d, each labelled with it);
- cells where theory says a coordination failure is possible are outlined.
"""

from __future__ import annotations

from typing import ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd
from matplotlib.patches import Rectangle

from colony_abm.report.analyses.effects import robots_total
from colony_abm.report.analyses.regime import DOMINANCE, REGIME, with_regime
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, RECRUITED, ResultSet


def phase_table(summary: pd.DataFrame) -> pd.DataFrame:
    """Per (mechanism, regime, recruited): runs, P(fail), the theory's verdict, theta_d and K."""
    agg = {"runs": ("survived", "size"), "failures": ("survived", lambda s: int((~s).sum()))}
    for column, how in (("cascade_possible", lambda v: bool(v.mean() >= 0.5)), (DOMINANCE, "mean"),
                        ("capacity_limit", "max")):
        if column in summary:
            agg[column] = (column, how)
    out = summary.groupby([MECHANISM, REGIME, RECRUITED]).agg(**agg).reset_index()
    out["p_fail"] = out["failures"] / out["runs"]
    return out


def boundaries(table: pd.DataFrame, robots: int) -> pd.DataFrame:
    """Per (mechanism, regime): theta_d, the capacity boundary N - K and the counts where a cascade is possible."""
    rows = []
    for (mech, regime), part in table.groupby([MECHANISM, REGIME], sort=False):
        possible = part.loc[part["cascade_possible"], RECRUITED].tolist() if "cascade_possible" in part else []
        limit = int(part["capacity_limit"].max()) if "capacity_limit" in part else None
        rows.append({MECHANISM: mech, REGIME: regime,
                     "dominance theta": float(part[DOMINANCE].mean()) if DOMINANCE in part else np.nan,
                     "capacity limit K": limit,
                     "capacity boundary (recruited > N - K)": robots - limit if limit is not None else None,
                     "cascade possible at recruited": ", ".join(map(str, possible)) or "none"})
    return pd.DataFrame(rows)


class PhaseDiagram:
    """P(fail) per mechanism over robots recruited x regime, with the theory's boundaries drawn."""

    name: ClassVar[str] = "phase"
    title: ClassVar[str] = "Phase diagram: failure over robots recruited and regime, against theory"

    def applies(self, data: ResultSet) -> bool:
        return data.varies(RECRUITED) and "survived" in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        summary, source = with_regime(data.summary, context.option(self.name, "parameter", None))
        if source is None:
            summary = summary.assign(**{REGIME: "all runs"})
        table = phase_table(summary)
        robots = int(robots_total(data).max())
        bounds = boundaries(table, robots)
        section = Section(self.title, results={"table": table, "boundaries": bounds, "regime": source})
        section.text = (
            f"Each cell is the fraction of colonies that failed, for robots recruited (columns) and the "
            f"regime (rows: `{source or 'one regime'}`, sorted by forage dominance theta_d). The theory "
            "(docs/theory.md; `colony-abm game --cascade`) is drawn over it: right of the dashed line fewer "
            "robots remain than the capacity limit; above the dotted line foraging is never dominant before "
            "the colony fails (theta_d >= 1); outlined cells are where a coordination failure is possible.")
        section.tables.append(("The theory's boundaries per mechanism and regime", bounds.round(3)))
        section.figures.append(self._plot(table, data, context, robots))
        return section

    def _plot(self, table: pd.DataFrame, data: ResultSet, context: Context, robots: int) -> Figure:
        mechs = [m for m in data.mechanisms if m in set(table[MECHANISM])]
        counts = sorted(table[RECRUITED].unique())
        rows = max(1, table.groupby(MECHANISM)[REGIME].nunique().max())
        fig = matplotlib.figure.Figure(figsize=(4.8 * len(mechs) + 1.0, 2.4 + 0.55 * rows), layout="constrained")
        axes = fig.subplots(1, len(mechs), squeeze=False)
        image = None
        for ax, mech in zip(axes[0], mechs, strict=True):
            part = table[table[MECHANISM] == mech]
            order = _rows(part)
            grid = part.pivot_table(index=REGIME, columns=RECRUITED, values="p_fail").reindex(
                index=order, columns=counts)
            image = ax.imshow(grid.to_numpy(dtype=float), origin="lower", aspect="auto", vmin=0, vmax=1,
                              cmap="magma_r", extent=(-0.5, len(counts) - 0.5, -0.5, len(order) - 0.5))
            _draw_theory(ax, part, order, counts, robots)
            ax.set_xticks(range(len(counts)), [str(c) for c in counts], fontsize=7)
            ax.set_yticks(range(len(order)), [_label(part, r) for r in order], fontsize=7)
            ax.set(title=mech, xlabel="robots recruited")
            ax.grid(False)
        if image is not None:
            fig.colorbar(image, ax=axes[0].tolist(), label="P(colony fails)", shrink=0.9)
        return Figure("phase_diagram", fig,
                      "P(fail) per cell; dashed: capacity boundary (recruited > N - K); dotted: theta_d = 1; "
                      "outlined: theory says a coordination failure is possible.")


def _rows(part: pd.DataFrame) -> list:
    """Regime levels of one mechanism, sorted by their mean theta_d (then by name)."""
    if DOMINANCE not in part:
        return sorted(part[REGIME].unique(), key=str)
    theta = part.groupby(REGIME)[DOMINANCE].mean()
    return sorted(theta.index, key=lambda r: (theta[r], str(r)))


def _label(part: pd.DataFrame, regime) -> str:
    if DOMINANCE not in part:
        return str(regime)
    theta = part.loc[part[REGIME] == regime, DOMINANCE].mean()
    return f"{regime} (θd {theta:.2f})" if not isinstance(regime, float) else f"θd {theta:.2f}"


def _draw_theory(ax, part: pd.DataFrame, order: list, counts: list, robots: int) -> None:
    if "capacity_limit" in part:
        edge = robots - int(part["capacity_limit"].max())  # recruited > edge leaves fewer than K
        if counts[0] <= edge < counts[-1]:
            x = counts.index(next(c for c in counts if c > edge)) - 0.5
            ax.axvline(x, color="#1f77b4", ls="--", lw=1.5)
    if DOMINANCE in part:
        theta = part.groupby(REGIME)[DOMINANCE].mean().reindex(order).to_numpy()
        below = np.flatnonzero(theta < 1.0)
        if 0 < below.size < len(order):
            ax.axhline(below[-1] + 0.5, color="#2ca02c", ls=":", lw=2)
    if "cascade_possible" in part:
        for _, cell in part[part["cascade_possible"]].iterrows():
            x, y = counts.index(cell[RECRUITED]), order.index(cell[REGIME])
            ax.add_patch(Rectangle((x - 0.5, y - 0.5), 1, 1, fill=False, ec="#17becf", lw=1.6))
