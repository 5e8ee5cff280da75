"""The two-task section: failure per task with Wilson intervals, pairs against negative feedback, the rules' verdicts,
attribution per task, robots per task against n*; the shipped experiment and recipe; the command end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from colony_abm.batch import load_experiment
from colony_abm.commands.main import main
from colony_abm.config import shipped
from colony_abm.report.analyses.tasks import (
    TwoTasks,
    attribution,
    claims,
    failure_cells,
    paired_differences,
    robots,
    task_names,
    verdict,
)
from colony_abm.report.base import Context
from colony_abm.report.build import sections
from colony_abm.report.recipe import load_recipe
from colony_abm.stats.proportions import newcombe_difference, newcombe_paired_difference, wilson
from tests.synthetic import result_set, two_task_result_set

NF, PF, RT, C = ("tasks_negative_feedback", "tasks_positive_feedback", "tasks_response_threshold",
                 "tasks_centralised")
ROOT = Path(__file__).resolve().parents[1]


def indexed(frame, *keys):
    return frame.set_index(list(keys))


def test_each_cell_gives_p_some_task_fails_each_task_and_survival_with_wilson_intervals():
    data = two_task_result_set({(NF, 6): (3, "forage", 900.0), (PF, 0): (50, "survey", 267.0),
                                (PF, 6): (60, "survey", 267.0)})
    assert task_names(data) == ["forage", "survey"]
    cells = indexed(failure_cells(data.summary, task_names(data)), "mechanism", "recruited")
    nf, pf = cells.loc[(NF, 6)], cells.loc[(PF, 6)]
    assert (nf["runs"], nf["n_any"], nf["n_forage"], nf["n_survey"], nf["n_survived"]) == (100, 3, 3, 0, 97)
    assert (nf["lower_any"], nf["upper_any"]) == wilson(3, 100)
    assert (pf["p_any"], pf["p_survey"], pf["p_forage"], pf["p_survived"]) == (0.6, 0.6, 0.0, 0.4)
    assert (pf["lower_survived"], pf["upper_survived"]) == wilson(40, 100)
    # the removal's excess over the mechanism's own controls, independent proportions (no shared seeds)
    assert (pf["excess"], pf["excess_lower"], pf["excess_upper"]) == pytest.approx(newcombe_difference(60, 100, 50,
                                                                                                        100))
    assert np.isnan(cells.loc[(PF, 0), "excess"])


def test_the_difference_from_negative_feedback_is_newcombes_interval_on_the_pairs_table():
    # NF fails replicates 0-1, PF 0-39: 2 pairs both fail, 38 only PF, 0 only NF, 60 neither
    data = two_task_result_set({(NF, 6): (2, "forage", 900.0), (PF, 6): (40, "survey", 700.0),
                                (RT, 6): (2, "forage", 950.0), (PF, 0): (30, "survey", 267.0)})
    diffs = indexed(paired_differences(data.summary, margin=0.10), "mechanism", "recruited")
    row = diffs.loc[(PF, 6)]
    d, lo, hi = newcombe_paired_difference(2, 38, 0, 60)
    assert (row["pairs"], row["difference"], row["lower"], row["upper"]) == (100, d, lo, hi)
    assert row["difference"] == pytest.approx(0.38) and row["lower"] > 0.10 and row["verdict"] == "fails more"
    assert diffs.loc[(RT, 6), "difference"] == 0 and diffs.loc[(RT, 6), "verdict"] == "within the margin"
    assert diffs.loc[(PF, 0), "verdict"] == "fails without removal"  # a control: no verdict on a removal
    assert diffs.loc[(RT, 0), "verdict"] == "-"
    assert NF not in diffs.index.get_level_values(0)


@pytest.mark.parametrize(("lower", "upper", "label"), [
    (0.15, 0.50, "fails more"),                    # the whole interval above the margin
    (-0.05, 0.08, "within the margin"),            # the whole interval below it
    (0.02, 0.20, "more, by less than the margin"),  # above 0, straddling the margin
    (-0.10, 0.30, "undecided"),
    (-0.40, -0.20, "fails less"),                  # the whole interval below 0
])
def test_a_paired_difference_is_read_at_the_margin(lower, upper, label):
    assert verdict(lower, upper, 0.10) == label


def test_the_rules_hold_are_refuted_or_undecided_as_their_intervals_say():
    data = two_task_result_set({(NF, 6): (0, "", 0.0), (NF, 9): (30, "forage", 1200.0), (NF, 3): (8, "forage", 1000.),
                                (PF, 6): (50, "survey", 800.0), (PF, 9): (30, "forage", 1200.0),
                                (PF, 3): (20, "survey", 800.0)}, recruited=(0, 3, 6, 9))
    cells = failure_cells(data.summary, ["forage", "survey"])
    diffs = paired_differences(data.summary, margin=0.10)
    found = indexed(claims(cells, diffs, 0.10), "claim", "recruited")["verdict"]
    # alive: 0 of 100 (Wilson upper 0.037) holds; 30 of 100 (lower 0.22) refuted; 8 of 100 ([0.041, 0.150]) undecided
    assert (found[("alive", 6)], found[("alive", 9)], found[("alive", 3)]) == ("holds", "refuted", "undecided")
    # dies: +0.50 paired holds; the same runs as negative feedback refute it; +0.12 is not placed by 100 pairs
    assert (found[("dies", 6)], found[("dies", 9)], found[("dies", 3)]) == ("holds", "refuted", "undecided")
    assert ("alive", 0) not in found.index  # the controls test no rule about removals
    text = TwoTasks().run(data, Context()).text
    assert "*alive*, 3 removed: 0.080 [0.041, 0.150]: undecided (the interval holds 0.10: more runs" in text


def test_attribution_names_the_task_and_when_it_failed_against_the_removal():
    data = two_task_result_set({(NF, 6): (4, "forage", 900.0), (PF, 6): (10, "survey", 267.0)}, removal=600.0)
    causes = indexed(attribution(data.summary), "mechanism", "recruited", "task")
    nf, pf = causes.loc[(NF, 6, "forage")], causes.loc[(PF, 6, "survey")]
    assert (nf["failures"], nf["before the removal"], nf["after it"], nf["median s after"]) == (4, 0, 4, 300.0)
    assert (pf["failures"], pf["before the removal"], pf["after it"]) == (10, 10, 0) and np.isnan(pf["median s after"])
    assert len(causes) == 2  # survivors are not attributed


def test_robots_per_task_against_n_star_with_seeded_bootstrap_intervals():
    def counts(mech, k, task, r):
        return (3.0 + (0.2 if r % 2 else -0.2), 2.5) if task == "forage" else (1.0, 1.0 + 0.1 * (r % 5 - 2))

    data = two_task_result_set({(PF, 6): (0, "", 0.0)}, robots=counts)
    table = robots(data.summary, ["forage", "survey"], seed=7)
    row = indexed(table, "mechanism", "recruited", "task").loc[(NF, 6, "forage")]
    assert (row["n_task"], row["n_star"], row["gap"]) == pytest.approx((3.0, 2.5, 0.5))
    assert row["n_task_lower"] < 3.0 < row["n_task_upper"] and row["gap_lower"] > 0
    assert (row["n_star_lower"], row["n_star_upper"]) == (2.5, 2.5)  # no spread, no interval
    survey = indexed(table, "mechanism", "recruited", "task").loc[(NF, 0, "survey")]
    assert survey["gap"] == pytest.approx(0.0) and survey["gap_lower"] < 0 < survey["gap_upper"]
    assert table.equals(robots(data.summary, ["forage", "survey"], seed=7))
    assert not table.equals(robots(data.summary, ["forage", "survey"], seed=8))


def test_the_section_states_its_rules_power_answer_and_draws_its_figure():
    data = two_task_result_set({(PF, 0): (30, "survey", 267.0), (PF, 6): (60, "survey", 267.0),
                                (RT, 6): (1, "forage", 1000.0), (C, 6): (0, "", 0.0)})
    analysis = TwoTasks()
    assert analysis.applies(data)
    section = analysis.run(data, Context(seed=3))
    assert "**Rule (stated before the data).**" in section.text and "**Power.**" in section.text
    assert "known within +-0.098" in section.text
    assert ("*alive* (negative feedback keeps every task alive): holds at 6 robots removed. *dies* (positive "
            "feedback lets a task die): holds at 6 robots removed") in section.text
    # it loses the survey without any removal: the mechanism's doing; the removal adds 0.60 - 0.30
    assert f"{PF} (+0.30 [" in section.text and "over its own controls: 6 removed +0.30 [" in section.text
    titles = [t for t, _ in section.tables]
    assert len(titles) == 4 and "Which task ended each failed run" in titles[2]
    first = section.tables[0][1]
    assert list(first["mechanism"].unique()) == [NF, RT, PF, C]  # negative feedback first, the fixed order
    assert first.loc[(first["mechanism"] == PF) & (first["recruited"] == 6), "P(survey fails)"].item() == (
        "0.60 [0.50, 0.69]")
    assert [f.name for f in section.figures] == ["tasks_failure_robots"]
    assert len(section.figures[0].figure.axes) == 3  # P(some task fails), then one panel per task
    fig = section.figures[0].figure  # legends outside the data: the mechanisms' and the removals'
    assert len(fig.legends) == 2 and all(ax.get_legend() is None for ax in fig.axes)


def test_a_one_task_store_gets_one_line_saying_the_section_needs_a_multi_task_summary():
    one = result_set(runs=5, recruited=(0, 6), choices=("random",))
    assert not TwoTasks().applies(one)
    named = sections(one, load_recipe("tasks"))
    line = [s for s in named if s.title == TwoTasks.title]
    assert len(line) == 1 and "needs a multi-task summary" in line[0].text and not line[0].tables
    everything = sections(one, load_recipe(None))  # no recipe: "every analysis that applies"
    assert everything and all(s.title != TwoTasks.title for s in everything)


def test_the_experiment_and_recipe_are_shipped_and_found_by_name():
    assert "tasks" in shipped.names("experiments") and "tasks" in shipped.names("recipes")
    experiment = load_experiment("tasks")
    assert list(experiment.base.tasks.names) == ["forage", "survey"]
    mechanisms = {p["mechanism"] for p in experiment.points}
    assert mechanisms == {NF, PF, RT, C} and {p["recruit.count"] for p in experiment.points} == {0, 6, 9}
    assert experiment.replicates >= 96  # 1.96 sqrt(0.25 / n) <= 0.1
    assert experiment.common == ("mechanism",)
    assert "tasks" in load_recipe("tasks").analyses
    for link, kind in (("experiments/tasks.toml", "experiments"), ("analysis/tasks.toml", "recipes")):
        assert (ROOT / link).resolve() == shipped.resolve(kind, "tasks", "x").resolve()


def test_a_small_batch_and_its_report_through_the_command(tmp_path, monkeypatch, capsys):
    text = shipped.resolve("experiments", "tasks", "x").read_text()
    short = text.replace("replicates = 100", "replicates = 1").replace(
        '"recruit.time" = 600.0', '"recruit.time" = 150.0\n"time.horizon" = 300.0\n"time.steps" = 300')
    assert short != text
    exp = tmp_path / "tasks_small.toml"
    exp.write_text(short)
    monkeypatch.chdir(tmp_path)
    assert main(["batch", str(exp), "--out", str(tmp_path / "res"), "--workers", "1"]) == 0
    manifest = json.loads((tmp_path / "res" / "manifest.json").read_text())
    assert manifest["runs"] == 4 * 3
    assert main(["report", str(tmp_path / "res"), "--recipe", "tasks"]) == 0
    page = (tmp_path / "res" / "report" / "report.md").read_text()
    assert f"## {TwoTasks.title}" in page and "**Answer.**" in page
    assert "| tasks_negative_feedback | 9 |" in page
    assert (tmp_path / "res" / "report" / "tasks_failure_robots.png").stat().st_size > 0
    capsys.readouterr()
