"""A worker's kept timeseries taken from the recorder's columns: the rows, values and types of the runs' frames."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from colony_abm.batch.experiment import Output, Run
from colony_abm.batch.worker import Cut, joined_timeseries, kept_series
from colony_abm.runs.simulation import run

SHORT = {"time.horizon": 60.0, "time.steps": 61}
CASES = [("paper", {}), ("paper", {"information.model": "local"}), ("paper", {"information.model": "local"}),
         ("paper_two_tasks", {}), ("paper", {"energy.initial": 2.0}), ("paper", {})]  # one fails early


@pytest.mark.parametrize("output", [Output(timeseries="all"), Output(timeseries="decimated", every=7),
                                    Output(timeseries="decimated", every=60)])
def test_the_cut_series_join_into_the_frames_that_the_runs_tables_join_into(output):
    results = [(Run(k, f"key-{k}", {}, 0, k), run(name, seed=k, overrides=SHORT | over))
               for k, (name, over) in enumerate(CASES)]
    layouts: dict = {}
    cut = [(item, kept_series(result, output, layouts)) for item, result in results]
    framed = [(item, result.timeseries) for item, result in results]
    kinds = [type(ts) for _, ts in cut]
    assert kinds.count(pd.DataFrame) == 1 and kinds.count(Cut) == 5  # two tasks' columns are not the recorder's
    joined, expected = joined_timeseries(cut, output), joined_timeseries(framed, output)
    assert len(joined) == len(expected) == 4  # consecutive runs of the same columns joined
    for got, want in zip(joined, expected, strict=True):
        pd.testing.assert_frame_equal(got, want, check_exact=True)


def test_a_cut_holds_the_frames_kept_rows_column_by_column_with_its_types():
    output = Output(timeseries="decimated", every=7)
    results = [run("paper", seed=k, overrides=SHORT) for k in range(3)]
    layouts: dict = {}
    for result in results:  # the first's frame gives the types, the others' are never built
        cut = kept_series(result, output, layouts)
        assert isinstance(cut, Cut)
        frame = result.timeseries.iloc[[*range(0, 61, 7), 60]]  # every 7th row and the last
        assert list(cut.columns) == list(frame.columns)
        for name, values in cut.columns.items():
            assert values.dtype == frame[name].dtype
            np.testing.assert_array_equal(values, frame[name].to_numpy())  # NaN where the frame's is
