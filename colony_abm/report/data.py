"""A batch result set as the analyses see it: tidy tables with named roles.

Whatever the experiment's factors were called, the analyses read three
roles from the summary table: ``mechanism`` (the allocation mechanism of a
run), ``recruited`` (robots the human took) and ``choice`` (which robots).
They come from the factors when the experiment varied them, else from the
base scenario (one value for every run). Two optional factors, ``regime`` (a
named set of parameter overrides) and ``tuning`` ("default" or "calibrated"),
split the comparison: analyses never pool across them, and ``slice`` labels
each run's (regime, tuning) ("all" when the experiment has neither).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.report.series import StoredSeries

MECHANISM, RECRUITED, CHOICE = "mechanism", "recruited", "choice"
REGIME, TUNING, SLICE = "regime", "tuning", "slice"
STRATA = (REGIME, TUNING)  # optional factors that split a comparison into separate ones
LEVEL = "mechanism_level"  # the mechanism factor's level as given (name, or JSON of name and params)


@dataclass
class ResultSet:
    """The tables of one batch experiment."""

    summary: pd.DataFrame
    timeseries: pd.DataFrame | StoredSeries | None = None  # a store's: read by columns, cell by cell
    errors: pd.DataFrame = field(default_factory=pd.DataFrame)
    manifest: dict[str, Any] = field(default_factory=dict)
    folder: Path | None = None

    def __post_init__(self) -> None:
        self.summary = with_roles(self.summary, self.manifest)

    @property
    def mechanisms(self) -> list[str]:
        """The mechanisms run, in a stable order (negative feedback first)."""
        names = sorted(self.summary[MECHANISM].astype(str).unique())
        return sorted(names, key=lambda n: (n != "negative_feedback", n))

    @property
    def has_timeseries(self) -> bool:
        return self.timeseries is not None and len(self.timeseries) > 0

    @property
    def series(self) -> pd.DataFrame | StoredSeries:
        """The time series rows (read them through :func:`colony_abm.report.series.by_group`); an analysis
        asks only once ``has_timeseries`` holds."""
        if self.timeseries is None:
            raise ValueError("this result set keeps no time series")
        return self.timeseries

    def varies(self, role: str) -> bool:
        """Whether the runs differ in ``role``."""
        return role in self.summary and self.summary[role].nunique() > 1


def with_roles(summary: pd.DataFrame, manifest: dict[str, Any]) -> pd.DataFrame:
    """The summary with the ``mechanism``, ``recruited`` and ``choice`` columns resolved."""
    df = summary.copy()
    base = manifest.get("base_scenario", {}) or {}
    if MECHANISM not in df or (df[MECHANISM].dtype == object and df[MECHANISM].map(type).eq(dict).any()):
        source = next((c for c in ("mechanism.name", MECHANISM) if c in df), None)
        if source is not None:
            df[LEVEL] = df[source].map(_level_text)
            df[MECHANISM] = df[source].map(_mechanism_name)
        else:
            df[MECHANISM] = (base.get("mechanism") or {}).get("name", "negative_feedback")
    if LEVEL not in df and MECHANISM in summary:
        df[LEVEL] = summary[MECHANISM].map(_level_text)
    df[MECHANISM] = df[MECHANISM].map(_mechanism_name).astype(str)
    for column in STRATA:
        if column in df:
            df[column] = df[column].astype(str)
    df[SLICE] = slice_labels(df)
    # The number the design asked for, not the number taken: a colony that failed
    # before its recruitment had nobody taken, yet belongs to its design cell.
    if "recruit.count" in df:
        df[RECRUITED] = df["recruit.count"]
    elif RECRUITED not in df:
        df[RECRUITED] = 0
    if CHOICE not in df:
        if "recruit.choice" in df:
            df[CHOICE] = df["recruit.choice"]
        else:
            events = (base.get("human") or {}).get("recruitments") or [{}]
            df[CHOICE] = events[0].get("choice", "random")
    df[RECRUITED] = df[RECRUITED].astype(np.int64)
    df[CHOICE] = df[CHOICE].astype(str)
    df["survived"] = df["survived"].astype(bool)
    return df


def distinct_runs(summary: pd.DataFrame) -> pd.DataFrame:
    """Each run once: with nobody removed the choices coincide, so rows of one (slice, mechanism level,
    count 0) that share their seed (common random numbers across choices) are one run, kept once; and
    rows of different tunings that are the same scenario on the same seed (:func:`run_identity`:
    negative feedback's calibrated runs are its viable ones) are one run, kept once."""
    if not {"seed", RECRUITED, LEVEL} <= set(summary):
        return summary
    zero = summary[RECRUITED] == 0
    twice = summary[zero].duplicated(subset=[SLICE, LEVEL, "seed"])
    summary = summary.drop(index=twice[twice].index)
    if TUNING in summary and "mechanism_params" in summary:
        summary = summary[~run_identity(summary).duplicated()]
    return summary


def run_identity(summary: pd.DataFrame) -> pd.Series:
    """Per row, what makes it the run it is whatever its tuning is called: regime, mechanism level and
    resolved parameters, count, choice, replicate and seed (equal identities are the same simulation)."""
    columns = [c for c in (REGIME, LEVEL, "mechanism_params", RECRUITED, CHOICE, "replicate", "seed")
               if c in summary]
    return _joined([summary[c].astype(str) for c in columns], "|", summary.index)


def once_per_runs(summary: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, str]]:
    """The rows of each slice whose runs are not an earlier slice's runs, and {dropped slice: kept slice}.

    Two slices holding the same runs (negative feedback under ``tuning`` viable and calibrated: the
    calibration's reference is the viable colony) are one comparison; it is shown once.
    """
    if summary.empty or SLICE not in summary:
        return summary, {}
    identity = run_identity(summary)
    seen: dict[frozenset[str], str] = {}
    same: dict[str, str] = {}
    main = ("tuning=default", "tuning=viable")  # of two slices with the same runs, these keep them
    for slice_ in sorted(summary[SLICE].unique(), key=lambda label: (not any(m in label for m in main), label)):
        runs = frozenset(identity[summary[SLICE] == slice_])
        if runs in seen:
            same[slice_] = seen[runs]
        else:
            seen[runs] = slice_
    return summary[~summary[SLICE].isin(list(same))], same


