"""Reliability on the newer surfaces (issue 26): one named test per defect found, and the rules that fix them.

Sizes (tune's runs, a run's estimated memory), the Python API's seed and
overrides, ``game --tasks``, the netCDF export, a bad ``--out`` of batch, a
recipe's number options, how a store is named, read and replayed (a tuning's
store, another version's store), and long single runs (progress, a stop).
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest
from contract import refused

import colony_abm
from colony_abm.batch import execute, open_store
from colony_abm.commands.main import main
from colony_abm.errors import ColonyError
from colony_abm.runtime import limits

QUICK = {"time.steps": 31, "time.horizon": 30.0}
TUNE = """scenario = "paper"
seed = 1
{extra}
[set]
"time.steps" = 31
"time.horizon" = 30.0
[parameters]
"mechanism.params.lambda" = {{ low = 0.5, high = 8.0 }}
[objective]
minimize = "forage_robot_seconds"
"""


# ---------------------------------------------------------------- sizes


@pytest.mark.parametrize("extra", ["replicates = 1\nbudget = 1000000000000000", "replicates = 1000000000",
                                   "replicates = 1\nbudget = 2\nconfirm = 1000000000000"])
def test_tune_refuses_more_runs_than_the_limit_before_any_run(tmp_path, capsys, extra):
    (tmp_path / "t.toml").write_text(TUNE.format(extra=extra))
    err = refused(["tune", str(tmp_path / "t.toml"), "--out", str(tmp_path / "o"), "--workers", "1"], capsys,
                  tmp_path)
    assert "runs (budget + 2 x confirm): " in err and "(set COLONY_ABM_MAX_RUNS to raise it)" in err, err


@pytest.mark.parametrize(("sets", "field"), [
    (["information.model=delayed", "information.latency=1e11"], "information.latency"),
    (["information.model=local", "information.graph=nearest", "information.neighbours=1000000000"],
     "information.neighbours"),
])
def test_allocation_sizes_within_the_magnitude_rule_are_refused_by_the_memory_rule(tmp_path, capsys, sets, field):
    argv = ["run", "paper", "--out", str(tmp_path / "o")] + [x for s in sets for x in ("--set", s)]
    err = refused(argv, capsys, tmp_path)
    assert err.startswith(f"colony-abm: error: {field}: a run would need about ") and "COLONY_ABM_MAX_RUN_BYTES" in err


def test_a_survey_cell_of_a_micrometre_is_refused_before_its_grid_is_built(tmp_path, capsys):
    err = refused(["run", "paper_two_tasks", "--set", "tasks.survey.cell=1e-6", "--out", str(tmp_path / "o")],
                  capsys, tmp_path)
    assert "tasks.survey.cell: a run would need about " in err and "PiB" in err


def test_the_memory_rule_names_the_limit_and_the_variable_that_lifts_it(monkeypatch):
    with pytest.raises(ColonyError, match=r"robots.count: .* over the limit of 1.0 MiB \(set COLONY_ABM_MAX_RUN_BYTES"):
        monkeypatch.setenv("COLONY_ABM_MAX_RUN_BYTES", str(2**20))
        colony_abm.load("paper@2000")
    monkeypatch.setenv("COLONY_ABM_MAX_RUN_BYTES", str(2**40))
    assert colony_abm.load("paper", {"information.model": "delayed", "information.latency": 1e8})


def test_a_colony_at_the_robot_limit_passes_the_memory_rule():
    terms = limits.run_memory(limits.ROBOTS.default, limits.STEPS.default)
    assert sum(terms.values()) < limits.RUN_BYTES.default  # paper@1000000, and 10^7 recorded steps


# ---------------------------------------------------------------- inputs


def test_game_tasks_counts_active_robots_in_whole_robots(tmp_path, capsys):
    (tmp_path / "g.toml").write_text('[[task]]\nname = "forage"\ntheta = 0.5\nactive = 1.5\n'
                                     '[[task]]\nname = "survey"\ntheta = 0.5\n')
    err = refused(["game", "--tasks", str(tmp_path / "g.toml")], capsys, tmp_path)
    assert "task[0].active: must be an integer, got float 1.5" in err


@pytest.mark.parametrize("seed", [-1, "x", 1.5, math.nan, True, None])
def test_the_api_refuses_a_seed_that_is_not_a_non_negative_integer(seed):
    with pytest.raises(ColonyError, match=r"^seed: must be a non-negative integer"):
        colony_abm.run("paper", seed=seed, overrides=QUICK)


@pytest.mark.parametrize("seed", [-1, "x", 1.5, math.nan, True])
def test_the_model_refuses_a_seed_that_is_not_a_non_negative_integer(seed):
    from colony_abm.core.model import ColonyModel

    with pytest.raises(ColonyError, match=r"^seed: must be a non-negative integer"):
        ColonyModel(colony_abm.load("paper"), seed=seed)


@pytest.mark.parametrize("overrides", ["robots.count=3", 5, [1, 2], [("robots.count",)], [(3, 4)]])
def test_the_api_refuses_overrides_that_are_not_dotted_keys(overrides):
    with pytest.raises(ColonyError, match=r"^overrides"):
        colony_abm.run("paper", overrides=overrides)


def test_the_api_reads_a_list_of_pairs_as_overrides():
    pairs = colony_abm.run("paper", seed=2, overrides=list(QUICK.items()))
    mapping = colony_abm.run("paper", seed=2, overrides=QUICK)
    pd.testing.assert_frame_equal(pairs.timeseries, mapping.timeseries)


def test_to_netcdf_to_a_folder_is_one_line_naming_it(tmp_path):
    from colony_abm.batch.export import to_netcdf

    (tmp_path / "target").mkdir()
    with pytest.raises(ColonyError, match=r"^--netcdf: .*target is a folder$"):
        to_netcdf(tmp_path / "store", tmp_path / "target")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_batch_out_that_cannot_be_created_is_exit_2_and_promises_no_resume(tmp_path, capsys):
    (tmp_path / "e.toml").write_text('replicates = 1\n[set]\n"time.steps" = 31\n"time.horizon" = 30.0\n')
    err = refused(["batch", str(tmp_path / "e.toml"), "--out", "/proc/colony-abm-x", "--workers", "1"], capsys,
                  tmp_path)
    assert "--out: cannot create /proc/colony-abm-x" in err and "--resume" not in err


def test_a_recipes_number_option_given_as_text_is_one_line(tmp_path, capsys):
    (tmp_path / "r.toml").write_text('analyses = ["claims"]\n[options.claims]\nsurvive = "x"\n')
    (tmp_path / "results").mkdir()
    err = refused(["report", str(tmp_path / "results"), "--recipe", str(tmp_path / "r.toml")], capsys, tmp_path)
    assert "recipe.options.claims.survive: must be a number, got str 'x'" in err


# ---------------------------------------------------------------- stores: naming, replaying, reading


@pytest.mark.parametrize(("argv", "named"), [(["run", "--from-store", "EMPTY", "--run", "0"], "--from-store: "),
                                             (["viz", "EMPTY"], "RESULTS_DIR: ")])
def test_a_store_read_to_replay_is_named_by_its_own_flag(tmp_path, capsys, argv, named):
    (tmp_path / "empty").mkdir()
    err = refused([str(tmp_path / "empty") if a == "EMPTY" else a for a in argv], capsys, tmp_path)
    assert err.startswith(f"colony-abm: error: {named}") and "--out" not in err


@pytest.fixture(scope="module")
def tune_store(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("tune-store")
    (root / "t.toml").write_text(TUNE.format(extra="replicates = 1\nbudget = 2"))
    assert main(["tune", str(root / "t.toml"), "--out", str(root / "store"), "--workers", "1"]) == 0
    return root / "store"


def test_a_tune_store_replays_run_by_run(tune_store, tmp_path, capsys):
    capsys.readouterr()
    assert main(["run", "--from-store", str(tune_store), "--run", "1", "--out", str(tmp_path / "r"),
                 "--no-figures"]) == 0
    assert "the replay's summary is the stored row, column for column" in capsys.readouterr().out


def test_a_store_of_another_version_is_read_with_a_one_line_note(tune_store, tmp_path, capsys):
    old = tmp_path / "old"
    shutil.copytree(tune_store, old)
    manifest = json.loads((old / "manifest.json").read_text())
    manifest["versions"]["colony_abm"] = "0.0.1"
    (old / "manifest.json").write_text(json.dumps(manifest))
    assert open_store(tune_store).version_note() is None
    capsys.readouterr()
    assert main(["run", "--from-store", str(old), "--run", "0", "--out", str(tmp_path / "r"), "--no-figures"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"note: {old} was written by colony_abm 0.0.1 (this is ")


def _parts_columns(store: Path) -> set[str]:
    return {name for part in (store / "summary").glob("part-*.parquet") for name in pq.read_schema(part).names}


STORES = {
    "batch": {"scenario": "paper", "replicates": 1, "set": QUICK, "factors": {"recruit.count": [0, 2]}},
    "tasks": {"scenario": "paper_two_tasks", "replicates": 1, "set": {**QUICK, "time.horizon": 60.0},
              "factors": {"energy.initial": [5.0, 50.0]}},
    "information": {"scenario": "paper", "replicates": 1, "set": QUICK,
                    "factors": {"information.model": ["broadcast", "local"]}},
}


@pytest.mark.parametrize("kind", list(STORES))
def test_the_documented_reading_of_a_store_returns_every_column_of_every_part(tmp_path, kind):
    execute({"name": kind, **STORES[kind]}, tmp_path / "s", executor="serial", show_progress=False, part_size=1)
    summary = open_store(tmp_path / "s").summary()
    assert set(summary.columns) == _parts_columns(tmp_path / "s") and len(summary) == 2


def test_the_documented_reading_of_a_tune_store_returns_every_column(tune_store):
    summary = open_store(tune_store).summary()
    assert set(summary.columns) == _parts_columns(tune_store) and {"trial", "role"} <= set(summary.columns)


# ---------------------------------------------------------------- long single runs


def test_a_long_run_reports_its_steps_and_is_the_same_run_bit_for_bit():
    told: list[int] = []
    settings = {"time.steps": 1201, "time.horizon": 1200.0}
    watched = colony_abm.run("paper", seed=4, overrides=settings, progress=told.append)
    plain = colony_abm.run("paper", seed=4, overrides=settings)
    assert told == [500, 1000]
    pd.testing.assert_frame_equal(watched.timeseries, plain.timeseries)
    pd.testing.assert_frame_equal(watched.events, plain.events)


def test_a_long_run_returns_to_python_within_200000_robot_steps():
    from colony_abm.runs.simulation import checkpoint_stride

    assert checkpoint_stride(12) == 500 and checkpoint_stride(10_000) == 20 and checkpoint_stride(10**6) == 1


@pytest.mark.slow
def test_sigterm_stops_a_long_run_within_5_s_after_its_progress_lines_and_writes_nothing(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    log = tmp_path / "log"
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "colony_abm.commands.main", "run", "paper@100000",
                                 "--out", str(tmp_path / "o")], stdout=subprocess.DEVNULL, stderr=err)
        try:
            deadline = time.monotonic() + 150
            while "steps" not in log.read_text():  # the first progress line: the run is stepping
                assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
                time.sleep(0.2)
            sent = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            status = proc.wait(timeout=30)
            took = time.monotonic() - sent
        finally:
            proc.kill()
    lines = [line for line in log.read_text().splitlines() if not line.startswith("note: ")]
    print(f"stopped {took:.2f} s after SIGTERM; log: {lines}")
    assert status == 143 and took < 5.0, (status, took)
    assert lines[-1] == "colony-abm: interrupted (SIGTERM)" and "Traceback" not in log.read_text()
    assert lines[0].startswith("paper@100000 (steps): ") and " steps (" in lines[0] and "steps/s, ETA" in lines[0]
    assert not (tmp_path / "o").exists() and [p.name for p in tmp_path.iterdir()] == ["log"]


@pytest.mark.slow
@pytest.mark.parametrize(("signum", "status", "name"), [(2, 130, "SIGINT"), (15, 143, "SIGTERM")])
def test_viz_stopped_keeps_the_exit_contract_whatever_serves_the_page(tmp_path, signum, status, name):
    import socket
    import subprocess
    import sys
    import time
    import urllib.request

    pytest.importorskip("solara")
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "colony_abm.commands.main", "viz", "paper", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while True:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read().decode()
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5).read()
                break
            except OSError:
                time.sleep(0.5)
        proc.send_signal(signum)  # the parent only, as a terminal's Ctrl-C reaches it
        assert proc.wait(timeout=15) == status
    finally:
        proc.kill()
    assert proc.stderr.read().decode() == f"colony-abm: interrupted ({name})\n"
    with pytest.raises(OSError):  # the server went with it
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2)


def test_compare_refuses_more_runs_than_the_limit_after_resizing(tmp_path, capsys):
    err = refused(["compare", "--replicates", "1000000000", "--out", str(tmp_path / "o"), "--workers", "1"], capsys,
                  tmp_path)
    assert "runs (design points x replicates): " in err and "(set COLONY_ABM_MAX_RUNS to raise it)" in err
