"""The mean-field model's figures: the trajectory, the bifurcation diagram, the phase map.

Each function draws on the axes it is given (the object-oriented Matplotlib
API, no global style) from the tables :mod:`colony_abm.theory.meanfield` returns.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.axes import Axes

ACTIVE, IDLE, ENERGY = "#c0392b", "#1f4e79", "#2e7d32"


def draw_trajectory(robots: Axes, energy: Axes, frame: pd.DataFrame, removal: float | None = None) -> None:
    """Robots active, idle and present (top), colony and system energy (bottom), against time."""
    t = frame["t"]
    robots.plot(t, frame["searching"] + frame["returning"], color=ACTIVE, label="active (searching + returning)")
    robots.plot(t, frame["returning"], color=ACTIVE, ls=":", label="returning")
    robots.plot(t, frame["idle"], color=IDLE, label="idle")
    robots.plot(t, frame["present"], color="#777777", ls="--", label="present")
    robots.set_ylabel("expected robots")
    robots.legend(loc="upper right", fontsize=8)
    energy.plot(t, frame["energy"], color=ENERGY, label="colony energy J")
    energy.plot(t, frame["system_energy"], color=ENERGY, ls="--", label="system energy J - deficits")
    energy.set_xlabel("t (s)")
    energy.set_ylabel("energy")
    energy.legend(loc="upper right", fontsize=8)
    for ax in (robots, energy):
        if removal is not None:
            ax.axvline(removal, color="black", lw=0.8, ls=":")
    robots.set_title("mean-field trajectory")


def draw_bifurcation(ax: Axes, table: pd.DataFrame, robots: int) -> None:
    """Fixed points' active robots against the robots present: stable filled, unstable hollow."""
    stable = table[table["stable"]]
    unstable = table[~table["stable"]]
    ax.plot(stable["present"], stable["active"], "o", color=ACTIVE, label="stable fixed point")
    ax.plot(unstable["present"], unstable["active"], "o", mfc="none", color=ACTIVE, label="unstable fixed point")
    none = sorted(set(range(robots + 1)) - set(table["present"].astype(int)))
    ax.plot(none, np.zeros(len(none)), "x", color="black", label="no surviving fixed point")
    ax.plot([0, robots], [0, robots], color="#bbbbbb", lw=0.8, ls="--")
    ax.set_xlabel("robots present")
    ax.set_ylabel("active robots at the fixed point")
    ax.set_xlim(-0.5, robots + 0.5)
    ax.set_title("fixed points against the robots present")
    ax.legend(loc="upper left", fontsize=8)


def draw_phase(ax: Axes, table: pd.DataFrame, x: str, y: str) -> None:
    """Predicted survival over two parameters (green survives, red fails)."""
    grid = table.pivot(index=y, columns=x, values="survived").astype(float)
    xs, ys = grid.columns.to_numpy(dtype=float), grid.index.to_numpy(dtype=float)
    ax.pcolormesh(_edges(xs), _edges(ys), grid.to_numpy(), cmap="RdYlGn", vmin=0, vmax=1, shading="flat")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title("predicted survival (green) over two parameters")


def _edges(centres: np.ndarray) -> np.ndarray:
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def draw_tolerance_comparison(ax: Axes, joined: pd.DataFrame, top: int) -> None:
    """Predicted (mean field) against measured tolerance, a marker per regime, a point per mechanism.

    ``joined`` has columns regime, mechanism, measured, predicted (robots removed; -1: not even 0) and,
    optionally, ``next`` (the measured grid's next count: the measured tolerance is then "at least
    measured, below next", drawn as a horizontal bar). The diagonal and the band of one robot either
    side are drawn; the legend is the caller's (``fig.legend``), outside the data.
    """
    line = np.array([-1.5, top + 1.5])
    ax.fill_between(line, line - 1, line + 1, color="#dddddd", label="within one robot")
    ax.plot(line, line, color="#777777", lw=0.8)
    markers = "osD^v<>ph*"
    for k, (regime, rows) in enumerate(joined.groupby("regime", sort=True)):
        upper = (rows["next"] - 1 - rows["measured"]).clip(lower=0) if "next" in rows else 0 * rows["measured"]
        ax.errorbar(rows["measured"], rows["predicted"], xerr=[0 * upper, upper], fmt=markers[k % len(markers)],
                    ms=5, capsize=2, elinewidth=0.8, label=str(regime))
        for r in rows.itertuples(index=False):
            ax.annotate(str(r.mechanism), (r.measured, r.predicted), fontsize=6, xytext=(3, 3),
                        textcoords="offset points")
    ax.set_xlim(-1.5, top + 1.5)
    ax.set_ylim(-1.5, top + 1.5)
    ax.set_xlabel("measured tolerance (robots removed)")
    ax.set_ylabel("predicted tolerance (mean field)")
