"""Calibration: each mechanism reaches negative feedback's baseline effort on common random numbers."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from colony_abm.batch import calibration, load_experiment
from colony_abm.batch.runner import execute
from colony_abm.batch.store import open_store
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.positive_feedback import PositiveFeedback

CHEAP = {"time.horizon": 300.0, "time.steps": 301, "recruit.time": 200.0}


def spec(**parts):
    """Two mechanisms over 300 s, calibrated on 8 common seeds."""
    base = {"scenario": "paper", "seed": 3, "replicates": 1, "set": dict(CHEAP),
            "factors": {"mechanism": ["negative_feedback", "positive_feedback"],
                        "tuning": ["default", "calibrated"], "recruit.count": [0, 6]},
            "common_random_numbers": ["mechanism", "tuning"],
            "calibration": {"seeds": 8}}
    base.update(parts)
    return base


@pytest.fixture(scope="module")
def calibrated():
    exp = load_experiment(spec())
    return exp, calibration.calibrate(exp)


def test_calibration_reaches_the_reference_baseline_within_the_tolerance(calibrated):
    _, values = calibrated
    record = values["none"]["positive_feedback"]
    assert record["parameter"] == "kappa" and record["reached"]
    assert abs(record["achieved"] - record["baseline"]) <= 0.05 * record["baseline"]
    assert record["value"] != record["default"]  # at its default it keeps another number of robots busy


def test_the_achieved_effort_is_replayed_on_the_same_common_seeds(calibrated):
    exp, values = calibrated
    record = values["none"]["positive_feedback"]
    tuned = exp.with_calibration(values)
    cell = {"mechanism": "positive_feedback", "tuning": "calibrated", "recruit.count": 0}
    scenario = tuned.scenario(cell)
    assert scenario.mechanism.params["kappa"] == record["value"]
    seeds = calibration.seed_list(exp.seed, 8)
    assert calibration.mean_measure((scenario, seeds)) == pytest.approx(record["achieved"], abs=1e-12)
    reference = tuned.scenario({**cell, "mechanism": "negative_feedback"})
    assert calibration.mean_measure((reference, seeds)) == pytest.approx(record["baseline"], abs=1e-12)


def test_the_reference_keeps_its_default_and_is_its_own_baseline(calibrated):
    _, values = calibrated
    record = values["none"]["negative_feedback"]
    assert record["value"] == record["default"] == 0.25
    assert record["achieved"] == record["baseline"] and record["reached"]


def test_a_target_out_of_the_declared_range_keeps_the_closest_value_and_says_so(monkeypatch):
    monkeypatch.setattr(PositiveFeedback, "calibration_range", (0.9, 0.95))  # forages far too much there
    exp = load_experiment(spec(calibration={"seeds": 4, "grid": 3}))
    record = calibration.calibrate(exp)["none"]["positive_feedback"]
    assert not record["reached"] and record["achieved"] > 1.05 * record["baseline"]
    assert 0.9 <= record["value"] <= 0.95 or record["value"] == record["default"]


def test_calibration_runs_once_before_the_runs_and_a_resumed_job_reuses_it(tmp_path, monkeypatch):
    out = tmp_path / "store"
    data = spec(calibration={"seeds": 4, "grid": 3, "steps": 2})
    first = execute(data, out, executor="serial", show_progress=False)
    manifest = open_store(out).manifest
    values = manifest["calibration"]
    assert set(values["none"]) == {"negative_feedback", "positive_feedback"}
    assert first.total == 2 * 2 * 2
    summary = open_store(out).summary()
    tuned = summary[(summary["tuning"] == "calibrated") & (summary["mechanism"] == "positive_feedback")]
    assert len(tuned) == 2
    # Forget the last part, then resume: the manifest's values are used, never recomputed.
    last = sorted((out / "summary").glob("part-*.parquet"))[-1]
    lost = len(pd.read_parquet(last))
    last.unlink()

    def refuse(*args, **kwargs):
        raise AssertionError("calibration recomputed on resume")

    monkeypatch.setattr(calibration, "calibrate", refuse)
    again = execute(data, out, executor="serial", show_progress=False, resume=True)
    assert again.ran == lost > 0 and open_store(out).manifest["calibration"] == json.loads(json.dumps(values))


@pytest.mark.parametrize(("table", "message"), [
    ({"seeds": 1}, "calibration.seeds: must be an integer >= 2"),
    ({"tolerance": 1.5}, "calibration.tolerance: must be in (0, 1)"),
    ({"reference": "nobody"}, "unknown mechanism 'nobody'"),
    ({"sedes": 4}, "calibration.sedes: unknown key"),
])
def test_bad_calibration_settings_are_one_line(table, message):
    with pytest.raises(ScenarioError) as info:
        load_experiment(spec(calibration=table))
    assert message in str(info.value) and "\n" not in str(info.value)


def test_two_levels_of_one_calibrated_mechanism_are_refused():
    levels = ["positive_feedback", {"name": "positive_feedback", "params": {"gamma": 0.1}}]
    factors = {"mechanism": levels, "tuning": ["calibrated"]}
    with pytest.raises(ScenarioError, match=r"factors\.mechanism: positive_feedback appears in two levels"):
        load_experiment(spec(factors=factors))


def test_calibration_shows_its_progress_off_a_terminal_as_the_runs_do(monkeypatch, capsys):
    from colony_abm.batch import progress

    chosen = []

    def lines(total, initial, label, enabled):  # what bar() gives off a terminal, with a line at every update
        chosen.append(enabled)
        return progress.Lines(total, initial, label, every=0.0)

    monkeypatch.setattr(progress, "bar", lines)
    exp = load_experiment(spec(calibration={"seeds": 2, "grid": 3, "steps": 2}))
    calibration.calibrate(exp, show_progress=None)
    lines = [line for line in capsys.readouterr().err.splitlines() if "calibration" in line]
    counts = [line.split(": ", 2)[2].split(" runs")[0] for line in lines]
    done, total = (int(x) for x in counts[-1].split("/"))
    assert chosen == [None] and len(lines) >= 2 and done == total  # the last line: all the runs it took
    assert all(int(c.split("/")[0]) % 2 == 0 for c in counts)  # one evaluation = the 2 seeds' runs


def test_calibration_is_silent_unless_asked(capsys):
    exp = load_experiment(spec(calibration={"seeds": 2, "grid": 2, "steps": 1}))
    calibration.calibrate(exp)
    assert "calibration" not in capsys.readouterr().err
