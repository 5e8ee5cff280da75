"""Running experiments: the same table on every executor, a store that resumes, failures kept."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import pandas as pd
import pytest

from colony_abm import run
from colony_abm.batch import (
    BatchWarning,
    Store,
    execute,
    executors,
    load_experiment,
    open_store,
    run_experiment,
)
from colony_abm.batch.experiment import Output, Run
from colony_abm.batch.worker import joined_timeseries, kept_rows, kept_timeseries
from colony_abm.commands.main import main
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import Decentralised, registry

SHORT = {"time.horizon": 60.0, "time.steps": 61, "recruit.time": 30.0}


def spec(**parts):
    """Eight 60 s runs over the paper scenario: 2 recruitment counts x 2 colony sizes x 2 replicates."""
    base = {"name": "small", "scenario": "paper", "seed": 5, "replicates": 2, "set": dict(SHORT),
            "factors": {"recruit.count": [0, 3], "robots.count": [6, 12]}}
    base.update(parts)
    return base


@pytest.fixture(scope="module")
def serial_table(tmp_path_factory):
    return run_experiment(spec(), tmp_path_factory.mktemp("serial") / "out", executor="serial")


@pytest.fixture(scope="module")
def dask_local():
    """A real Dask LocalCluster of 2 single-threaded worker processes on loopback, as --dask-local 2."""
    with executors.backend("dask", dask_local=2) as found:
        assert found.address.startswith("tcp://127.0.0.1:") and found.workers == 2
        yield found


def test_the_summary_has_one_flat_typed_row_per_run(serial_table):
    table = serial_table
    exp = load_experiment(spec())
    assert len(table) == len(exp) == 8 and table["key"].is_unique
    assert list(table["run"]) == list(range(8))
    assert list(table.columns[:6]) == ["run", "key", "replicate", "seed", "recruit.count", "robots.count"]
    expected = {"survived": "bool", "failure_time": "float64", "deliveries": "int64", "switches": "int64",
                "robot_energy_spent": "float64", "mean_n_active": "float64", "mean_n_star": "float64",
                "recruitment0_before_min_system_energy": "float64",
                "recruitment0_after_mean_system_energy": "float64", "recruited": "int64"}
    assert {c: str(table[c].dtype) for c in expected} == expected
    assert (table["recruited"] == table["recruit.count"]).all()


def test_a_row_is_the_run_replayed_alone_from_its_seed(serial_table):
    exp = load_experiment(spec())
    row = serial_table.iloc[5]
    point = {"recruit.count": int(row["recruit.count"]), "robots.count": int(row["robots.count"])}
    alone = run(exp.scenario(point), seed=int(row["seed"])).summary
    for name, value in alone.items():
        if value is None or (isinstance(value, float) and math.isnan(value)):
            assert math.isnan(row[name]), name
        else:
            assert row[name] == value, name


def test_the_local_pool_gives_the_serial_table(serial_table, tmp_path):
    pooled = run_experiment(spec(), tmp_path / "out", executor="pool", workers=2)
    pd.testing.assert_frame_equal(pooled, serial_table)


@pytest.mark.system  # a Dask cluster's worker processes
def test_a_dask_local_cluster_gives_the_serial_table(serial_table, dask_local, tmp_path):
    table = run_experiment(spec(), tmp_path / "out", executor=dask_local.executor, workers=2)
    pd.testing.assert_frame_equal(table, serial_table)


@pytest.mark.system  # a Dask cluster's worker processes
def test_the_command_runs_on_a_dask_scheduler(serial_table, dask_local, tmp_path, capsys):
    path = tmp_path / "small.toml"
    path.write_text('name = "small"\nseed = 5\nreplicates = 2\n[set]\n"time.horizon" = 60.0\n'
                    '"time.steps" = 61\n"recruit.time" = 30.0\n[factors]\n"recruit.count" = [0, 3]\n'
                    '"robots.count" = [6, 12]\n')
    out = tmp_path / "out"
    assert main(["batch", str(path), "--out", str(out), "--scheduler", dask_local.address]) == 0
    assert "8 of 8 runs recorded" in capsys.readouterr().out
    pd.testing.assert_frame_equal(open_store(out).summary(), serial_table)


def test_resume_after_a_lost_part_runs_only_the_missing_keys(serial_table, tmp_path):
    out = tmp_path / "out"
    execute(spec(), out, executor="serial", part_size=2, chunk_size=1)
    parts = sorted((out / "summary").iterdir())
    assert len(parts) == 4
    parts[-1].unlink()  # as if killed before that part was committed
    (out / "summary" / "part-000009.parquet.tmp").write_bytes(b"half a part")
    (out / "timeseries" / "part-000009.parquet").write_bytes(b"orphan")
    outcome = execute(spec(), out, executor="serial", resume=True)
    assert outcome.ran == 2
    assert not list(out.glob("*/*.tmp")) and not (out / "timeseries" / "part-000009.parquet").exists()
    pd.testing.assert_frame_equal(outcome.store.summary(), serial_table)
    assert execute(spec(), out, executor="serial", resume=True).ran == 0
    assert outcome.store.manifest["done"] == 8


def test_a_store_is_never_mixed_with_another_batch(tmp_path):
    out = tmp_path / "out"
    execute(spec(), out, executor="serial")
    with pytest.raises(ScenarioError, match="already holds an experiment; add --resume"):
        execute(spec(), out, executor="serial")
    with pytest.raises(ScenarioError, match="holds a different experiment"):
        execute(spec(seed=6), out, executor="serial", resume=True)
    writer = Store.prepare(out, load_experiment(spec()), resume=True)  # holds the folder
    with pytest.raises(ScenarioError, match="another batch is writing to"):
        execute(spec(), out, executor="serial", resume=True)
    writer.close()
    assert execute(spec(), out, executor="serial", resume=True).ran == 0
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(ScenarioError, match="is not empty and holds no experiment"):
        execute(spec(), tmp_path / "busy", executor="serial")


@pytest.mark.parametrize(("output", "rows_per_run"), [
    ({"timeseries": "all"}, 61), ({"timeseries": "decimated", "every": 10}, 7),
    ({"timeseries": "decimated", "every": 25}, 4)])
def test_timeseries_are_kept_whole_decimated_or_not_at_all(tmp_path, output, rows_per_run):
    out = tmp_path / "out"
    table = run_experiment(spec(output=output), out, executor="serial")
    ts = open_store(out).timeseries()
    assert len(ts) == rows_per_run * len(table)
    assert set(ts["key"]) == set(table["key"])
    last = ts.groupby("run")["t"].max()
    assert (last == 60.0).all()  # the last step is always kept
    assert open_store(out).manifest["parts"][0]["timeseries_rows"] == len(ts)
    none = tmp_path / "none"
    run_experiment(spec(), none, executor="serial")
    assert open_store(none).timeseries().empty


@dataclass(frozen=True)
class Exploding(Decentralised):
    """A test mechanism that raises once the colony is urgent enough."""

    at: float = 2.0
    interrupt: bool = False
    name: ClassVar[str] = "test_exploding"

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        if self.interrupt:
            raise KeyboardInterrupt  # as if the user pressed Ctrl-C during this run
        if theta > self.at:
            raise RuntimeError(f"boom at theta = {theta:.3f}")
        return 0.2

    def equilibrium(self, theta: float, n_present: int) -> float:
        return 0.0

    def notes(self) -> list[str]:
        return []


@pytest.fixture(autouse=True, scope="module")
def exploding_is_registered():
    """Register the test mechanism for this module's tests only."""
    registry.register(Exploding)
    yield
    registry.unregister(Exploding.name)

