"""Effect sizes with bootstrap confidence intervals, not only p-values.

Against negative feedback (the reference), per slice (regime, tuning) and
mechanism: the difference in failure probability, in time-mean system energy
after the recruitment, and in the extra foragers after a removal against the
no-removal controls (``colony_abm.report.controls``; the share of robots
foraging is not used: it rises mechanically as robots leave).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd

from colony_abm.report.base import Context, Section
from colony_abm.report.controls import extra_foragers
from colony_abm.report.data import MECHANISM, SLICE, ResultSet
from colony_abm.stats.bootstrap import bootstrap_ci, mean_difference

REFERENCE = "negative_feedback"


def robots_total(data: ResultSet) -> pd.Series:
    """N per run: a ``robots.count`` factor, else the base scenario's, else 12."""
    s = data.summary
    if "robots.count" in s:
        return s["robots.count"].astype(float)
    base = (data.manifest.get("base_scenario") or {}).get("robots", {}).get("count", 12)
    return pd.Series(float(base), index=s.index)


def _row(label: str, slice_: str, mech: str, a: np.ndarray, b: np.ndarray, seed: int) -> dict:
    est, lo, hi = bootstrap_ci((a, b), mean_difference, seed=seed)
    return {**({} if slice_ == "all" else {SLICE: slice_}), "effect": label, "mechanism": mech,
            "estimate": round(est, 4),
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
        has_recruit = "recruitment0_after_mean_system_energy" in s
        extra = extra_foragers(s, robots_total(data)) if has_recruit else None
        rows = []
        for j, (slice_, part) in enumerate(s.groupby(SLICE)):
            failed = (~part["survived"]).astype(float)
            ref = part[MECHANISM] == REFERENCE
            if not ref.any():
                continue
            for i, mech in enumerate(m for m in data.mechanisms if m != REFERENCE):
                this = part[MECHANISM] == mech
                if not this.any():
                    continue
                seed = context.seed + 100 * i + 10_000 * j
                rows.append(_row("difference in P(fail)", slice_, mech, failed[this].to_numpy(),
                                 failed[ref].to_numpy(), seed))
                if extra is None:  # no recruitment in these runs
                    continue
                e = part["recruitment0_after_mean_system_energy"]
                rows.append(_row("difference in mean system energy after recruitment", slice_, mech,
                                 e[this].dropna().to_numpy(), e[ref].dropna().to_numpy(), seed + 1))
                here = extra[extra[SLICE] == slice_]
                a, b = here.loc[here[MECHANISM] == mech, "E"], here.loc[here[MECHANISM] == REFERENCE, "E"]
                if len(a) and len(b):
                    rows.append(_row("difference in extra foragers after a removal (vs count-0 controls)",
                                     slice_, mech, a.to_numpy(), b.to_numpy(), seed + 2))
        table = pd.DataFrame(rows)
        shown = table.drop(columns=["lower", "upper"]) if len(table) else table
        return Section(self.title, "Each estimate is a difference of means (mechanism minus negative "
                       f"feedback) with a percentile bootstrap interval from 2000 resamples, seed {context.seed}. "
                       "Extra foragers: active robots after a removal beyond the no-removal control's rate "
                       "applied to the robots that remain (see the notes).",
                       [("Effect sizes", shown)], results={"table": table})
