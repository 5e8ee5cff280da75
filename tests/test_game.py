"""Game analysis: bounds, tables and the marginal-utility figure, as code and as a command."""

from __future__ import annotations

import math

import pytest

from colony_abm.commands.main import main
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import NegativeFeedback, build
from colony_abm.mechanisms.positive_feedback import PositiveFeedback
from colony_abm.theory import game


def test_analysis_of_the_paper_game():
    a = game.analyse(NegativeFeedback(), 12)
    assert a.bounds_unbounded == pytest.approx((0.75 - 5.5 / math.e, 0.75))
    assert a.n_star["n_star"].iloc[0] == pytest.approx(-math.log(0.75 / 5.5) - 1)
    assert a.p_table.shape == (12, 11)
    assert a.p_table.loc[0, "0.8"] == 1.0 and a.p_table.loc[11, "0"] == 0.0
    assert any("Assumption 2 fails" in n for n in a.notes)


def test_a_game_within_the_assumptions_has_no_notes_and_a_mixed_region_in_0_1():
    a = game.analyse(NegativeFeedback(lam=0.75 * math.e), 12)  # lambda = e (c_a - kappa): Remark 2
    assert a.notes == []
    assert a.bounds_unbounded == pytest.approx((0.0, 0.75))


def test_positive_feedback_lines_are_swapped():
    pos = PositiveFeedback()
    assert pos.marginal_utility(0, 0.5) < pos.marginal_utility(11, 0.5)
    assert game.analyse(pos, 12).region.startswith("multiple equilibria")


def test_thresholds_are_not_a_game():
    with pytest.raises(ScenarioError, match="not a game"):
        game.analyse(build("response_threshold", {}))


def test_the_game_command_prints_the_tables_and_writes_the_figure(tmp_path, capsys):
    assert main(["game", "negative_feedback", "--set", "lambda=2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Lemma 1" in out and "p(n, theta)" in out and "n*(theta)" in out
    assert (tmp_path / "marginal_utility.png").stat().st_size > 10_000


def test_the_game_command_rejects_an_unknown_parameter_in_one_line(tmp_path, capsys):
    assert main(["game", "negative_feedback", "--set", "lamda=2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mechanism.params.lamda: unknown parameter" in err[0]


def test_the_mechanisms_command_lists_them_all(capsys):
    assert main(["mechanisms"]) == 0
    out = capsys.readouterr().out
    for name in ("negative_feedback", "positive_feedback", "centralised", "response_threshold"):
        assert name in out
