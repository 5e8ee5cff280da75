"""Effect sizes with bootstrap confidence intervals, not only p-values.

Against negative feedback (the reference), per mechanism: the difference in
failure probability, in time-mean system energy after the recruitment, and
in the change of the per-capita share of robots foraging after it.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd

from colony_abm.report.base import Context, Section
from colony_abm.report.data import MECHANISM, RECRUITED, ResultSet
from colony_abm.stats.bootstrap import bootstrap_ci, mean_difference

REFERENCE = "negative_feedback"


def robots_total(data: ResultSet) -> pd.Series:
    """N per run: a ``robots.count`` factor, else the base scenario's, else 12."""
    s = data.summary
    if "robots.count" in s:
        return s["robots.count"].astype(float)
    base = (data.manifest.get("base_scenario") or {}).get("robots", {}).get("count", 12)
    return pd.Series(float(base), index=s.index)


def share_change(data: ResultSet) -> pd.Series:
    """Per run: share of the robots present that forage, after the recruitment minus before."""
    s = data.summary
    n = robots_total(data)
    after = s["recruitment0_after_mean_n_active"] / (n - s[RECRUITED]).where(n > s[RECRUITED])
    before = s["recruitment0_before_mean_n_active"] / n
    return after - before


def _row(label: str, mech: str, a: np.ndarray, b: np.ndarray, seed: int) -> dict:
    est, lo, hi = bootstrap_ci((a, b), mean_difference, seed=seed)
    return {"effect": label, "mechanism": mech, "estimate": round(est, 4),
            "bootstrap 95%": f"[{lo:.4f}, {hi:.4f}]", "lower": lo, "upper": hi,
            "n": f"{a.size} vs {b.size}"}


class EffectSizes:
    """Differences from negative feedback with percentile-bootstrap intervals (seeded)."""

    name: ClassVar[str] = "effects"
    title: ClassVar[str] = "Effect sizes against negative feedback"

    def applies(self, data: ResultSet) -> bool:
        return REFERENCE in data.mechanisms and len(data.mechanisms) > 1

    def run(self, data: ResultSet, context: Context) -> Section:
        s = data.summary
        failed = (~s["survived"]).astype(float)
        ref = s[MECHANISM] == REFERENCE
        has_recruit = "recruitment0_after_mean_system_energy" in s
        change = share_change(data) if has_recruit else None
        rows = []
        for i, mech in enumerate(m for m in data.mechanisms if m != REFERENCE):
            this = s[MECHANISM] == mech
            seed = context.seed + 100 * i
            rows.append(_row("difference in P(fail)", mech, failed[this].to_numpy(), failed[ref].to_numpy(), seed))
            if has_recruit:
                e = s["recruitment0_after_mean_system_energy"]
                rows.append(_row("difference in mean system energy after recruitment", mech,
                                 e[this].dropna().to_numpy(), e[ref].dropna().to_numpy(), seed + 1))
                rows.append(_row("difference in change of foraging share after recruitment", mech,
                                 change[this].dropna().to_numpy(), change[ref].dropna().to_numpy(), seed + 2))
        table = pd.DataFrame(rows)
        shown = table.drop(columns=["lower", "upper"]) if len(table) else table
        return Section(self.title, "Each estimate is a difference of means (mechanism minus negative "
                       f"feedback) with a percentile bootstrap interval from 2000 resamples, seed {context.seed}.",
                       [("Effect sizes", shown)], results={"table": table})
