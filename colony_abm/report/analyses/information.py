"""How much latency or locality negative feedback can take before a removal cascades (docs/information.md).

The experiment's regimes are information models (a ``regime`` factor whose
levels set ``information.*``, read from the store's manifest). For every
mechanism, removal and regime the section gives the failure probability with
its Wilson interval, and its difference from the broadcast with the same
removal, paired run by run (the regimes share their seeds: common random
numbers) with Newcombe's paired interval. The verdict on a regime, for a
removal of k > 0 robots:

- **holds**: the whole interval of the difference lies below ``margin``
  (recipe option, default 0.10): the regime fails less than ``margin``
  more often than the broadcast;
- **cascades**: the whole interval lies above ``margin``: it fails more
  often by more than the margin (this refutes the rule below);
- **worse**: neither, but the interval lies above 0: it fails more often,
  by an excess the runs cannot place on either side of the margin;
- **undecided**: none of these (the power is given).

The rule stated before the data (so the data can refute it): negative
feedback holds at every latency shorter than the colony's coast time after
the removal (the energy stored then over the trickle loss, several hundred
seconds) and at every radius when the idle robots hear the nest's beacon,
because a late belief of n only delays the replacement drafts by the
latency, and a local count errs low (idle robots in the nest hear idle
robots), which drafts more, not less. The controls (k = 0) say whether a
regime fails without any removal, i.e. whether the information, not the
removal, is the cause.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import matplotlib.figure
import numpy as np
import pandas as pd

from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import MECHANISM, RECRUITED, REGIME, ResultSet
from colony_abm.stats.power import paired_failures
from colony_abm.stats.proportions import wilson

REFERENCE_REGIME = "broadcast"
FOCUS = "negative_feedback"


def conditions(manifest: dict[str, Any]) -> pd.DataFrame:
    """Each regime's information model and its settings, from the manifest's regimes (one row per regime)."""
    rows = []
    for name, spec in (manifest.get("regimes") or {}).items():
        o = spec.get("overrides", {})
        model = o.get("information.model", "broadcast")
        rows.append({REGIME: name, "model": model,
                     "latency_s": float(o.get("information.latency", 0.0)) if model == "delayed" else np.nan,
                     "loss": float(o.get("information.loss", 0.0)) if model == "delayed" else np.nan,
                     "radius_m": float(o.get("information.radius", 5.0)) if model == "local" else np.nan,
                     "theta": o.get("information.theta", "beacon") if model == "local" else "exact"})
    return pd.DataFrame(rows)


def failure_cells(summary: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Runs, failures, P(fail) and its Wilson interval per (mechanism, regime, recruited)."""
    failed = summary.assign(failed=~summary["survived"])
    out = failed.groupby([MECHANISM, REGIME, RECRUITED])["failed"].agg(runs="size", failures="sum").reset_index()
    out["p_fail"] = out["failures"] / out["runs"]
    bounds = [wilson(int(f), int(n), level) for f, n in zip(out["failures"], out["runs"], strict=True)]
    out["lower"], out["upper"] = zip(*bounds, strict=True) if bounds else ((), ())
    return out


def paired_differences(summary: pd.DataFrame, level: float = 0.95, margin: float = 0.10) -> pd.DataFrame:
    """Each regime against the broadcast, run paired with run (same mechanism, removal and replicate)."""
    s = summary.assign(failed=~summary["survived"])
    keys = [MECHANISM, RECRUITED, "replicate"]
    reference = s[s[REGIME] == REFERENCE_REGIME].set_index(keys)["failed"]
    rows = []
    for (mech, regime, k), part in s[s[REGIME] != REFERENCE_REGIME].groupby([MECHANISM, REGIME, RECRUITED]):
        pairs = part.set_index(keys)["failed"].to_frame("a").join(reference.rename("b"), how="inner")
        if pairs.empty:
            continue
        d, lo, hi, mdd = paired_failures(pairs["a"].to_numpy(bool), pairs["b"].to_numpy(bool), level)
        verdict = ("holds" if hi < margin else "cascades" if lo > margin else "worse" if lo > 0
                   else "undecided")
        verdict = verdict if k > 0 else ("fails without removal" if lo > 0 else "-")
        rows.append({MECHANISM: mech, REGIME: regime, RECRUITED: k, "pairs": len(pairs), "difference": d,
                     "lower": lo, "upper": hi, "verdict": verdict,  # power only beside an undecided verdict
                     "detectable (80% power)": mdd if verdict == "undecided" else np.nan})
    return pd.DataFrame(rows)


