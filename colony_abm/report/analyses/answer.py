"""The answer first: which mechanisms are viable, which tolerates most removals at what effort, any cascade.

Reads the runs tuned for viability (:mod:`colony_abm.report.tolerance`) and the
manifest's viability records. Three sections: *The answer* (at most 200 words,
one figure: survival against the number removed, a panel per regime and choice,
a line per viable mechanism with its Wilson band; one table: per mechanism its
viability, tuned value, intact confirmation survival, tolerance and effort;
it also writes ``viability.csv`` and ``tolerance.csv``), *Claims* (one compact
table, rules below it) and, as an appendix, the paired differences.

Claim rules (per regime; a mechanism that is not viable gets none):

- **Tolerates N/2** (a viable mechanism, each choice): supported if the
  survival lower bound at the count N/2 is >= ``bound`` (0.8); not supported
  if the upper bound is below it; else inconclusive, with the smallest drop
  detectable with 80 % power.
- **Survives less than negative feedback** (where negative feedback is
  viable): supported if at some count and choice the paired difference is < 0
  with Holm-adjusted McNemar p < 0.05; not supported by the *equivalence
  rule* (margin ``margin``, 0.1) if every paired interval lies above -margin;
  else inconclusive.
- **Cascade** (n-driven: survival lower when the foragers are removed first
  than at random): supported if at some count foragers_first minus random is
  < 0 with Holm p < 0.05; not supported by the equivalence rule if every
  interval lies above -margin (a failure then is a threshold shift, not a
  cascade); else inconclusive.

A claim with no data is "not tested". Verdicts are written as in every section
that prints claims (:mod:`colony_abm.report.verdicts`): power only beside an
undecided one.
"""

from __future__ import annotations

import math
from typing import ClassVar

import matplotlib.figure
import pandas as pd
from matplotlib.artist import Artist

from colony_abm.report import tolerance as tol
from colony_abm.report.base import Context, Figure, Section
from colony_abm.report.data import ResultSet
from colony_abm.report.verdicts import (
    INCONCLUSIVE,
    NOT_SUPPORTED,
    NOT_TESTED,
    SUPPORTED,
    decide,
    equivalence_rule,
    undecided_note,
)

WORDS = 200
CHOICES = ("random", "foragers_first")


class Answer:
    """The answer section, the claims, and the paired differences (appendix)."""

    name: ClassVar[str] = "answer"
    title: ClassVar[str] = "The answer"

    def applies(self, data: ResultSet) -> bool:
        return bool(data.manifest.get("viability"))

    def declined(self, data: ResultSet) -> str:
        return "Not run: the experiment has no viability tuning (a factor `tuning` with the level `viable`)."

    def run(self, data: ResultSet, context: Context) -> list[Section]:
        bound = float(context.option(self.name, "bound", tol.BOUND))
        margin = float(context.option(self.name, "margin", 0.1))
        viability = tol.viability_table(data.manifest)
        cells = tol.cells(data)
        per = tol.per_mechanism(cells, viability, bound)
        diffs = tol.differences(data)
        robots = int((data.manifest.get("base_scenario") or {}).get("robots", {}).get("count", 12))
        claims = claim_table(viability, cells, diffs, robots, bound, margin)
        main = Section(self.title, answer_text(viability, per, cells, claims, robots),
                       tables=[("Per regime and mechanism: viability and removal tolerance "
                                f"(largest count removed whose survival lower bound >= {bound:g})",
                                summary_table(viability, per, same_runs(data.manifest)))],
                       figures=[survival_figure(cells, context.palette, tol.removal_time(data))],
                       files={"viability": viability, "tolerance": cells},
                       results={"per_mechanism": per, "claims": claims})
        rules = (f"Rules: *tolerates N/2*: supported if the Wilson lower bound at {robots // 2} removed is >= "
                 f"{bound:g}, not supported if its upper bound is below; *survives less than negative "
                 "feedback* and *cascade* (foragers_first minus random): supported if some paired difference is "
                 "< 0 with Holm-adjusted McNemar p < 0.05; not supported by the **equivalence rule** (margin "
                 f"{margin:g}) if every paired 95 % interval lies above -{margin:g}; otherwise inconclusive, with "
                 "the smallest drop detectable with 80 % power. Not viable: no claim. No data: not tested.")
        claims_section = Section("Claims", rules, tables=[("Claims, per regime", claims)])
        appendix = Section("Paired survival differences", "Runs paired by their shared seed (common random "
                           "numbers across mechanisms and choices); Newcombe's paired interval; McNemar's exact "
                           "test, Holm over each regime's family.",
                           tables=[("Paired differences", diffs)] if len(diffs) else [], appendix=True)
        lens = second_lens(data, bound)
        return [main, claims_section, *([lens] if lens is not None else []), appendix]


