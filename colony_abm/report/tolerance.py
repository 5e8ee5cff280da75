"""Removal tolerance: survival against the number of robots removed, per viable mechanism.

The rules (issue 24, items 2 and 5):

- **Cells.** One row per (regime, mechanism, choice, count) of the runs tuned
  for viability (``tuning = "viable"``, every run when the experiment has no
  tuning factor), for the mechanisms viable in their regime (the manifest's
  ``viability``; every mechanism when it has none). Survival is over *all*
  runs of the cell: a colony that failed before the removal counts as a
  failure, and ``pre_removal_failures`` says how many did. With nobody removed
  the choices coincide, so count 0 is one row, choice ``"none"``, each run
  counted once (runs sharing their seed under common random numbers are the
  same run). ``low`` and ``high``: the Wilson 95 % interval.
- **Tolerance** of a mechanism for one choice: the largest count whose
  survival lower bound is at least ``bound`` (0.8), among count 0 and that
  choice's counts; none (NaN) if no count has. **Effort**: robot-seconds of
  foraging of its intact confirmation runs (batch/viability.py).
- **Paired differences.** Runs sharing a seed (common random numbers across
  mechanisms and choices) are pairs. Survival of a mechanism minus negative
  feedback's, per choice and count, Newcombe's paired interval, McNemar's
  exact test, Holm's adjustment over the regime's family of comparisons; and
  foragers_first minus random per mechanism and count, the same way (a
  markedly lower survival when the foragers go is an n-driven cascade; the
  same survival whichever robots go, a threshold shift).

:func:`tolerance` gives the per-mechanism table for a report folder (its
``tolerance.csv`` and ``viability.csv``) or for a store folder.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.report.data import CHOICE, MECHANISM, RECRUITED, REGIME, TUNING, ResultSet
from colony_abm.stats.power import paired_failures
from colony_abm.stats.proportions import holm, mcnemar, wilson

VIABLE = "viable"
NONE = "none"
BOUND = 0.8
REFERENCE = "negative_feedback"
TOLERANCE_COLUMNS = ["regime", "mechanism", "choice", "count", "survived", "runs", "low", "high",
                     "pre_removal_failures"]
VIABILITY_COLUMNS = ["regime", "mechanism", "parameter", "value", "effort", "intact_survived", "intact_runs",
                     "intact_low", "intact_high", "viable"]
PER_MECHANISM_COLUMNS = ["regime", "mechanism", "choice", "tolerance", "effort"]


def viability_table(manifest: Mapping[str, Any]) -> pd.DataFrame:
    """``viability.csv``: one row per (regime, mechanism) of the manifest's viability tuning.

    ``parameter`` is the scenario key (``mechanism.params.lambda``); several tuned keys and their values
    are joined by ``;``.
    """
    rows = []
    for regime, mechanisms in (manifest.get("viability") or {}).items():
        for mechanism, record in mechanisms.items():
            params = record.get("params") or {record["parameter"]: record["value"]}
            rows.append({"regime": regime, "mechanism": mechanism,
                         "parameter": ";".join(f"mechanism.params.{k}" for k in params),
                         "value": ";".join(f"{float(v):.6g}" for v in params.values()),
                         "effort": float(record["effort"]), "intact_survived": int(record["intact_survived"]),
                         "intact_runs": int(record["intact_runs"]), "intact_low": float(record["intact_low"]),
                         "intact_high": float(record["intact_high"]), "viable": bool(record["viable"])})
    return pd.DataFrame(rows, columns=VIABILITY_COLUMNS)


def tuned_runs(data: ResultSet, tuning: str = VIABLE) -> pd.DataFrame:
    """The runs of one tuning, with a ``regime`` column ("none" without one).

    ``viable`` (the default): the viable mechanisms only. Another tuning (``calibrated``, the second lens):
    only in regimes where the reference is viable, and without the reference (its runs are its viable ones).
    """
    summary = data.summary
    if TUNING in summary and (summary[TUNING] == tuning).any():
        summary = summary[summary[TUNING] == tuning]
    elif tuning != VIABLE:
        return summary.iloc[0:0]
    summary = summary.assign(**{REGIME: summary[REGIME].astype(str) if REGIME in summary else NONE})
    verdicts = viability_table(data.manifest)
    if len(verdicts):
        keep = set(map(tuple, verdicts.loc[verdicts["viable"], ["regime", "mechanism"]].to_numpy()))
        if tuning == VIABLE:
            summary = summary[[(r, m) in keep for r, m in zip(summary[REGIME], summary[MECHANISM], strict=True)]]
        else:
            alive = {r for r, m in keep if m == REFERENCE}
            summary = summary[summary[REGIME].isin(alive) & (summary[MECHANISM] != REFERENCE)]
    return summary


def pre_removal(runs: pd.DataFrame, removal_time: float) -> pd.Series:
    """Runs that failed before the removal's time (with nobody removed too: the same window)."""
    failed = ~runs["survived"].astype(bool)
    return failed & (runs["failure_time"].astype(float) < removal_time)


