"""Why colonies failed: counts of each failure kind per mechanism and robots recruited.

Every run carries ``failure_kind`` (colony_abm.theory.attribution): ``survived``,
``pre_removal``, ``capacity``, ``congestion`` or ``coordination``. The coordination
fraction is taken among the failures after the removal (every kind but the first two),
with its Wilson interval; the theory's verdict (``cascade_possible``) is shown
beside it, so that a coordination failure where theory excludes one stands out.
"""

from __future__ import annotations

from typing import ClassVar

import pandas as pd

from colony_abm.report.analyses.regime import REGIME, with_regime
from colony_abm.report.base import Context, Section
from colony_abm.report.data import MECHANISM, RECRUITED, ResultSet, distinct_runs
from colony_abm.stats.proportions import wilson
from colony_abm.theory.attribution import FAILURES, IDLE_ROBOTS, KINDS, sensitivity

RULE = (
    "**The rule.** A run *survived*, or failed *pre_removal* (before the first recruitment that took "
    "anyone, in a scenario that recruits), or by *capacity* (fewer robots present than the capacity "
    "limit: the fewest robots that, always foraging, out-forage the trickle loss, measured by "
    "simulation; docs/theory.md), or else by what happened in the final descent: one trip from scratch before "
    "the system energy last fell below the floor (the energy that lasts one trip from scratch at the trickle loss; "
    "from the recruitment on). *Congestion* if on average at least as many robots were active in that "
    "window as hold the colony when every trip starts from scratch (the robots were working but their "
    "deliveries stalled: a jam at the nest under the CBF filter); else *coordination* if on average at "
    f"least {IDLE_ROBOTS:g} robots were idle in that window (idle robots stayed idle while the energy "
    "fell through the floor); *capacity* otherwise (every present robot was active). Robot-seconds "
    "come from the state-change events, so they are exact whatever the recording resolution. "
    "Coordination fraction = coordination / (capacity + congestion + coordination), with a Wilson "
    "interval.")


def attribution_table(summary: pd.DataFrame, by: list[str], level: float = 0.95) -> pd.DataFrame:
    """Runs, counts and fractions of each failure kind per group ``by``, coordination share with Wilson."""
    counts = (summary.groupby(by)["failure_kind"].value_counts().unstack(fill_value=0)
              .reindex(columns=list(KINDS), fill_value=0))
    out = counts.assign(runs=counts.sum(axis=1))
    for kind in KINDS[1:]:
        out[f"{kind} fraction"] = out[kind] / out["runs"]
    failures = out[list(FAILURES)].sum(axis=1)
    out["coordination share"] = (out["coordination"] / failures).where(failures > 0)
    bounds = [wilson(int(c), int(f), level) if f else (float("nan"),) * 2
              for c, f in zip(out["coordination"], failures, strict=True)]
    out["share lower"], out["share upper"] = zip(*bounds, strict=True) if bounds else ((), ())
    if "cascade_possible" in summary:
        out["theory: cascade possible"] = summary.groupby(by)["cascade_possible"].agg(_verdict)
    return out.reset_index()


def _verdict(possible: pd.Series) -> str:
    """yes, no, or the share of the group's runs where theory says possible (it depends on the count)."""
    share = float(possible.mean())
    return "yes" if share == 1 else "no" if share == 0 else f"in {share:.0%} of runs"


class Attribution:
    """Failure kinds per mechanism, regime and robots recruited, with the rule stated."""

    name: ClassVar[str] = "attribution"
    title: ClassVar[str] = "Failure attribution: capacity, congestion or coordination"

    def applies(self, data: ResultSet) -> bool:
        return "failure_kind" in data.summary

    def run(self, data: ResultSet, context: Context) -> Section:
        # each run once: the count-0 runs of two choices that share their seed are one run
        summary, source = with_regime(distinct_runs(data.summary), context.option(self.name, "parameter", None))
        groups = [REGIME] if source else []
        pooled = attribution_table(summary, [MECHANISM, *groups], context.level)
        cells = attribution_table(summary, [MECHANISM, *groups, RECRUITED], context.level)
        section = Section(self.title, results={"pooled": pooled, "cells": cells, "regime": source})
        if "cascade_possible" in summary:
            verdict = summary.assign(theory=summary["cascade_possible"].map({True: "possible", False: "excluded"}))
            by_theory = attribution_table(verdict, [MECHANISM, *groups, "theory"], context.level)
            section.results["by_theory"] = by_theory
        text = [RULE]
        if source:
            text.append(f"Runs are split by regime (`{source}`).")
        text.append(_surprises(cells))
        section.text = "\n\n".join(text)
        section.tables.append(("Failure kinds per mechanism" + (" and regime" if source else "")
                               + ", pooled over robots recruited", _shown(pooled)))
        if "by_theory" in section.results:
            section.tables.append(("Failure kinds where theory says a coordination failure is possible or "
                                   "excluded (the runs' own verdicts)",
                                   _shown(section.results["by_theory"]).drop(columns=["theory: cascade possible"])))
        section.tables.append(("Failure kinds per design point", _shown(cells)))
        if "descent_length" in summary:  # the counts with each threshold of the rules moved (theory.attribution)
            moved = section.results["sensitivity"] = sensitivity(summary)
            section.tables.append(("Sensitivity: failure kinds with each threshold moved", moved))
        return section


def _surprises(cells: pd.DataFrame) -> str:
    """A sentence on coordination failures where theory excludes them (or their absence)."""
    if "theory: cascade possible" not in cells:
        return ""
    excluded = cells[cells["theory: cascade possible"] == "no"]
    n, runs = int(excluded["coordination"].sum()), int(excluded["runs"].sum())
    return (f"In the {len(excluded)} design points where theory excludes a coordination failure "
            f"({runs} runs), {n} coordination failure{'s' if n != 1 else ''} occurred.")


def _shown(table: pd.DataFrame) -> pd.DataFrame:
    out = table.copy()
    share = [f"{s:.2f} [{lo:.2f}, {hi:.2f}]" if pd.notna(s) else "-"
             for s, lo, hi in zip(out["coordination share"], out["share lower"], out["share upper"], strict=True)]
    out = out.drop(columns=["coordination share", "share lower", "share upper"]
                   + [f"{k} fraction" for k in KINDS[1:]])
    out["coordination share [95%]"] = share
    return out