def second_lens(data: ResultSet, bound: float) -> Section | None:
    """The effort-matched comparison (tuning ``calibrated``), where the reference is viable; None without it."""
    cells = tol.cells(data, "calibrated")
    if cells.empty:
        return None
    per = tol.per_mechanism(cells, pd.DataFrame(columns=tol.VIABILITY_COLUMNS), bound)
    records = data.manifest.get("calibration") or {}
    rows = []
    for (regime, mechanism), part in per.groupby(["regime", "mechanism"], sort=False):
        record = (records.get(regime) or {}).get(mechanism, {})
        intact = cells[(cells["regime"] == regime) & (cells["mechanism"] == mechanism) & (cells["count"] == 0)]
        row = {"regime": regime, "mechanism": mechanism,
               "calibrated": f"{record.get('parameter', '?')} = {record.get('value', math.nan):.4g}",
               "active robots (target)": f"{record.get('achieved', math.nan):.2f} "
                                         f"({record.get('baseline', math.nan):.2f})",
               "intact survival": "; ".join(_interval(int(r.survived), int(r.runs), r.low, r.high)
                                            for r in intact.itertuples(index=False))}
        for choice in CHOICES:
            value = part.loc[part["choice"] == choice, "tolerance"]
            row[f"tolerance ({choice})"] = _tol(float(value.iloc[0])) if len(value) else "-"
        rows.append(row)
    text = ("A second lens, not the answer: each mechanism calibrated (one parameter) to keep the time-mean "
            "active robots of the *viable* negative feedback of its regime with nobody removed, within 5 % on "
            "common seeds (batch/calibration.py), shown only where negative feedback is viable; these "
            "colonies need not be viable themselves (their intact survival is shown). The reference's own "
            "runs are the main table's.")
    return Section("Second lens: at negative feedback's effort", text,
                   tables=[("Effort-matched tolerance (tuning calibrated)", pd.DataFrame(rows))])


def _interval(k: int, n: int, low: float, high: float) -> str:
    return f"{k}/{n} [{low:.2f}, {high:.2f}]"


def _tol(value: float) -> str:
    return "none" if math.isnan(value) else str(int(value))


def same_runs(manifest: dict) -> dict[tuple[str, str], str]:
    """(regime, mechanism) -> the earlier regime whose confirmation runs it shares (the same scenario on
    the same seeds, run once: the same tuned value, survivals and effort)."""
    import json

    seen: dict[tuple[str, str], str] = {}
    out = {}
    for regime, mechanisms in (manifest.get("viability") or {}).items():
        for mechanism, record in mechanisms.items():
            key = (mechanism, json.dumps([record.get("params"), record.get("intact_survived"),
                                          record.get("intact_runs"), record.get("effort")], sort_keys=True))
            if key in seen:
                out[(regime, mechanism)] = seen[key]
            else:
                seen[key] = regime
    return out


def summary_table(viability: pd.DataFrame, per: pd.DataFrame,
                  shared: dict[tuple[str, str], str] | None = None) -> pd.DataFrame:
    """One row per (regime, mechanism): viable, tuned value, intact survival, tolerance per choice, effort.

    A row whose tuning shares another regime's runs says so (its intact survival is not new evidence).
    """
    rows = []
    shared = shared or {}
    for v in viability.itertuples(index=False):
        mine = per[(per["regime"] == v.regime) & (per["mechanism"] == v.mechanism)]
        by_choice = dict(zip(mine["choice"], mine["tolerance"], strict=True))
        row = {"regime": v.regime, "mechanism": v.mechanism, "viable": "viable" if v.viable else "not viable here",
               "tuned": f"{v.parameter.removeprefix('mechanism.params.')} = {v.value}",
               "intact survival (confirmation)": _interval(v.intact_survived, v.intact_runs, v.intact_low,
                                                           v.intact_high)
               + (f" (the runs of {shared[(v.regime, v.mechanism)]})" if (v.regime, v.mechanism) in shared else ""),
               "effort (robot-s)": f"{v.effort:,.0f}"}
        for choice in CHOICES:
            row[f"tolerance ({choice})"] = _tol(by_choice[choice]) if v.viable and choice in by_choice else "-"
        rows.append(row)
    return pd.DataFrame(rows)