def removal_time(data: ResultSet) -> float:
    """When the design removes robots: the base scenario's first recruitment (inf without one)."""
    events = ((data.manifest.get("base_scenario") or {}).get("human") or {}).get("recruitments") or []
    if events:
        return float(events[0].get("time", math.inf))
    if "recruitment0_time" in data.summary:
        return float(data.summary["recruitment0_time"].dropna().min())
    return math.inf


def with_choice(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs with count 0 as one choice, ``"none"``, each run once (shared seeds: one run)."""
    zero = runs[RECRUITED] == 0
    once = runs[zero].drop_duplicates(subset=[REGIME, MECHANISM, "replicate", "seed"])
    return pd.concat([once.assign(**{CHOICE: NONE}), runs[~zero]], ignore_index=True)


def cells(data: ResultSet, tuning: str = VIABLE) -> pd.DataFrame:
    """``tolerance.csv``: one row per (regime, mechanism, choice, count) of the viable mechanisms
    (``tuning``: another tuning's runs, as :func:`tuned_runs` selects them)."""
    runs = tuned_runs(data, tuning)
    if runs.empty:
        return pd.DataFrame(columns=TOLERANCE_COLUMNS)
    runs = with_choice(runs)
    runs = runs.assign(early=pre_removal(runs, removal_time(data)))
    grouped = runs.groupby([REGIME, MECHANISM, CHOICE, RECRUITED], sort=False).agg(
        survived=("survived", "sum"), runs=("survived", "size"), pre_removal_failures=("early", "sum"))
    out = grouped.reset_index().rename(columns={RECRUITED: "count"})
    bounds = [wilson(int(k), int(n)) for k, n in zip(out["survived"], out["runs"], strict=True)]
    out["low"], out["high"] = [b[0] for b in bounds], [b[1] for b in bounds]
    out = out.astype({"survived": int, "runs": int, "pre_removal_failures": int, "count": int})
    order = {m: i for i, m in enumerate(data.mechanisms)}  # negative feedback first, as everywhere
    out = out.sort_values([MECHANISM, "count", CHOICE],
                          key=lambda c: c.map(order) if c.name == MECHANISM else c, kind="stable")
    regimes = list(dict.fromkeys(data.summary[REGIME].astype(str))) if REGIME in data.summary else [NONE]
    out["_r"] = out[REGIME].map({r: i for i, r in enumerate(regimes)})
    return out.sort_values("_r", kind="stable")[TOLERANCE_COLUMNS].reset_index(drop=True)


def per_mechanism(table: pd.DataFrame, viability: pd.DataFrame, bound: float = BOUND) -> pd.DataFrame:
    """(regime, mechanism, choice, tolerance, effort) from ``tolerance.csv``'s and ``viability.csv``'s rows.

    The tolerance for a choice: the largest count, among count 0 and the choice's counts, whose
    survival lower bound is at least ``bound``; NaN if none is.
    """
    effort = {(r, m): e for r, m, e in viability[["regime", "mechanism", "effort"]].itertuples(index=False)}
    rows = []
    for (regime, mechanism), part in table.groupby(["regime", "mechanism"], sort=False):
        choices = [c for c in dict.fromkeys(part["choice"]) if c != NONE] or [NONE]
        for choice in choices:
            mine = part[part["choice"].isin([choice, NONE])]
            ok = mine.loc[mine["low"] >= bound, "count"]
            rows.append({"regime": regime, "mechanism": mechanism, "choice": choice,
                         "tolerance": float(ok.max()) if len(ok) else math.nan,
                         "effort": effort.get((regime, mechanism), math.nan)})
    return pd.DataFrame(rows, columns=PER_MECHANISM_COLUMNS)


def tolerance(source: str | Path, bound: float = BOUND) -> pd.DataFrame:
    """The per-mechanism tolerance of a report folder (``tolerance.csv``, ``viability.csv``) or a store folder.

    Columns: regime, mechanism, choice, tolerance (robots removed; NaN if even none removed falls
    short of ``bound``), effort (robot-seconds of foraging, intact). Only viable mechanisms appear.
    """
    folder = Path(source)
    if (folder / "tolerance.csv").is_file():
        table = pd.read_csv(folder / "tolerance.csv", dtype={"regime": str})
        viability = pd.read_csv(folder / "viability.csv", dtype={"regime": str}) \
            if (folder / "viability.csv").is_file() else pd.DataFrame(columns=VIABILITY_COLUMNS)
        return per_mechanism(table, viability, bound)
    from colony_abm.report.data import load_results

    data = load_results(folder)
    return per_mechanism(cells(data), viability_table(data.manifest), bound)


def _pairs(runs: pd.DataFrame, left: pd.Series, right: pd.Series, on: list[str]) -> pd.DataFrame:
    """Survival of the ``left`` and ``right`` runs joined on ``on`` where their seeds agree."""
    a = runs[left].set_index(on)[["survived", "seed"]].add_suffix("_a")
    b = runs[right].set_index(on)[["survived", "seed"]].add_suffix("_b")
    joined = a.join(b, how="inner")
    return joined[joined["seed_a"] == joined["seed_b"]]


def _difference(joined: pd.DataFrame) -> dict[str, float]:
    a, b = joined["survived_a"].to_numpy(bool), joined["survived_b"].to_numpy(bool)
    d, lo, hi, smallest = paired_failures(a, b)
    return {"difference": d, "low": lo, "high": hi, "pairs": len(joined),
            "p": mcnemar(int(np.sum(a & ~b)), int(np.sum(~a & b))), "detectable": smallest}


def differences(data: ResultSet) -> pd.DataFrame:
    """Paired survival differences, per regime: each mechanism minus negative feedback (per choice and
    count), and foragers_first minus random (per mechanism and count); ``p (Holm)`` over the regime's family.

    Against negative feedback only where it is viable in the regime.
    """
    runs = with_choice(tuned_runs(data))
    rows = []
    for regime, part in runs.groupby(REGIME, sort=False):
        family = []
        mechanisms = list(dict.fromkeys(part[MECHANISM]))
        for (choice, count), cell in part.groupby([CHOICE, RECRUITED], sort=False):
            if REFERENCE not in mechanisms:
                break
            for mechanism in (m for m in mechanisms if m != REFERENCE):
                joined = _pairs(cell, cell[MECHANISM] == mechanism, cell[MECHANISM] == REFERENCE, ["replicate"])
                if len(joined):
                    family.append({"regime": regime, "comparison": f"{mechanism} - {REFERENCE}",
                                   "mechanism": mechanism, "choice": choice, "count": int(count),
                                   **_difference(joined)})
        for (mechanism, count), cell in part[part[RECRUITED] > 0].groupby([MECHANISM, RECRUITED], sort=False):
            joined = _pairs(cell, cell[CHOICE] == "foragers_first", cell[CHOICE] == "random", ["replicate"])
            if len(joined):
                family.append({"regime": regime, "comparison": "foragers_first - random", "mechanism": mechanism,
                               "choice": "both", "count": int(count), **_difference(joined)})
        for row, adjusted in zip(family, holm([r["p"] for r in family]), strict=True):
            rows.append({**row, "p (Holm)": adjusted})
    return pd.DataFrame(rows)
