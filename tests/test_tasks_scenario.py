"""Scenarios with several tasks: the [tasks] section, the survey's settings, the preset."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from colony_abm import load
from colony_abm.commands.main import main
from colony_abm.config import build_mechanism
from colony_abm.core.tasks.survey import cell_centres
from colony_abm.errors import ScenarioError

TWO = {"tasks.names": ["forage", "survey"], "mechanism.name": "tasks_negative_feedback"}


def test_a_scenario_without_tasks_has_the_energy_store_alone(paper):
    assert paper.tasks.names == ["forage"]


def test_the_two_task_preset_is_the_paper_colony_with_a_survey(paper):
    two = load("paper_two_tasks")
    assert two.tasks.names == ["forage", "survey"]
    assert two.mechanism.name == "tasks_negative_feedback"
    mech = build_mechanism(two)
    assert mech.task_names == ("forage", "survey")
    for section in ("arena", "robots", "sources", "energy", "time", "safety", "timing", "human", "slips"):
        assert getattr(two, section) == getattr(paper, section), section
    assert two.survey_cells == 32


def test_both_tasks_of_the_preset_need_robots_at_the_equilibrium():
    two = load("paper_two_tasks")
    mech = build_mechanism(two)
    # at the paper's starting energy (theta 0.5) and a survey 20 % uncovered, both tasks are in the support
    counts = mech.equilibrium(np.array([0.5, 0.2]), 12)
    assert counts[0] > 1.0 and counts[1] > 0.5


def test_the_cells_tile_the_arena_outside_the_nest():
    centres = cell_centres(10.0, 29.75, 5.0)
    assert centres.size == 32
    assert np.all(np.abs(centres) < 29.75) and np.all(np.abs(centres) > 5.0)
    assert np.allclose(np.sort_complex(centres), np.sort_complex(-centres))  # symmetric about the colony


@pytest.mark.parametrize(("overrides", "message"), [
    ({"tasks.names": ["forage", "survey"]},
     "mechanism.name: 'negative_feedback' decides one task; a colony of 2 tasks (forage, survey) needs a "
     "multi-task mechanism"),
    ({"mechanism.name": "tasks_negative_feedback"},
     "mechanism.name: 'tasks_negative_feedback' decides several tasks; the colony has one"),
    ({"tasks.names": ["survey"]}, "tasks.names: must start with 'forage'"),
    ({"tasks.names": []}, "tasks.names: must start with 'forage'"),
    ({**TWO, "tasks.names": ["forage", "survey", "survey"]},
     "tasks.names[2]: task names must be distinct, 'survey' is used twice"),
    ({"tasks.names": ["forage", "patrol"]}, "tasks.names[1]: must be one of forage, survey, got 'patrol'"),
    ({"tasks.names": "forage"}, "tasks.names: must be a list"),
    ({**TWO, "tasks.survey.decay": -0.1}, "tasks.survey.decay: must be >= 0"),
    ({**TWO, "tasks.survey.floor": 1.5}, "tasks.survey.floor: must be <= 1"),
    ({**TWO, "tasks.survey.initial": -1}, "tasks.survey.initial: must be >= 0"),
    ({**TWO, "tasks.survey.cell": 0}, "tasks.survey.cell: must be > 0"),
    ({**TWO, "tasks.survey.cell": 100.0}, "tasks.survey.cell: no cell of side 100.0"),
    ({**TWO, "tasks.survey.patrol": 0}, "tasks.survey.patrol: must be >= 1"),
    ({**TWO, "tasks.survey.release": 2.0}, "tasks.survey.release: must be <= 1"),
    ({**TWO, "tasks.survey.search_radius": 0.0}, "tasks.survey.search_radius: must be > 0"),
    ({**TWO, "tasks.survey.sweep": 1}, "tasks.survey.sweep: unknown key"),
    ({**TWO, "information.model": "delayed"}, "information.model: a colony of several tasks decides on the "
                                               "broadcast signals"),
    ({**TWO, "mechanism.params.tasks": [{"name": "forage"}]},
     "mechanism.params.tasks: the mechanism's tasks (forage) must be the colony's tasks.names (forage, survey)"),
])
def test_bad_task_settings_raise_one_line_naming_the_field(paper, overrides, message):
    with pytest.raises(ScenarioError) as info:
        paper.replace(overrides)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_bad_task_setting_on_the_command_line_is_one_line_with_status_2(capsys):
    code = main(["run", "paper", "--set", "tasks.names=[\"forage\", \"survey\"]", "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "mechanism.name" in err


def test_colony_abm_run_of_the_two_task_preset_writes_the_per_task_tables_and_figures(tmp_path, capsys):
    out = tmp_path / "two"
    short = ["--set", "time.horizon=120", "--set", "time.steps=120", "--set", "recording.snapshots=[60.0]"]
    assert main(["run", "paper_two_tasks", "--seed", "1", "--out", str(out), *short]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"task_forage.png", "task_survey.png", "switching_system.png", "snapshot_t60.png"} <= names
    ts = pd.read_parquet(out / "timeseries.parquet")
    per_task = [f"{column}_{task}" for task in ("forage", "survey") for column in ("theta", "n_task", "n_star")]
    assert list(ts.columns[-7:]) == ["n_survey", *per_task]
    events = pd.read_parquet(out / "events.parquet")
    assert "survey_start" in set(events["kind"])
    outcome = json.loads((out / "run.json").read_text())["outcome"]
    assert outcome["failed_task"] is None and outcome["survived_survey"] and outcome["survived_forage"]
    assert "paper_two_tasks, seed 1" in capsys.readouterr().out


def test_a_batch_over_the_multi_task_mechanisms_records_the_outcome_per_task(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text('name = "two"\nscenario = "paper_two_tasks"\nseed = 1\nreplicates = 2\n'
                    '[set]\n"time.horizon" = 200.0\n"time.steps" = 200\n[design]\nkind = "grid"\n'
                    '[factors]\nmechanism = [{ name = "tasks_negative_feedback" }, '
                    '{ name = "tasks_positive_feedback" }]\n[output]\ntimeseries = "none"\n')
    assert main(["batch", str(path), "--out", str(tmp_path / "out")]) == 0
    summary = pd.read_parquet(tmp_path / "out" / "summary")
    assert len(summary) == 4
    assert {"failed_task", "survived_forage", "survived_survey", "mean_n_task_survey"} <= set(summary.columns)