def _verdict(diffs: pd.DataFrame, margin: float) -> tuple[str, str]:
    if diffs.empty:
        return NOT_TESTED, "no paired runs"
    worst = diffs.loc[diffs["difference"].idxmin()]
    where = f"{worst['difference']:+.2f} [{worst['low']:.2f}, {worst['high']:.2f}] at {int(worst['count'])}"
    decided = diffs[(diffs["difference"] < 0) & (diffs["p (Holm)"] < 0.05)]
    result = decide(bool(len(decided)), bool((diffs["low"] > -margin).all()))
    if result == SUPPORTED:
        first = decided.loc[decided["difference"].idxmin()]
        return result, (f"{first['difference']:+.2f} [{first['low']:.2f}, {first['high']:.2f}] at "
                        f"{int(first['count'])} removed")
    if result == NOT_SUPPORTED:
        return result, f"{equivalence_rule(margin)}: every interval above -{margin:g} (worst {where})"
    return result, f"worst {where}" + undecided_note(result, float(diffs["detectable"].max()), sign="-")


def claim_table(viability: pd.DataFrame, cells: pd.DataFrame, diffs: pd.DataFrame, robots: int,
                bound: float, margin: float) -> pd.DataFrame:
    """The compact claims table: per regime and viable mechanism, its three claims."""
    from colony_abm.stats.power import detectable, one_proportion_power

    rows = []
    half = robots // 2
    for v in viability[viability["viable"]].itertuples(index=False):
        mine = cells[(cells["regime"] == v.regime) & (cells["mechanism"] == v.mechanism) & (cells["count"] == half)]
        for c in mine.itertuples(index=False):
            verdict = decide(c.low >= bound, c.high < bound)
            rise = detectable(lambda e, n=c.runs: one_proportion_power(bound, e, n), upper=1.0 - bound) \
                if verdict == INCONCLUSIVE else math.nan
            evidence = _interval(c.survived, c.runs, c.low, c.high) + undecided_note(verdict, rise, sign="+")
            rows.append({"regime": v.regime, "mechanism": v.mechanism, "verdict": verdict, "evidence": evidence,
                         "claim": f"tolerates {half} removed ({c.choice})"})
        if mine.empty:
            rows.append({"regime": v.regime, "mechanism": v.mechanism, "claim": f"tolerates {half} removed",
                         "verdict": NOT_TESTED, "evidence": "no runs at that count"})
        for label, comparison in (("survives less than negative feedback", f"{v.mechanism} - {tol.REFERENCE}"),
                                  ("cascade: foragers first worse than random", "foragers_first - random")):
            if label.startswith("survives") and v.mechanism == tol.REFERENCE:
                continue
            part = diffs[(diffs["regime"] == v.regime) & (diffs["comparison"] == comparison)
                         & (diffs["mechanism"] == v.mechanism)] if len(diffs) else diffs
            verdict, evidence = _verdict(part, margin)
            reference = viability[(viability["regime"] == v.regime) & (viability["mechanism"] == tol.REFERENCE)]
            if label.startswith("survives") and part.empty and not reference["viable"].any():
                evidence = "no reference: negative feedback is not viable here"
            rows.append({"regime": v.regime, "mechanism": v.mechanism, "claim": label, "verdict": verdict,
                         "evidence": evidence})
    return pd.DataFrame(rows, columns=["regime", "mechanism", "claim", "verdict", "evidence"])


