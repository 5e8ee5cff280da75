"""Foragers after a removal against no-removal controls: does the mechanism compensate?

The share of robots present that forage rises mechanically when robots leave
(a mechanism that keeps about n* foragers doubles its share when half the
robots go), and a before/after comparison within a run also sees the colony's
energy trend. So the comparison is in absolute foragers, against a control.

For a run that recruited k of N robots at time t_r, its control is the run of
the same mechanism, slice (regime, tuning), choice and replicate with nobody
recruited (count 0), over the same window (t >= t_r). Let A be the run's mean
number of active robots after t_r and C the control's. Had the N - k robots that
remain behaved as the same robots did without the removal, A would be
C (N - k) / N (robots are exchangeable: each of the control's robots is active
a fraction C / N of the time). The *extra foragers* of the run are

    E = A - C (N - k) / N,

positive when the remaining robots forage more than they would have
(compensation), negative when they forage less (a positive-feedback
withdrawal). A - C, the foragers lost outright, is reported beside it.
Runs that recruited several times, or failed before the recruitment, are left
out, and so are controls that did not stay alive over the whole window (a
control that died after t_r forages less because it died, not because its
robots held back): a run whose control died has no control. E is averaged per
replicate (its runs share one control), and the replicate means are the units
of the bootstrap.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, SLICE

AFTER = "recruitment0_after_mean_n_active"


def extra_foragers(summary: pd.DataFrame, robots: pd.Series) -> pd.DataFrame:
    """Per removal run with a control: ``E``, ``lost`` (A - C), and its grouping columns."""
    if AFTER not in summary or "replicate" not in summary:
        return pd.DataFrame(columns=[SLICE, MECHANISM, CHOICE, RECRUITED, "replicate", "E", "lost"])
    s = summary.assign(N=robots.to_numpy(dtype=float))
    early = (~s["survived"]) & (s["failure_time"] < s["recruitment0_time"]) if "failure_time" in s else False
    s = s[~early]
    keys = [SLICE, MECHANISM, "replicate"]
    controls = s[(s[RECRUITED] == 0) & s["survived"].astype(bool)]  # alive over the whole window
    by_choice = controls.groupby([*keys, CHOICE])[AFTER].mean()
    any_choice = controls.groupby(keys)[AFTER].mean()
    runs = s[s[RECRUITED] > 0].copy()
    index = pd.MultiIndex.from_frame(runs[[*keys, CHOICE]])
    c = by_choice.reindex(index).to_numpy()
    fallback = any_choice.reindex(pd.MultiIndex.from_frame(runs[keys])).to_numpy()
    runs["C"] = np.where(np.isnan(c), fallback, c)
    runs = runs.dropna(subset=["C", AFTER])
    runs["E"] = runs[AFTER] - runs["C"] * (runs["N"] - runs[RECRUITED]) / runs["N"]
    runs["lost"] = runs[AFTER] - runs["C"]
    return runs[[SLICE, MECHANISM, CHOICE, RECRUITED, "replicate", "E", "lost"]]


def per_replicate(extra: pd.DataFrame) -> pd.DataFrame:
    """Mean E and A - C per (slice, mechanism, replicate): the independent units."""
    return extra.groupby([SLICE, MECHANISM, "replicate"])[["E", "lost"]].mean().reset_index()
