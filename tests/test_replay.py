"""Replaying a stored run: the store gives back the worker's scenario and seed, and the same outcome."""

from __future__ import annotations

import hashlib
import json

import pandas as pd
import pytest
from small_store import SPEC, build

from colony_abm.batch import load_experiment, open_store, replay
from colony_abm.commands.main import main
from colony_abm.errors import ScenarioError


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return open_store(build(tmp_path_factory.mktemp("replay") / "store"))


def digest(frame: pd.DataFrame) -> str:
    """A hash of a table's values, its column names and types."""
    head = json.dumps([[c, str(t)] for c, t in frame.dtypes.items()])
    return hashlib.sha256(head.encode() + pd.util.hash_pandas_object(frame, index=False).to_numpy().tobytes()
                          ).hexdigest()


def test_the_small_store_has_failures_of_several_kinds_and_survivors(store):
    kinds = set(store.summary()["failure_kind"])
    assert {"survived", "pre_removal", "coordination"} <= kinds


def test_every_stored_row_is_its_run_replayed(store):
    for number in store.summary()["run"]:
        stored = replay.find(store, int(number))
        assert replay.differences(stored.row, replay.summary_row(stored, stored.replay())) == []


def test_the_scenario_is_the_experiments_point_and_the_seed_the_runs(store):
    experiment = load_experiment(SPEC)
    runs = {r.key: r for r in experiment.runs()}
    for key in store.summary()["key"]:
        stored = replay.find(store, key)
        assert stored.seed == runs[key].seed
        assert stored.scenario == experiment.scenario(runs[key].factors).replace(
            {"recording.timeseries": True})


def test_a_run_is_found_by_number_or_by_key_however_spaced(store):
    by_number = replay.find(store, 4)
    spaced = json.dumps(json.loads(by_number.key), indent=1)
    assert replay.find(store, spaced).key == by_number.key == replay.find(store, str(4)).key


@pytest.mark.parametrize(("run", "message"), [
    (99, "holds no finished run 99"),
    ('{"recruit.count": 6}', "not a run key"),
    ("six", "neither a run number nor a run key"),
])
def test_an_unknown_run_is_one_line_naming_run(store, run, message):
    with pytest.raises(ScenarioError, match=f"--run: .*{message}"):
        replay.find(store, run)


def test_a_replay_that_differs_from_the_stored_row_names_the_column(store):
    stored = replay.find(store, 4)
    row = replay.summary_row(stored, stored.replay())
    assert replay.differences({**stored.row, "failure_time": 1.0}, row) == [
        f"failure_time: 1.0 != {row['failure_time']!r}"]


def test_a_seed_that_does_not_follow_from_the_key_is_refused(store):
    row = store.summary().iloc[0].to_dict()
    with pytest.raises(ScenarioError, match="--run: the seed of run 0 does not follow"):
        replay.rebuild(store, {**row, "seed": row["seed"] + 1})


def test_the_stored_failure_time_kind_and_recruitment_are_read_off_the_row(store):
    failed = replay.find(store, 4)
    assert failed.failure_kind == "coordination" and failed.failure_time == failed.row["failure_time"]
    assert failed.recruitment_times == [200.0]
    survivor = replay.find(store, 0)
    assert survivor.failure_kind is None and survivor.failure_time is None


def test_from_store_writes_the_stored_summary_row_and_timeseries_identically(store, tmp_path, capsys):
    summary = store.summary()
    failed = summary[summary["failure_kind"] == "coordination"]["run"].tolist()
    for number in [*failed, 0]:
        out = tmp_path / f"run{number}"
        assert main(["run", "--from-store", str(store.folder), "--run", str(number), "--out", str(out)]) == 0
        assert "the replay's summary is the stored row" in capsys.readouterr().out
        row = summary[summary["run"] == number].reset_index(drop=True)
        assert digest(pd.read_parquet(out / "summary.parquet")) == digest(row)
        stored = replay.find(store, number)
        kept = replay.stored_timeseries(store, stored)
        written = replay.as_kept(stored, pd.read_parquet(out / "timeseries.parquet"), replay.output_of(store, kept))
        assert len(kept) > 0 and digest(written) == digest(kept)
        assert json.loads((out / "replay.json").read_text())["differences"] == []
        assert {"energy.png", "robots.png", "events.parquet", "run.json"} <= {p.name for p in out.iterdir()}


@pytest.mark.parametrize(("args", "field"), [
    (["--run", "3"], "--run: only with --from-store"),
    (["--from-store", "STORE"], "--from-store: give --run"),
    (["paper", "--from-store", "STORE", "--run", "3"], "--from-store: the store gives the scenario"),
    (["--from-store", "STORE", "--run", "3", "--seed", "1"], "--from-store: the store gives the scenario"),
    ([], "run: give a SCENARIO"),
])
def test_from_store_bad_input_is_one_line_and_exit_2(store, capsys, args, field):
    args = [str(store.folder) if a == "STORE" else a for a in args]
    assert main(["run", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("colony-abm: error: ") and field in err and err.count("\n") == 1


def test_the_commands_are_quoted_for_the_shell():
    assert replay.viz_command("my results", '{"a":1,"replicate":0}') == \
        "colony-abm viz 'my results' --run '{\"a\":1,\"replicate\":0}'"
    assert replay.run_command("results/c", 17) == "colony-abm run --from-store results/c --run 17"


def test_a_calibrated_store_with_mechanism_levels_replays_row_for_row(tmp_path):
    # the calibrated values come from the manifest, the mechanism levels from the key, as the worker had them
    from colony_abm.batch import execute

    spec = {"scenario": "paper", "seed": 3, "replicates": 1,
            "set": {"time.horizon": 300.0, "time.steps": 301, "recruit.time": 200.0},
            "factors": {"mechanism": ["negative_feedback", "positive_feedback"],
                        "tuning": ["default", "calibrated"], "recruit.count": [0, 6]},
            "common_random_numbers": ["mechanism", "tuning"],
            "calibration": {"seeds": 4, "grid": 3, "steps": 2}}
    execute(spec, tmp_path / "store", executor="serial", show_progress=False)
    store = open_store(tmp_path / "store")
    record = store.manifest["calibration"]["none"]["positive_feedback"]
    tuned = []
    for number in store.summary()["run"]:
        stored = replay.find(store, int(number))
        assert replay.differences(stored.row, replay.summary_row(stored, stored.replay())) == []
        if stored.factors["mechanism"] == "positive_feedback" and stored.factors["tuning"] == "calibrated":
            tuned.append(stored.scenario.mechanism.params[record["parameter"]])
    assert tuned == [record["value"]] * 2
