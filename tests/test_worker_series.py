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


def test_a_workers_later_chunks_of_an_experiment_run_the_same_scenario_objects_with_the_same_rows():
    import pickle

    from colony_abm.batch import load_experiment, worker

    spec = {"scenario": "paper", "seed": 3, "replicates": 4, "set": SHORT,
            "factors": {"mechanism": ["negative_feedback", "positive_feedback"]}}
    exp = load_experiment(spec)
    runs = list(exp.runs(set()))

    def sent(part):  # a chunk as a worker receives it: pickled by the parent
        return pickle.loads(pickle.dumps(worker.Chunk(exp.base, exp.output, part, exp.plan)))

    worker._BUILT.clear()
    first = worker.run_chunk(sent(runs[:5]))
    built = dict(worker._built(sent([])))
    again = worker.run_chunk(sent(runs[3:]))
    assert len(worker._BUILT) == 1 and len(built) == 2  # one experiment, its two design points
    assert all(a is b for a, b in zip(built.values(), worker._built(sent([])).values(), strict=True))
    fresh = [run(worker._scenario(sent([]), r, {}), seed=r.seed).summary for r in runs]
    rows = {row["run"]: row for row in first.rows + again.rows}
    for r, summary in zip(runs, fresh, strict=True):
        for name, value in worker.flat(summary).items():  # equal, NaN where NaN
            got = rows[r.index][name]
            assert got == value or (got != got and value != value), name


def test_a_stage_scenario_pickled_anew_is_the_one_held():
    import pickle

    from colony_abm.batch import calibration
    from colony_abm.config import load

    scenario = load("paper", SHORT)
    one, two = (pickle.loads(pickle.dumps(scenario)) for _ in range(2))  # two pieces of one job, as received
    assert calibration.same_scenario(one) is one
    assert calibration.same_scenario(two) is one
    other = pickle.loads(pickle.dumps(load("paper", {**SHORT, "mechanism.params.kappa": 0.0})))
    assert calibration.same_scenario(other) is other