def tolerance(diffs: pd.DataFrame, where: pd.DataFrame, mechanism: str = FOCUS) -> dict[str, Any]:
    """How far along each axis (latency up, radius down, theta from the beacon) every removal holds.

    The regimes are walked from the mildest: ``tolerated`` is the last value of
    the run of values, from the mildest, at which every removal holds (None when
    the mildest does not); ``broken`` the first value at which one cascades.
    """
    verdicts = diffs[(diffs[MECHANISM] == mechanism) & (diffs[RECRUITED] > 0)].merge(where, on=REGIME)
    out: dict[str, Any] = {}
    for axis, column, harder in (("latency", "latency_s", 1.0), ("radius", "radius_m", -1.0)):
        rows = verdicts.dropna(subset=[column])
        if axis == "radius":
            rows = rows[rows["theta"] == "beacon"]
        tolerated, broken, holding = None, None, True
        for value, group in sorted(rows.groupby(column), key=lambda item: harder * item[0]):
            holding = holding and bool((group["verdict"] == "holds").all())
            if holding:
                tolerated = float(value)
            if broken is None and (group["verdict"] == "cascades").any():
                broken = float(value)
        out[axis] = {"tolerated": tolerated, "broken": broken}
    return out


class InformationTolerance:
    """Failure under each information model against the broadcast; the tolerance of negative feedback."""

    name: ClassVar[str] = "information"
    title: ClassVar[str] = "How much latency or locality negative feedback takes before a removal cascades"

    def applies(self, data: ResultSet) -> bool:
        where = conditions(data.manifest)
        return (REGIME in data.summary and not where.empty and REFERENCE_REGIME in set(where[REGIME])
                and (where["model"] != "broadcast").any() and "replicate" in data.summary)

    def run(self, data: ResultSet, context: Context) -> Section:
        margin = float(context.option(self.name, "margin", 0.10))
        where = conditions(data.manifest)
        cells = failure_cells(data.summary, context.level)
        diffs = paired_differences(data.summary, context.level, margin)
        found = tolerance(diffs, where)
        section = Section(self.title, results={"cells": cells, "differences": diffs, "tolerance": found})
        section.text = self._text(diffs, found, margin, data)
        section.tables.append(("The information regimes", where))
        section.tables.append((f"Difference in P(fail) from the broadcast, paired run by run (Newcombe "
                               f"{context.level:.0%}); verdict for removals k > 0 at margin {margin}",
                               _rounded(diffs)))
        section.tables.append((f"P(fail) [Wilson {context.level:.0%}] per regime; columns: robots removed",
                               _pivot(cells)))
        section.figures.append(self._plot(cells, where, data, context))
        return section

    def _text(self, diffs: pd.DataFrame, found: dict[str, Any], margin: float, data: ResultSet) -> str:
        mine = diffs[(diffs[MECHANISM] == FOCUS) & (diffs[RECRUITED] > 0)]
        lines = [
            "**Rule (stated before the data).** Negative feedback holds, failing at most "
            f"{margin:.2f} more often than under the broadcast, at every latency shorter than the colony's "
            "coast time after the removal and at every radius when the idle robots hear the nest's beacon: a "
            "late n delays the replacement drafts by the latency only, and a local count errs low (robots in "
            "the nest hear robots in the nest), which drafts more. **Refuted** by any such regime whose "
            f"interval lies above {margin:.2f} (*cascades*); an interval above 0 only is *worse*.",
            f"**Power.** {int(mine['pairs'].min()) if len(mine) else 0} pairs a cell; where a verdict is "
            "*undecided* (a lack of power, not a hold), the smallest excess failure detectable with 80% power "
            f"ranges over {_range(mine['detectable (80% power)'])} (McNemar, from each cell's discordance); a "
            "decided cell shows none.",
        ]
        lat, rad = found["latency"], found["radius"]
        lines.append(f"**Answer.** Negative feedback: {_answer(('latency', 'latencies', 'up to'), 's', lat)}; "
                     f"{_answer(('radius', 'radii', 'down to'), 'm', rad)} (theta from the beacon).")
        cascading = diffs[(diffs[RECRUITED] > 0) & (diffs["verdict"] == "cascades")]
        if len(cascading):
            named = ", ".join(f"{m} under {r} ({k} removed)" for m, r, k in
                              zip(cascading[MECHANISM], cascading[REGIME], cascading[RECRUITED], strict=True))
            lines[-1] += f" Cascades, all mechanisms: {named}."
        order = {name: i for i, name in enumerate(data.manifest.get("regimes", {}))}
        for _, row in mine.sort_values([REGIME, RECRUITED], key=lambda c: c.map(order) if c.name == REGIME
                                       else c).iterrows():
            lines.append(f"- {row[REGIME]}, {row[RECRUITED]} removed: difference {row['difference']:+.3f} "
                         f"[{row['lower']:+.3f}, {row['upper']:+.3f}]: {row['verdict']}")
        controls = diffs[(diffs[RECRUITED] == 0) & (diffs["verdict"] == "fails without removal")]
        if len(controls):
            named = ", ".join(f"{m} under {r}" for m, r in zip(controls[MECHANISM], controls[REGIME], strict=True))
            lines.append(f"Without any removal these fail more than under the broadcast (the information itself "
                         f"is the cause): {named}.")
        return "\n\n".join(lines[:3]) + "\n\n" + "\n".join(lines[3:])

    def _plot(self, cells: pd.DataFrame, where: pd.DataFrame, data: ResultSet, context: Context) -> Figure:
        order = where[REGIME].tolist()
        removals = sorted(cells[RECRUITED].unique())
        fig = matplotlib.figure.Figure(figsize=(3.8 * len(removals) + 2.4, 3.9), layout="constrained")
        axes = fig.subplots(1, len(removals), squeeze=False, sharey=True)
        x = np.arange(len(order))
        for ax, k in zip(axes[0], removals, strict=True):
            for offset, mech in zip(np.linspace(-0.2, 0.2, max(1, len(data.mechanisms))), data.mechanisms,
                                    strict=True):
                part = cells[(cells[MECHANISM] == mech) & (cells[RECRUITED] == k)].set_index(REGIME).reindex(order)
                err = np.maximum(0.0, [part["p_fail"] - part["lower"], part["upper"] - part["p_fail"]])
                ax.errorbar(x + offset, part["p_fail"], yerr=err, fmt="o", ms=4, capsize=2,
                            color=context.palette.get(mech), label=mech)
            ax.set_xticks(x, order, rotation=35, ha="right", fontsize=8)
            ax.set(title=f"{k} robots removed", ylim=(-0.03, 1.03))
        axes[0, 0].set_ylabel("P(colony fails)")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside right center", frameon=False, fontsize=8)
        return Figure("information_failure", fig, f"P(fail) per information regime with {context.level:.0%} "
                      "Wilson intervals.")