def repeated_cells(summary: pd.DataFrame) -> dict[tuple[str, str], str]:
    """{(slice, mechanism): the slice whose runs they are} for a mechanism's slice holding another slice's
    runs: a table shows them once (each slice's comparisons still use them as that slice's reference)."""
    out: dict[tuple[str, str], str] = {}
    for mechanism, part in summary.groupby(MECHANISM, sort=False):
        out.update({(slice_, str(mechanism)): kept for slice_, kept in once_per_runs(part)[1].items()})
    return out


def shown_once(table: pd.DataFrame, summary: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """``table``'s rows (columns slice and mechanism) without the cells of :func:`repeated_cells`, and a
    note for its caption naming them ("" when none)."""
    repeated = repeated_cells(summary)
    if not repeated or SLICE not in table or MECHANISM not in table:
        return table, ""
    drop = [(sl, m) in repeated for sl, m in zip(table[SLICE], table[MECHANISM], strict=True)]
    note = "; ".join(f"{m} in {sl} (the runs of {kept})" for (sl, m), kept in repeated.items())
    return table[~pd.Series(drop, index=table.index)], f" Shown once, not repeated: {note}."


def strata(summary: pd.DataFrame) -> list[str]:
    """The optional stratifying factors (``regime``, ``tuning``) the summary has."""
    return [c for c in STRATA if c in summary]


def slice_labels(summary: pd.DataFrame) -> pd.Series:
    """Per run, its (regime, tuning) as "regime=paper, tuning=default"; "all" without them."""
    present = strata(summary)
    if not present:
        return pd.Series("all", index=summary.index)
    return _joined([f"{c}=" + summary[c].astype(str) for c in present], ", ", summary.index)


def _joined(parts: list[pd.Series], sep: str, index: pd.Index) -> pd.Series:
    """Row by row, the texts of ``parts`` joined by ``sep`` (column-wise: no Python call per row)."""
    if not parts:
        return pd.Series("", index=index, dtype=str)
    out = parts[0]
    for part in parts[1:]:
        out = out + sep + part
    return out.rename(None)


def _level_text(value: Any) -> str:
    import json

    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


def _mechanism_name(value: Any) -> str:
    if isinstance(value, dict):
        return str(value.get("name", "?"))
    if isinstance(value, str) and value.startswith("{"):
        import json

        try:
            return str(json.loads(value).get("name", value))
        except ValueError:
            return value
    return str(value)


def load_results(folder: str | Path) -> ResultSet:
    """The result set of a batch output folder (its committed parts only; the time series left on disk)."""
    from colony_abm.batch.store import open_store

    store = open_store(folder)
    timeseries = StoredSeries(store.parts("timeseries"), store.flag)  # never read whole: by columns and cells
    return ResultSet(store.summary(), timeseries if len(timeseries) else None, store.errors(),
                     dict(store.manifest), Path(folder))
