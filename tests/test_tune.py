"""`colony-abm tune`: a known optimum found, the same trials from the same seed, a kill and resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import synthetic_tune

from colony_abm.errors import ScenarioError
from colony_abm.tune import best, load_tuning, tune

HERE = Path(__file__).parent


def tuning_file(tmp_path: Path, budget: int = 800, extra: str = "") -> Path:
    path = tmp_path / "synthetic.toml"
    path.write_text(synthetic_tune.TEXT.format(budget=budget) + extra)
    return path


def test_tune_finds_the_known_optimum_of_a_synthetic_objective(tmp_path):
    trials = tune(tuning_file(tmp_path, budget=1200), tmp_path / "out", synthetic_tune.evaluate)
    found = best(trials)
    lam, kappa, effort = synthetic_tune.optimum()
    assert len(trials) == 60 and trials[0].role == "reference"
    assert found.feasible and found.value == pytest.approx(effort, abs=0.03)
    assert found.params["mechanism.params.lambda"] == pytest.approx(lam, abs=0.4)
    assert found.params["mechanism.params.kappa"] == pytest.approx(kappa, abs=0.03)


def test_the_reference_trial_is_the_base_scenarios_parameters(tmp_path):
    trials = tune(tuning_file(tmp_path, budget=40), tmp_path / "out", synthetic_tune.evaluate)
    assert trials[0].params == {"mechanism.params.lambda": 5.5, "mechanism.params.kappa": 0.25}


def test_the_same_seed_gives_the_same_trials(tmp_path):
    path = tuning_file(tmp_path, budget=240)
    a = tune(path, tmp_path / "a", synthetic_tune.evaluate)
    b = tune(path, tmp_path / "b", synthetic_tune.evaluate)
    assert [t.params for t in a] == [t.params for t in b]
    record_a = pd.read_parquet(tmp_path / "a" / "summary")
    assert record_a.equals(pd.read_parquet(tmp_path / "b" / "summary"))


def test_replicates_share_their_seeds_across_trials(tmp_path):
    tune(tuning_file(tmp_path, budget=100), tmp_path / "out", synthetic_tune.evaluate)
    record = pd.read_parquet(tmp_path / "out" / "summary")
    seeds = record.groupby("replicate")["seed"].nunique()
    assert (seeds == 1).all() and record["trial"].nunique() == 5 and record["key"].is_unique


@pytest.mark.system  # a search in its own process, killed
def test_a_killed_search_resumes_to_the_same_record(tmp_path):
    path = tuning_file(tmp_path, budget=300)
    whole = tmp_path / "whole"
    tune(path, whole, synthetic_tune.evaluate)
    cut = tmp_path / "cut"
    env = {**os.environ, "PYTHONPATH": f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.Popen([sys.executable, str(HERE / "synthetic_tune.py"), str(path), str(cut)], env=env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and _parts(cut) < 4:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    done = _parts(cut)
    assert 4 <= done < 15, "killed in the middle of the search"
    trials = tune(path, cut, synthetic_tune.evaluate, resume=True)
    assert len(trials) == 15
    assert pd.read_parquet(cut / "summary").equals(pd.read_parquet(whole / "summary"))


def _parts(store: Path) -> int:
    try:
        return len(json.loads((store / "manifest.json").read_text())["parts"])
    except (OSError, ValueError, KeyError):
        return 0


def test_a_resume_with_a_larger_budget_extends_the_same_search(tmp_path):
    tune(tuning_file(tmp_path, budget=100), tmp_path / "out", synthetic_tune.evaluate)
    longer = tune(tuning_file(tmp_path, budget=200), tmp_path / "out", synthetic_tune.evaluate, resume=True)
    straight = tune(tuning_file(tmp_path, budget=200), tmp_path / "fresh", synthetic_tune.evaluate)
    assert [t.params for t in longer] == [t.params for t in straight]


@pytest.mark.parametrize(("extra", "message"), [
    ('[set]\n"mechanism.params.lambd" = 2.0\n', "mechanism.params.lambd"),
])
def test_bad_tuning_files_are_one_line(tmp_path, extra, message):
    with pytest.raises(ScenarioError, match=message):
        load_tuning(tuning_file(tmp_path, extra=extra))


@pytest.mark.parametrize(("text", "message"), [
    (synthetic_tune.TEXT.format(budget=400).replace('minimize = "forage_robot_seconds"', 'minimize = "effort"'),
     "objective.minimize: unknown output 'effort'"),
    (synthetic_tune.TEXT.format(budget=400).replace('output = "survived"', 'output = "survival"'),
     r"objective.constraints\[0\].output: unknown output 'survival'"),
    (synthetic_tune.TEXT.format(budget=400).replace('"mechanism.params.kappa"', '"mechanism.params.kapa"'),
     "kapa"),
    (synthetic_tune.TEXT.format(budget=10), "budget: must be an integer >= 40"),
    (synthetic_tune.TEXT.format(budget=400).replace("high = 0.7", "high = -0.7"), "high must be > low"),
    (synthetic_tune.TEXT.format(budget=400).replace("high = 0.7", "hi = 0.7"),
     r"parameters.mechanism.params.kappa.hi: unknown key"),
    (synthetic_tune.TEXT.format(budget=400).replace("seed = 5", "seed = -5"), "seed: must be >= 0"),
    (synthetic_tune.TEXT.format(budget=400).replace("seed = 5", "seeds = 5"), "seeds: unknown key"),
    (synthetic_tune.TEXT.format(budget=400).replace("at_least = 0.9", "at_least = 0.9, at_most = 1.0"),
     r"objective.constraints\[0\]: give one of at_least"),
    (synthetic_tune.TEXT.format(budget=400).replace("at_least = 0.9", 'at_least = "high"'),
     r"objective.constraints\[0\].at_least: must be a number"),
    (synthetic_tune.TEXT.format(budget=400).replace('minimize = "forage_robot_seconds"', ""),
     "objective: give one of minimize"),
    (synthetic_tune.TEXT.format(budget=400).split("[objective]")[0], "objective: missing"),
])
def test_bad_input_is_one_line_exit_2_before_any_run(tmp_path, capsys, text, message):
    from colony_abm.commands.main import main

    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["tune", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and pytest.importorskip("re").search(message, err[0]), err
    assert not (tmp_path / "out").exists()


def test_the_command_tunes_the_colony_and_its_report_has_the_section(tmp_path, capsys):
    from colony_abm.commands.main import main

    path = tmp_path / "colony.toml"
    path.write_text('seed = 1\nreplicates = 2\nbudget = 6\nconfirm = 2\n[set]\n"time.horizon" = 200.0\n'
                    '"time.steps" = 201\n"recruit.time" = 100.0\n[parameters]\n'
                    '"mechanism.params.lambda" = { low = 0.5, high = 8.0 }\n[objective]\n'
                    'minimize = "forage_robot_seconds"\nconstraints = [{ output = "survived", at_least = 0.5 }]\n')
    assert main(["tune", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "colony: best of 3 trials" in out and "mechanism.params.lambda = " in out
    assert "on 2 fresh replicates" in out
    record = pd.read_parquet(tmp_path / "out" / "summary")
    assert len(record) == 3 * 2 + 2 * 2 and set(record["role"]) == {"reference", "search", "confirm best",
                                                                       "confirm reference"}
    recipe = tmp_path / "recipe.toml"
    recipe.write_text('analyses = ["tuning"]\n')
    assert main(["report", str(tmp_path / "out"), "--recipe", str(recipe)]) == 0
    assert "Tuning: the best parameters" in (tmp_path / "out" / "report" / "report.md").read_text()
    assert main(["tune", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 2  # no --resume


def test_the_progress_line_shows_the_runs_and_the_best_so_far(tmp_path, capsys):
    tune(tuning_file(tmp_path, budget=100), tmp_path / "out", synthetic_tune.evaluate, show_progress=True)
    err = capsys.readouterr().err
    assert "100/100" in err and "trial 4: 1.654; none feasible yet" in err
