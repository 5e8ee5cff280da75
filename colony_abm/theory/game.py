"""Game analysis as code: Lemma 1 bounds, the mixed region, n* and p tables, assumptions.

For a game-theoretic mechanism (one with a ``marginal_utility`` and
``bounds``), :func:`analyse` gives

- the Lemma 1 bounds for an unbounded swarm and for the N robots present:
  idling strictly dominant at or below the first, foraging at or above the
  second; between them the mixed region (negative feedback) or the region
  of multiple equilibria that the global game's noise resolves (positive);
- the paper's assumptions and what follows when they fail (``notes``);
- n*(theta) and p(n, theta) tables;

and :func:`draw_marginal_utility` draws the paper's marginal-utility figure:
pi(0, theta) and pi(inf, theta) (for positive feedback pi(N - 1, theta),
the lines swapped) with the region between the bounds shaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from colony_abm.errors import ScenarioError

THETAS = np.round(np.linspace(0.0, 1.0, 11), 10)


@dataclass(frozen=True)
class GameAnalysis:
    """The analysis of one mechanism's game for ``n_present`` robots."""

    mechanism: str
    feedback: str
    n_present: int
    bounds_unbounded: tuple[float, float]
    bounds_finite: tuple[float, float]
    notes: list[str]
    n_star: pd.DataFrame
    p_table: pd.DataFrame

    @property
    def region(self) -> str:
        """What lies between the bounds for this kind of feedback."""
        return {"negative": "mixed equilibrium", "positive": "multiple equilibria (threshold selects)",
                "none": "empty: one switching point"}.get(self.feedback, "between the bounds")

    def text(self) -> str:
        """The analysis as a plain-text report."""
        lo, hi = self.bounds_unbounded
        flo, fhi = self.bounds_finite
        lines = [
            f"mechanism: {self.mechanism} ({self.feedback} feedback), N = {self.n_present}",
            f"Lemma 1, unbounded swarm: idle dominant for theta <= {lo:.4g}, forage dominant for "
            f"theta >= {hi:.4g}",
            f"Lemma 1, N = {self.n_present}: idle dominant for theta <= {flo:.4g}, forage dominant for "
            f"theta >= {fhi:.4g}",
            f"between the bounds: {self.region}",
        ]
        lines += [f"note: {n}" for n in self.notes] or ["assumptions: all hold"]
        lines += ["", "n*(theta), capped at N:", self.n_star.to_string(index=False, float_format="%.3f"),
                  "", "p(n, theta): rows n (others active), columns theta:",
                  self.p_table.to_string(float_format="%.3f")]
        return "\n".join(lines)


def _require_game(mechanism: Any) -> None:
    if not hasattr(mechanism, "marginal_utility") or not hasattr(mechanism, "bounds"):
        raise ScenarioError(
            f"mechanism {mechanism.name!r} is not a game: it has no marginal utility "
            f"(game analysis applies to mechanisms with one, e.g. negative_feedback, positive_feedback)")


def analyse(mechanism: Any, n_present: int = 12, thetas: np.ndarray = THETAS) -> GameAnalysis:
    """Analyse ``mechanism``'s game for ``n_present`` robots."""
    _require_game(mechanism)
    n_star = pd.DataFrame({"theta": thetas,
                           "n_star": [mechanism.equilibrium(float(t), n_present) for t in thetas]})
    table = pd.DataFrame(
        [[mechanism.probability(n, float(t), n_present) for t in thetas] for n in range(n_present)],
        index=pd.Index(range(n_present), name="n"), columns=[f"{t:g}" for t in thetas])
    return GameAnalysis(mechanism.name, mechanism.feedback, n_present, mechanism.bounds(),
                        mechanism.bounds(n_present), mechanism.notes(), n_star, table)


def draw_marginal_utility(ax: Axes, mechanism: Any, n_present: int = 12) -> None:
    """pi(0, theta) and pi(many, theta) against theta, the region between the bounds shaded."""
    _require_game(mechanism)
    lo, hi = mechanism.bounds(n_present)
    span = [v for v in (lo, hi) if math.isfinite(v)] or [0.0, 1.0]
    theta = np.linspace(min(-0.25, min(span) - 0.25), max(1.25, max(span) + 0.25), 400)
    many = n_present - 1 if mechanism.feedback == "positive" else 1e6
    few = np.array([mechanism.marginal_utility(0, t) for t in theta])
    lots = np.array([mechanism.marginal_utility(many, t) for t in theta])
    many_label = f"n = N - 1 = {n_present - 1}" if mechanism.feedback == "positive" else "n → ∞"
    ax.plot(theta, few, ls="-.", lw=2.2, color="#1f4e79", label="π(0, θ)")
    ax.plot(theta, lots, ls="-.", lw=2.2, color="#c0392b", label=f"π({many_label}, θ)")
    upper, lower = np.maximum(few, lots), np.minimum(few, lots)
    inside = (upper > 0) & (lower < 0)
    ax.fill_between(theta, lower, upper, where=inside, color="#82e0aa", alpha=0.45,
                    label=_region_label(mechanism.feedback))
    ax.axhline(0, color="black", lw=0.8)
    ax.axvline(0, color="#999999", lw=0.6)
    ax.axvline(1, color="#999999", lw=0.6, ls=":")
    ax.set_xlabel("θ = 1 - s (urgency)")
    ax.set_ylabel("marginal utility π(n, θ)")
    ax.set_title(f"{mechanism.name}: marginal utility of foraging (N = {n_present})")
    ax.legend(loc="upper left", fontsize=8)


def _region_label(feedback: str) -> str:
    return {"negative": "mixed Nash equilibrium", "positive": "multiple equilibria"}.get(
        feedback, "between the bounds")
