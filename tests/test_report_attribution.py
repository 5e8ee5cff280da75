"""The attribution, phase and effort sections of a report, on runs whose kinds and theory are known."""

from __future__ import annotations

import pandas as pd
import pytest

import colony_abm
from colony_abm.batch.worker import flat
from colony_abm.commands.main import main
from colony_abm.report import build_report
from colony_abm.report.analyses.attribution import Attribution, attribution_table
from colony_abm.report.analyses.effort import Effort
from colony_abm.report.analyses.phase import PhaseDiagram
from colony_abm.report.base import Context
from colony_abm.report.data import ResultSet
from colony_abm.theory.attribution import KINDS

MECHS = ("negative_feedback", "positive_feedback_best_response")
KAPPAS = (0.25, 0.0)
COUNTS = (0, 8, 11)


@pytest.fixture(scope="module")
def data() -> ResultSet:
    """Two mechanisms x two regimes (kappa) x three counts, foragers first, two replicates."""
    rows = []
    for mech in MECHS:
        for kappa in KAPPAS:
            for count in COUNTS:
                for seed in (0, 1):
                    over = {"mechanism.name": mech, "mechanism.params": {"kappa": kappa},
                            "human.recruitments": [{"time": 900.0, "count": count, "choice": "foragers_first"}],
                            "recording.timeseries": False, "recording.snapshots": []}
                    summary = colony_abm.run("paper", seed=seed, overrides=over).summary
                    rows.append({"run": len(rows), "key": f"{mech}|{kappa}|{count}|{seed}", "replicate": seed,
                                 "seed": seed, "mechanism": mech, "recruit.count": count,
                                 "regime": f"kappa={kappa}", **flat(summary)})
    manifest = {"experiment": "t", "factors": ["mechanism", "recruit.count", "regime"], "replicates": 2,
                "base_scenario": {"name": "paper", "robots": {"count": 12}, "time": {"horizon": 1800.0}}}
    return ResultSet(pd.DataFrame(rows), None, pd.DataFrame(columns=["key", "error"]), manifest)


def _cascade_possible(mech: str, kappa: float, count: int, capsys) -> bool:
    assert main(["game", mech, "--cascade", "--set", f"kappa={kappa}", "--set", f"recruit.count={count}",
                 "--set", "recruit.choice=foragers_first"]) == 0
    first, line = capsys.readouterr().out.strip().splitlines()
    assert first.startswith("capacity: K = ") and line.startswith(f"{mech}: cascade ")
    return line.startswith(f"{mech}: cascade possible")


def test_the_phase_diagrams_theory_is_what_the_game_command_says(data, capsys):
    section = PhaseDiagram().run(data, Context())
    bounds = section.results["boundaries"].set_index(["mechanism", "regime"])
    for mech in MECHS:
        for kappa in KAPPAS:
            row = bounds.loc[(mech, f"kappa={kappa}")]
            said = [c for c in COUNTS if _cascade_possible(mech, kappa, c, capsys)]
            assert row["cascade possible at recruited"] == (", ".join(map(str, said)) or "none")
            assert row["capacity boundary (recruited > N - K)"] == 12 - row["capacity limit K"]
    paper = bounds.loc[("negative_feedback", "kappa=0.25")]
    assert paper["cascade possible at recruited"] == "none" and paper["dominance theta"] == 0.75
    assert section.figures and section.figures[0].name == "phase_diagram"


def test_attribution_counts_every_run_once_and_splits_by_regime(data):
    section = Attribution().run(data, Context())
    pooled = section.results["pooled"]
    assert section.results["regime"] == "regime"
    assert pooled["runs"].sum() == len(data.summary)
    assert (pooled[list(KINDS)].sum(axis=1) == pooled["runs"]).all()
    assert "**The rule.**" in section.text and "0.5 robots were idle" in section.text
    by_theory = section.results["by_theory"]
    assert set(by_theory["theory"]) == {"possible", "excluded"} and by_theory["runs"].sum() == len(data.summary)
    moved = section.results["sensitivity"]   # every threshold moved down and up, every run counted each time
    assert len(moved) == 13 and (moved[list(KINDS)].sum(axis=1) == len(data.summary)).all()


def test_the_coordination_share_is_among_post_removal_failures_with_a_wilson_interval():
    summary = pd.DataFrame({"mechanism": ["m"] * 6, "failure_kind": ["coordination"] * 3 + ["capacity",
                            "pre_removal", "survived"], "cascade_possible": [True] * 6})
    row = attribution_table(summary, ["mechanism"]).iloc[0]
    assert row["coordination share"] == 0.75 and row["share lower"] < 0.75 < row["share upper"]
    assert row["pre_removal fraction"] == pytest.approx(1 / 6) and row["theory: cascade possible"] == "yes"


def test_effort_gives_a_table_and_survival_against_effort(data):
    section = Effort().run(data, Context(palette={}))
    table = section.results["pooled"]
    assert set(table["mechanism"]) == set(MECHS)
    assert (table["forage_robot_seconds"] > 0).all() and (table["effort_per_energy"] > 0).all()
    assert section.figures[0].name == "effort_survival"
    fig = section.figures[0].figure  # legends outside the data: colour is the mechanism, marker the count
    assert len(fig.legends) == 2 and all(ax.get_legend() is None for ax in fig.axes)


def test_without_a_regime_column_runs_split_by_their_mechanism_parameters(data):
    plain = ResultSet(data.summary.drop(columns=["regime"]), None, data.errors, data.manifest)
    section = Attribution().run(plain, Context())
    assert section.results["regime"] == "mechanism_params"
    assert set(section.results["pooled"]["regime"]) == {"kappa=0.25", "kappa=0.0"}


def test_without_regime_or_parameters_runs_split_by_dominance_theta(data, tmp_path):
    plain = ResultSet(data.summary.drop(columns=["regime", "mechanism_params"]), None, data.errors, data.manifest)
    section = Attribution().run(plain, Context())
    assert section.results["regime"] == "dominance_theta"
    page = build_report(plain, tmp_path, None)
    text = (tmp_path / "report.md").read_text()
    assert page.exists() and "Failure attribution" in text and "Phase diagram" in text and "Effort" in text
