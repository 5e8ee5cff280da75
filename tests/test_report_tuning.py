"""The tuning section: the best trial with its intervals, the confirmation, the trade-off curve."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import synthetic_tune

from colony_abm.report import load_results
from colony_abm.report.analyses.tuning import TuningResult, interval, pareto
from colony_abm.report.base import Context
from colony_abm.tune import best, tune


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tune")
    path = folder / "synthetic.toml"
    path.write_text("confirm = 40\n" + synthetic_tune.TEXT.format(budget=600))
    trials = tune(path, folder / "out", synthetic_tune.evaluate)
    return folder / "out", trials


def test_the_section_names_the_best_trial_and_the_confirmation(store):
    folder, trials = store
    data = load_results(folder)
    analysis = TuningResult()
    assert analysis.applies(data)
    section = analysis.run(data, Context())
    found = best(trials)
    assert int(section.results["best"]["trial"]) == found.number
    focus = section.results["focus"]
    assert list(focus["role"]) == ["reference", "search", "confirm best", "confirm reference",
                                   "best - reference (paired)"]
    assert focus["runs"].tolist() == [20, 20, 40, 40, 40]
    assert section.figures[0].name == "tuning"
    table = section.results["trials"]
    assert len(table) == 30 + 2 and table["feasible"].iloc[found.number]


def test_the_paired_saving_is_the_mean_difference_on_the_common_replicates(store):
    folder, trials = store
    section = TuningResult().run(load_results(folder), Context())
    saved = section.results["focus"].iloc[-1]
    expected = trials[-2].value - trials[-1].value  # the synthetic effort does not depend on the draw
    assert saved["effort (robot-s foraging)"].startswith(f"{expected:.4g} [")


def test_a_wilson_interval_for_a_proportion_and_a_t_interval_for_a_mean():
    mean, low, high = interval(np.array([1.0] * 19 + [0.0]), binary=True)
    assert mean == 0.95 and low < 0.95 < high <= 1.0
    mean, low, high = interval(np.array([1.0, 2.0, 3.0]), binary=False)
    assert mean == 2.0 and low == pytest.approx(2 - 4.303 * 1 / np.sqrt(3), abs=1e-3)


def test_the_trade_off_curve_keeps_only_trials_no_other_beats_on_both():
    table = pd.DataFrame({"effort": [1.0, 2.0, 3.0, 2.5], "survived": [0.5, 0.9, 1.0, 0.8]})
    front = pareto(table, "effort", True, "survived", True)
    assert front.index.tolist() == [0, 1, 2]  # 3 is beaten by 1: more effort, less survival