FAILING = {"mechanism": [{"name": "test_exploding", "params": {"at": 2.0}},
                         {"name": "test_exploding", "params": {"at": -1.0}}]}


def test_a_run_that_raises_is_recorded_and_the_others_go_on(tmp_path):
    out = tmp_path / "out"
    with pytest.warns(BatchWarning, match="4 of 8 runs failed"):
        table = run_experiment(spec(factors={**FAILING, "robots.count": [6, 12]}), out, executor="serial")
    errors = open_store(out).errors()
    assert len(table) == 4 and len(errors) == 4
    assert set(table["key"]).isdisjoint(errors["key"])
    assert errors["error"].str.startswith("RuntimeError: boom at theta").all()
    assert errors["traceback"].str.contains("Traceback (most recent call last)", regex=False).all()
    assert {"run", "key", "seed", "replicate", "mechanism"} <= set(errors.columns)


def test_the_command_exits_1_naming_how_many_runs_failed(tmp_path, capsys):
    path = tmp_path / "failing.toml"
    path.write_text('seed = 5\nreplicates = 2\n[set]\n"time.horizon" = 60.0\n"time.steps" = 61\n'
                    '[factors]\nmechanism = [{name = "test_exploding", params = {at = 2.0}}, '
                    '{name = "test_exploding", params = {at = -1.0}}]\n')
    assert main(["batch", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 1
    captured = capsys.readouterr()
    assert "colony-abm: 2 of 4 runs failed" in captured.err and "errors/" in captured.err
    assert "4 of 4 runs recorded" in captured.out


def test_a_stopped_batch_keeps_what_finished_and_says_how_to_resume(tmp_path, capsys):
    path = tmp_path / "stopped.toml"
    path.write_text('seed = 5\nreplicates = 3\n[set]\n"time.horizon" = 60.0\n"time.steps" = 61\n'
                    '[factors]\nmechanism = [{name = "test_exploding", params = {at = 2.0}}, '
                    '{name = "test_exploding", params = {interrupt = true}}]\n')
    out = tmp_path / "out"
    assert main(["batch", str(path), "--out", str(out), "--workers", "1"]) == 130
    err = capsys.readouterr().err
    assert "batch interrupted (SIGINT)" in err and "--resume completes it" in err and err.count("\n") == 1
    done = open_store(out).summary()
    assert 0 < len(done) < 6 and (done["mechanism"].str.contains('"at": 2.0')).all()


def test_a_batch_parent_never_loads_the_simulation():
    # the forkserver preloads it for the workers; the parent only reads the experiment and writes the store
    import subprocess
    import sys

    probe = ("import sys; import colony_abm.batch.runner, colony_abm.batch.experiment, colony_abm.commands.batch; "
             "print([m for m in ('mesa', 'simpy', 'colony_abm.core.model', 'colony_abm.runs.simulation') "
             "if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("output", [Output(timeseries="all"), Output(timeseries="decimated", every=7),
                                    Output(timeseries="decimated", every=60)])
def test_a_chunk_s_timeseries_joined_are_each_run_s_cut_and_keyed_then_concatenated(output):
    # runs with three column sets in turn (a belief model's columns, two tasks'), each cut and keyed alone,
    # then concatenated as the store does: the joined frames hold the same rows, values and types
    short = {"time.horizon": 60.0, "time.steps": 61}
    cases = [("paper", {}), ("paper", {"information.model": "local"}), ("paper", {"information.model": "local"}),
             ("paper_two_tasks", {}), ("paper", {})]
    series = [(Run(k, f"key-{k}", {}, 0, k), run(name, seed=k, overrides=short | over).timeseries)
              for k, (name, over) in enumerate(cases)]
    one_by_one = []
    for item, ts in series:
        rows = kept_rows(len(ts), output)
        ts = (ts if rows is None else ts.iloc[rows]).reset_index(drop=True)
        ts.insert(0, "key", item.key)
        ts.insert(0, "run", item.index)
        one_by_one.append(ts)
    joined = joined_timeseries(series, output)
    assert len(joined) == 4  # the two consecutive runs of the same columns joined
    pd.testing.assert_frame_equal(pd.concat(joined, ignore_index=True), pd.concat(one_by_one, ignore_index=True),
                                  check_exact=True)
    assert [len(kept_timeseries(item, ts, output)) for item, ts in series] == [len(ts) for ts in one_by_one]