def answer_text(viability: pd.DataFrame, per: pd.DataFrame, cells: pd.DataFrame, claims: pd.DataFrame,
                robots: int) -> str:
    """At most :data:`WORDS` words: per regime, the viable mechanisms, the most tolerant and any cascade.

    Tolerance here is the worse of the two choices; effort in thousands of robot-seconds, intact.
    """
    out = ["Tolerance: robots removed (of the choices, the worse) whose survival lower bound is >= 0.8; "
           "effort: intact robot-seconds of foraging.", ""]
    for regime, part in viability.groupby("regime", sort=False):
        viable = part[part["viable"]]
        lost = ", ".join(part.loc[~part["viable"], "mechanism"]) or "none"
        if viable.empty:
            out.append(f"- **{regime}**: no mechanism is viable (intact survival lower bound below the bar).")
            continue
        mine = per[per["regime"] == regime].groupby("mechanism", sort=False).agg(
            worst=("tolerance", lambda t: t.fillna(-1).min()), effort=("effort", "first")).reset_index()
        best = mine.sort_values(["worst", "effort"], ascending=[False, True]).iloc[0]
        top = cells[(cells["regime"] == regime) & (cells["mechanism"] == best["mechanism"])]
        at = top[top["count"] == top["count"].max()].sort_values("low").iloc[0]
        cascades = claims[(claims["regime"] == regime) & claims["claim"].str.startswith("cascade")
                          & (claims["verdict"] == SUPPORTED)]
        cascade = ("cascade (foragers first worse): " + "; ".join(
            f"{r.mechanism} {r.evidence}" for r in cascades.itertuples(index=False))) if len(cascades) \
            else "no failure is shown to be a cascade"
        def shown(t: float) -> str:
            return "none" if t < 0 else str(int(t))

        others = ", ".join(f"{r.mechanism} {shown(r.worst)} ({r.effort / 1000:.1f}k)"
                           for r in mine.itertuples(index=False) if r.mechanism != best["mechanism"])
        out.append(f"- **{regime}** (viable {len(viable)} of {len(part)}; not viable here: {lost}): most tolerant "
                   f"**{best['mechanism']}**, {shown(best['worst'])} of {robots} removed whichever go (at "
                   f"{int(at['count'])}, {at['choice']}: {at['survived']}/{at['runs']} [{at['low']:.2f}, "
                   f"{at['high']:.2f}]), {best['effort'] / 1000:.1f}k robot-s; others: {others or 'none'}. "
                   f"{cascade[0].upper() + cascade[1:]}.")
    return "\n".join(out)


def survival_figure(cells: pd.DataFrame, palette: dict, removal: float = math.inf) -> Figure:
    """Survival against the number removed: a panel per (choice, regime), a line per mechanism, Wilson bands."""
    regimes = list(dict.fromkeys(cells["regime"])) or ["none"]
    fig = matplotlib.figure.Figure(figsize=(3.6 * len(regimes) + 2.2, 6.0), layout="constrained")
    axes = fig.subplots(len(CHOICES), len(regimes), sharex=True, sharey=True, squeeze=False)
    handles: dict[str, Artist] = {}
    for i, choice in enumerate(CHOICES):
        for j, regime in enumerate(regimes):
            ax = axes[i][j]
            part = cells[(cells["regime"] == regime) & cells["choice"].isin([choice, tol.NONE])]
            for mechanism, line in part.groupby("mechanism", sort=False):
                line = line.sort_values("count")
                colour = palette.get(mechanism)
                y = line["survived"] / line["runs"]
                (handle,) = ax.plot(line["count"], y, marker="o", color=colour, label=mechanism)
                ax.fill_between(line["count"], line["low"], line["high"], color=colour, alpha=0.15, linewidth=0)
                handles.setdefault(mechanism, handle)
            ax.set_ylim(-0.02, 1.02)
            ax.set_xticks(sorted(int(c) for c in cells["count"].unique()))
            ax.set_title(f"{regime}, {choice.replace('_', ' ')}", fontsize=10)
            if i == len(CHOICES) - 1:
                ax.set_xlabel(f"robots removed at {removal:g} s" if math.isfinite(removal) else "robots removed")
            if j == 0:
                ax.set_ylabel("survival (all runs)")
    fig.legend(list(handles.values()), list(handles), loc="outside right center", frameon=False)
    return Figure("survival_vs_removed", fig, "Survival against the number of robots removed (all runs of a "
                  "cell, pre-removal failures included), per regime (columns) and choice (rows), viable "
                  "mechanisms only; shaded: Wilson 95 % intervals.")
