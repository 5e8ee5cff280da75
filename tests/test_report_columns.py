"""The report reads the store by columns and cell by cell: the same report as from the whole tables.

A store's time series are never read whole (:mod:`colony_abm.report.series`): the energy
analysis streams each cell's rows out of the Parquet parts, ``t`` and ``system_energy`` only.
The specification: every number is the one the whole-table reading gives, bit for bit, with
cells whose runs are spread over several parts (parts of 5 runs) and count-0 cells whose two
choices share seeds (each run once).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from colony_abm.batch import execute
from colony_abm.batch.store import open_store
from colony_abm.report import build_report, load_results
from colony_abm.report.analyses.energy import aligned, cell_curves, cell_groups, curve
from colony_abm.report.data import RECRUITED, SLICE, ResultSet
from colony_abm.report.series import StoredSeries, by_group

SPEC = {
    "name": "columns", "scenario": "paper", "seed": 5, "replicates": 3,
    "set": {"time.horizon": 400.0, "time.steps": 401, "recruit.time": 150.0, "energy.initial": 20.0},
    "factors": {"mechanism": ["negative_feedback", "positive_feedback"], "recruit.count": [0, 9],
                "recruit.choice": ["random", "foragers_first"], "regime": ["paper", "unreachable"]},
    "regimes": {"paper": {}, "unreachable": {"mechanism.params.kappa": 0.0}},
    "common_random_numbers": ["mechanism", "recruit.choice", "regime"],
    "output": {"timeseries": "decimated", "every": 7},
}
RECIPE = """title = "columns"
analyses = ["provenance", "survival", "failure", "energy", "effort", "replay"]
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("columns") / "store"
    execute(SPEC, folder, executor="serial", show_progress=False, part_size=5)
    return folder


def whole(folder: Path) -> ResultSet:
    """The result set as it was read before: every table whole, in memory (keys, no run numbers)."""
    store = open_store(folder)
    return ResultSet(store.summary(), store.timeseries().drop(columns=["run"]), store.errors(),
                     dict(store.manifest), folder)


def test_the_store_spreads_cells_over_parts_and_some_colonies_fail(store):
    data = load_results(store)
    assert isinstance(data.series, StoredSeries) and len(data.series.paths) >= 4
    assert len(data.series) == len(open_store(store).timeseries())
    assert 0 < (~data.summary["survived"]).sum() < len(data.summary)


def aligned_by_pivot(ts: pd.DataFrame, summary: pd.DataFrame, column: str = "system_energy") -> pd.DataFrame:
    """The energy analysis's alignment as it was written first (a pivot table): the reference."""
    failed = summary.loc[~summary["survived"].astype(bool), ["key", "failure_time"]]
    last = ts.groupby("key")["t"].transform("max")
    final_of_failed = ts["key"].isin(failed["key"]) & (ts["t"] == last)
    kept = ts[~final_of_failed]
    grid = np.unique(kept["t"].to_numpy())
    keys = pd.unique(ts["key"])
    wide = kept.pivot_table(index="t", columns="key", values=column, aggfunc="first")
    wide = wide.reindex(index=grid, columns=keys)
    t_fail = failed.set_index("key")["failure_time"].reindex(keys).fillna(np.inf).to_numpy(dtype=np.float64)
    values = wide.ffill().to_numpy(dtype=np.float64, copy=True)
    values[grid[:, None] >= t_fail[None, :]] = 0.0
    return pd.DataFrame(values, index=grid, columns=keys)


def test_each_cell_streamed_equals_its_rows_cut_from_the_whole_table(store):
    data, old = load_results(store), whole(store)
    s = data.summary
    groups = cell_groups(s, sorted(s[SLICE].unique()), sorted(s[RECRUITED].unique()), data.mechanisms)
    streamed = cell_curves(data.series, groups)
    ts = old.series
    assert set(streamed) == set(groups)
    for label, runs in groups.items():
        part = ts[ts["key"].isin(runs["key"])]
        runs_kept, c = streamed[label]
        assert runs_kept == part["key"].nunique() == len(runs)
        pd.testing.assert_frame_equal(c, curve(aligned_by_pivot(part, runs)), check_exact=True)


def test_the_alignment_equals_the_pivot_tables_with_gaps_and_nan():
    # runs of different grids, a missing time, a NaN value, a failed run's off-grid last row
    ts = pd.DataFrame({"key": ["b", "b", "b", "a", "a", "c", "c", "c"],
                       "t": [0.0, 30.0, 60.0, 0.0, 60.0, 0.0, 30.0, 41.5],
                       "system_energy": [5.0, np.nan, 7.0, 1.0, 2.0, 3.0, 4.0, 0.0]})
    summary = pd.DataFrame({"key": ["a", "b", "c"], "survived": [True, True, False],
                            "failure_time": [np.nan, np.nan, 41.5]})
    pd.testing.assert_frame_equal(aligned(ts, summary), aligned_by_pivot(ts, summary), check_exact=True)
    assert aligned(ts, summary).loc[30.0].tolist() == [5.0, 1.0, 4.0]  # NaN and gap filled forward


def test_a_group_comes_out_sorted_by_run_and_time_whatever_the_parts_order(store):
    data = load_results(store)
    assert isinstance(data.series, StoredSeries)
    backwards = StoredSeries(list(reversed(data.series.paths)))
    runs = data.summary.iloc[[0, 1, 2, 20, 21, 40]]
    (_, forward), = by_group(data.series, {"g": runs}, ["t", "n_active"])
    (_, reverse), = by_group(backwards, {"g": runs}, ["t", "n_active"])
    pd.testing.assert_frame_equal(forward, reverse)
    expected = open_store(store).timeseries().query("run in @runs.run")[["run", "t", "n_active"]]
    pd.testing.assert_frame_equal(forward, expected.reset_index(drop=True))


def test_a_run_in_two_groups_is_refused(store):
    data = load_results(store)
    with pytest.raises(ValueError, match="two groups"):
        list(by_group(data.series, {"a": data.summary.iloc[:2], "b": data.summary.iloc[1:3]}, ["t"]))


def test_the_report_by_columns_equals_the_report_from_whole_tables(store, tmp_path):
    recipe = tmp_path / "recipe.toml"
    recipe.write_text(RECIPE)
    new = build_report(load_results(store), tmp_path / "new", recipe).parent
    old = build_report(whole(store), tmp_path / "old", recipe).parent
    assert (new / "report.md").read_text() == (old / "report.md").read_text()
    assert "System energy over time" in (new / "report.md").read_text()
    csvs = sorted(p.name for p in old.glob("*.csv"))
    assert csvs == sorted(p.name for p in new.glob("*.csv"))
    for name in csvs:
        assert (new / name).read_bytes() == (old / name).read_bytes()
