"""The fitted p(theta, n) against the record's draft frequencies, binned by theta and n.

One line per n (the other robots active, the most frequent values): points are the empirical
frequency drafts / decisions in each theta bin (their size grows with the decisions in the bin),
the line the fitted rule's expected frequency there (the mean of its p over the same decisions).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from colony_abm.fit.estimate import Fit
from colony_abm.fit.likelihood import probabilities
from colony_abm.fit.observations import Observations

BINS = 12
LINES = 6


def binned(obs: Observations, fitted: Fit, bins: int = BINS) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray,
                                                                            np.ndarray]]:
    """Per n (most frequent first): (n, bin centres, empirical frequency, fitted frequency, decisions per bin)."""
    edges = np.linspace(float(obs.theta.min()), float(obs.theta.max()) + 1e-12, bins + 1)
    where = np.clip(np.digitize(obs.theta, edges) - 1, 0, bins - 1)
    p = probabilities(fitted.rule, fitted.values, obs) if np.all(np.isfinite(fitted.values)) else np.full(len(obs),
                                                                                                          np.nan)
    n_values = np.round(obs.n).astype(np.int64)
    counts = {int(v): int(obs.deciders[n_values == v].sum()) for v in np.unique(n_values)}
    out = []
    for n in sorted(counts, key=lambda v: -counts[v])[:LINES]:
        rows = n_values == n
        m = np.bincount(where[rows], weights=obs.deciders[rows], minlength=bins)
        d = np.bincount(where[rows], weights=obs.drafts[rows], minlength=bins)
        expected = np.bincount(where[rows], weights=(p * obs.deciders)[rows], minlength=bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            out.append((n, (edges[:-1] + edges[1:]) / 2, d / m, expected / m, m))
    return sorted(out)


def draw(obs: Observations, fitted: Fit) -> Figure:
    """The figure (see the module docstring)."""
    fig = Figure(figsize=(7.0, 4.6))
    ax = fig.subplots()
    for k, (n, centres, empirical, expected, m) in enumerate(binned(obs, fitted)):
        colour = f"C{k}"
        seen = m > 0
        ax.scatter(centres[seen], empirical[seen], s=8 + 60 * np.sqrt(m[seen] / m.max()), color=colour, alpha=0.6)
        ax.plot(centres[seen], expected[seen], color=colour, label=f"n = {n}")
    ax.set_xlabel("theta (urgency the deciding robot saw)")
    ax.set_ylabel("draft frequency")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(f"{fitted.rule.name} fitted (lines) against the record (points)", fontsize=10)
    ax.legend(title="others active", fontsize=8)
    return fig
