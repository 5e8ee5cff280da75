"""The answer first: viable mechanisms only get a resilience verdict; tolerance.csv and viability.csv."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from colony_abm.report import ResultSet, build_report
from colony_abm.report import tolerance as tol
from colony_abm.report.analyses.answer import WORDS, Answer
from colony_abm.report.base import Context
from colony_abm.report.recipe import Recipe

MECHANISMS = ("negative_feedback", "positive_feedback", "no_feedback")
COUNTS = (0, 3, 6, 9)
RUNS = 40


def _record(survived: int, viable: bool) -> dict:
    return {"parameter": "kappa", "value": 0.1, "params": {"kappa": 0.1}, "effort": 9000.0,
            "intact_survived": survived, "intact_runs": 80, "intact_low": 0.9 if viable else 0.1,
            "intact_high": 1.0 if viable else 0.3, "viable": viable}


def constructed() -> ResultSet:
    """Negative feedback survives every removal; positive feedback dies when foragers go; no_feedback dies."""
    rows = []
    for mechanism in MECHANISMS:
        for count in COUNTS:
            for choice in ("random", "foragers_first"):
                for rep in range(RUNS):
                    if mechanism == "negative_feedback":
                        alive = True
                    elif mechanism == "positive_feedback":
                        alive = count < 6 or choice == "random"
                    else:
                        alive = False
                    early = mechanism == "no_feedback" and rep % 2 == 0
                    rows.append({"regime": "unreachable", "tuning": "viable", "mechanism": mechanism,
                                 "recruit.count": count, "recruit.choice": choice, "replicate": rep,
                                 "seed": 1000 * count + rep, "survived": alive,
                                 "failure_time": math.nan if alive else (300.0 if early else 1200.0),
                                 "mean_n_active": 4.0})
    viability = {"unreachable": {"negative_feedback": _record(80, True), "positive_feedback": _record(79, True),
                                 "no_feedback": _record(10, False)}}
    manifest = {"viability": viability,
                "base_scenario": {"robots": {"count": 12}, "human": {"recruitments": [{"time": 600.0}]}}}
    return ResultSet(pd.DataFrame(rows), manifest=manifest)


def test_a_mechanism_that_is_not_viable_gets_no_resilience_verdict():
    data = constructed()
    main, claims, _ = Answer().run(data, Context(palette={m: (0, 0, 0) for m in MECHANISMS}))
    table = claims.tables[0][1]
    assert "no_feedback" not in set(table["mechanism"])
    assert set(table["mechanism"]) == {"negative_feedback", "positive_feedback"}
    row = main.tables[0][1].set_index("mechanism").loc["no_feedback"]
    assert row["viable"] == "not viable here" and row["tolerance (random)"] == "-"
    assert "no_feedback" not in set(main.files["tolerance"]["mechanism"])
    assert "no_feedback" not in set(tol.differences(data)["mechanism"])


def test_the_cascade_is_told_from_a_threshold_shift_and_tolerance_read_per_choice():
    data = constructed()
    per = tol.per_mechanism(tol.cells(data), tol.viability_table(data.manifest)).set_index(["mechanism", "choice"])
    assert per.loc[("negative_feedback", "random"), "tolerance"] == 9
    assert per.loc[("positive_feedback", "random"), "tolerance"] == 9
    assert per.loc[("positive_feedback", "foragers_first"), "tolerance"] == 3
    claims = Answer().run(data, Context())[1].tables[0][1].set_index(["mechanism", "claim"])
    assert claims.loc[("positive_feedback", "cascade: foragers first worse than random"), "verdict"] == "supported"
    # negative feedback: identical survival whichever go, the equivalence rule (margin 0.1) decides
    assert claims.loc[("negative_feedback", "cascade: foragers first worse than random"), "verdict"] == \
        "not supported"


def test_count_zero_is_one_cell_counting_each_run_once_with_its_pre_removal_failures():
    data = constructed()
    cells = tol.cells(data)
    assert list(cells.columns) == tol.TOLERANCE_COLUMNS
    zero = cells[cells["count"] == 0]
    assert list(zero["choice"]) == ["none", "none"] and (zero["runs"] == RUNS).all()  # shared seeds: one run
    assert not cells.duplicated(subset=["regime", "mechanism", "choice", "count"]).any()
    viability = tol.viability_table(data.manifest)
    assert list(viability.columns) == tol.VIABILITY_COLUMNS
    assert viability.set_index("mechanism").loc["negative_feedback", "parameter"] == "mechanism.params.kappa"
    early = tol.pre_removal(data.summary, 600.0)
    assert early.sum() == 4 * 2 * RUNS // 2  # no_feedback's even replicates fail at 300 s


def test_the_report_opens_with_the_answer_and_writes_both_files(tmp_path):
    build_report(constructed(), tmp_path, Recipe(title="t", analyses=("answer",), appendices=("survival",)))
    text = (tmp_path / "report.md").read_text()
    assert text.splitlines()[2] == "## The answer"
    answer = text.split("## The answer", 1)[1].split("**Per regime", 1)[0]
    assert len(answer.split()) <= WORDS
    assert text.index("# Appendices") > text.index("## Claims")
    assert len(text[:text.index("# Appendices")].splitlines()) <= 400
    per = tol.tolerance(tmp_path)
    assert list(per.columns) == tol.PER_MECHANISM_COLUMNS and len(per) == 4
    assert np.isfinite(per["effort"]).all()


@pytest.mark.slow
def test_compare_with_a_regime_and_mechanisms_of_ones_own_writes_both_csv_files(tmp_path):
    from colony_abm.commands.main import main

    out = tmp_path / "o"
    assert main(["compare", "--regime", "x:energy.trickle_loss=0.11", "--mechanisms", "positive_feedback",
                 "--replicates", "4", "--out", str(out), "--workers", "1"]) == 0
    viability = pd.read_csv(out / "report" / "viability.csv")
    assert set(viability["mechanism"]) == {"negative_feedback", "positive_feedback"}
    assert set(viability["regime"]) == {"x"}
    assert list(pd.read_csv(out / "report" / "tolerance.csv").columns) == tol.TOLERANCE_COLUMNS
    text = (out / "report" / "report.md").read_text()
    appendix = text[text.index("## The mean field against the agents"):]  # its panel, after the answer
    assert (out / "report" / "meanfield_tolerance.png").is_file()
    assert "| x | negative_feedback |" in appendix.split("\n## ")[0]


def test_the_attribution_counts_each_run_once():
    from colony_abm.report.analyses.attribution import Attribution

    data = constructed()
    data.summary["failure_kind"] = np.where(data.summary["survived"], "survived", "capacity")
    section = Attribution().run(data, Context())
    table = section.tables[0][1]
    runs = table.filter(like="runs").iloc[:, 0] if table.filter(like="runs").shape[1] else None
    # 3 counts x 2 choices + count 0 once = 7 cells of 40 runs per mechanism, not 8
    assert runs is not None and set(runs.astype(int)) == {7 * RUNS}


def test_a_regression_term_from_separation_is_flagged_not_printed_as_an_effect():
    from colony_abm.report.analyses.failure import FailureProbability

    section = FailureProbability().run(constructed(), Context(palette={m: (0, 0, 0) for m in MECHANISMS}))
    terms = next(t for caption, t in section.tables if caption.startswith("Logistic")).set_index("term")
    assert terms.loc["mechanism=no_feedback", "coef"].startswith("separation")  # every no_feedback run failed
    assert terms.loc["mechanism=no_feedback", "95% interval"] == "-"
    assert not terms.loc["mechanism=positive_feedback", "coef"].startswith("separation")


@pytest.mark.parametrize(("argv", "message"), [
    (["--regime", "x"], "--regime: expected NAME:KEY=VALUE"),
    (["--regime", "x:energy.trickle_loss"], "--regime x: expected KEY=VALUE"),
    (["--regime", "x:energy.nope=1"], "energy.nope"),
    (["--mechanisms", "nobody"], "--mechanisms: .*nobody"),
    (["--mechanisms", ","], "--mechanisms: expected A,B"),
])
def test_bad_regimes_or_mechanisms_are_one_line_and_exit_2(argv, message, tmp_path, capsys):
    from colony_abm.commands.main import main

    assert main(["compare", *argv, "--replicates", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err)
    assert not (tmp_path / "o").exists()  # refused before any run


def test_own_regimes_replace_the_experiments_and_negative_feedback_is_always_kept():
    from colony_abm.batch import load_experiment
    from colony_abm.commands.compare import experiment_spec, parse_regime
    from colony_abm.config import shipped

    assert parse_regime("x:energy.trickle_loss=0.11,mechanism.params.kappa=0") == \
        ("x", {"energy.trickle_loss": 0.11, "mechanism.params.kappa": 0})
    path = shipped.resolve("experiments", "cascade", "--experiment")
    spec = experiment_spec(path, 4, ["x:energy.trickle_loss=0.11"], "positive_feedback")
    exp = load_experiment(spec, base_dir=path.parent)
    assert {p["regime"] for p in exp.points} == {"x"}
    assert [m for m in dict.fromkeys(p["mechanism"] for p in exp.points)] == ["negative_feedback",
                                                                               "positive_feedback"]
    assert exp.viability.seeds == 4 and exp.viability.confirm == 22  # scaled, confirmation floored at 22
    assert exp.scenario(exp.points[0]).energy.trickle_loss == 0.11


def test_compensation_uses_only_controls_alive_over_the_window():
    from colony_abm.report.controls import AFTER, extra_foragers

    rows = []
    for rep, control_alive in ((0, True), (1, False)):
        rows.append({"mechanism": "negative_feedback", "recruit.count": 0, "recruit.choice": "random",
                     "replicate": rep, "seed": rep, "survived": control_alive,
                     "failure_time": math.nan if control_alive else 1500.0, "recruitment0_time": 600.0,
                     AFTER: 4.0 if control_alive else 1.0})
        rows.append({"mechanism": "negative_feedback", "recruit.count": 6, "recruit.choice": "random",
                     "replicate": rep, "seed": rep, "survived": True, "failure_time": math.nan,
                     "recruitment0_time": 600.0, AFTER: 3.0})
    data = ResultSet(pd.DataFrame(rows))
    extra = extra_foragers(data.summary, pd.Series(12, index=data.summary.index))
    assert list(extra["replicate"]) == [0]  # replicate 1's control died at 1500 s: no control
    assert extra["E"].iloc[0] == pytest.approx(3.0 - 4.0 * 6 / 12)


def test_a_regime_sharing_another_regimes_confirmation_runs_says_so():
    from colony_abm.report.analyses.answer import same_runs

    record = _record(80, True)
    manifest = {"viability": {"unreachable": {"negative_feedback": record},
                              "gamma": {"negative_feedback": dict(record),
                                        "positive_feedback": {**record, "effort": 1.0}}}}
    assert same_runs(manifest) == {("gamma", "negative_feedback"): "unreachable"}


def test_the_answers_claims_show_power_only_when_undecided_and_name_the_equivalence_rule():
    claims = Answer().run(constructed(), Context())[1].tables[0][1]
    decided = claims[claims["verdict"].isin(["supported", "not supported"])]
    assert len(decided) and not decided["evidence"].str.contains("power").any()
    equivalent = claims[(claims["verdict"] == "not supported") & claims["claim"].str.startswith("cascade")]
    assert equivalent["evidence"].str.startswith("equivalence rule (margin 0.1)").all() and len(equivalent)
    few = constructed()
    few.summary = few.summary[few.summary["replicate"] < 5]  # 5 runs a cell: 5/5 alive decides nothing
    claims = Answer().run(few, Context())[1].tables[0][1]
    undecided = claims[claims["verdict"] == "inconclusive"]
    assert len(undecided) and undecided["evidence"].str.contains("detectable with 80 % power").all()


def test_without_a_viable_reference_the_comparison_with_it_is_not_tested_and_says_why():
    data = constructed()
    data.manifest["viability"]["unreachable"]["negative_feedback"] = _record(10, False)
    claims = Answer().run(data, Context())[1].tables[0][1].set_index(["mechanism", "claim"])
    row = claims.loc[("positive_feedback", "survives less than negative feedback")]
    assert row["verdict"] == "not tested" and row["evidence"] == "no reference: negative feedback is not viable here"