def _rounded(diffs: pd.DataFrame) -> pd.DataFrame:
    return diffs.round({"difference": 3, "lower": 3, "upper": 3, "detectable (80% power)": 3})


def _pivot(cells: pd.DataFrame) -> pd.DataFrame:
    text = cells.assign(cell=[f"{p:.2f} [{lo:.2f}, {hi:.2f}]" for p, lo, hi in
                              zip(cells["p_fail"], cells["lower"], cells["upper"], strict=True)])
    return text.pivot_table(index=[MECHANISM, REGIME], columns=RECRUITED, values="cell",
                            aggfunc="first").reset_index().rename(columns=str)


def _answer(words: tuple[str, str, str], unit: str, found: Mapping[str, Any]) -> str:
    """One clause: the mildest setting at which some removal is not a hold, and the first that cascades."""
    one, many, towards = words
    held = found["tolerated"]
    text = (f"every removal holds at {many} {towards} {held:g} {unit}" if held is not None
            else f"at no {one} run does every removal hold (the mildest is already undecided or worse)")
    broken = found["broken"]
    return text + (f", and cascades first at {broken:g} {unit}" if broken is not None
                   else f", and no {one} run cascades")


def _range(values: pd.Series) -> str:
    finite = values.dropna()
    return "n/a" if finite.empty else f"{finite.min():.2f} to {finite.max():.2f}"
