"""Reports: the claims table is computed from the data, and the report is written whole."""

from __future__ import annotations

import re

import pandas as pd
import pytest
from synthetic import result_set

from colony_abm.report import build_report
from colony_abm.report.analyses.claims import INCONCLUSIVE, NOT_SUPPORTED, SUPPORTED, evaluate
from colony_abm.report.analyses.provenance import _levels
from colony_abm.report.base import Context
from colony_abm.report.data import RECRUITED, with_roles


def verdicts(data) -> dict[str, str]:
    table = evaluate(data, Context(seed=0))
    return dict(zip(table["claim"], table["verdict"], strict=True))


def _pick(v: dict[str, str], start: str) -> str:
    return next(verdict for claim, verdict in v.items() if claim.startswith(start))


def cascade(k, choice):
    return min(1.0, 0.1 * k) if choice == "foragers_first" else 0.02


TRUE = dict(p_fail={"negative_feedback": lambda k, c: 0.0, "positive_feedback": cascade}, gap=0.6,
            compensation={"negative_feedback": 0.5, "positive_feedback": -0.5}, cost_rho=0.6)
FALSE = dict(p_fail={"negative_feedback": lambda k, c: 0.9 if k >= 6 else 0.0,
                     "positive_feedback": lambda k, c: 0.0}, gap=-0.6,
             compensation={"negative_feedback": -0.5, "positive_feedback": 0.5}, cost_rho=-0.6)


def test_every_claim_is_supported_when_the_data_say_so():
    v = verdicts(result_set(**TRUE))
    assert set(v.values()) == {SUPPORTED}, v


def test_every_claim_is_not_supported_when_the_data_contradict_it():
    v = verdicts(result_set(**FALSE))
    assert set(v.values()) == {NOT_SUPPORTED}, v


def test_claims_are_inconclusive_on_too_little_or_ambiguous_data():
    ambiguous = dict(p_fail={"negative_feedback": lambda k, c: 0.2, "positive_feedback": lambda k, c: 0.2},
                     gap=0.0, compensation={}, cost_rho=0.0)
    v = verdicts(result_set(runs=6, **ambiguous))
    assert set(v.values()) == {INCONCLUSIVE}, v


def test_a_claim_without_its_data_is_inconclusive_and_says_why():
    data = result_set(mechanisms=("negative_feedback",), **{**TRUE, "cost_rho": None})
    table = evaluate(data, Context())
    row = table[table["claim"].str.contains("cascades")].iloc[0]
    assert row["verdict"] == INCONCLUSIVE and row["evidence"].startswith("no data")
    assert _pick(verdicts(data), "Heterogeneous") == INCONCLUSIVE
    assert _pick(verdicts(data), "Negative feedback survives") == SUPPORTED


def test_the_survival_threshold_is_an_option_of_the_recipe():
    data = result_set(**{**TRUE, "p_fail": {"negative_feedback": lambda k, c: 0.15,
                                            "positive_feedback": cascade}})
    lenient = evaluate(data, Context(options={"claims": {"survive": 0.7}}))
    strict = evaluate(data, Context(options={"claims": {"survive": 0.95}}))
    assert lenient["verdict"].iloc[0] == SUPPORTED and strict["verdict"].iloc[0] == NOT_SUPPORTED


def test_the_report_is_written_as_html_and_markdown_with_every_section(tmp_path):
    page = build_report(result_set(runs=40, with_timeseries=True, **TRUE), tmp_path)
    text = page.read_text()
    for title in ("What was run", "Survival", "Failure probability", "System energy over time",
                  "hysteresis", "Effect sizes", "claims, tested"):
        assert title in text
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert len(images) >= 5 and all(len(i) > 5000 for i in images)
    assert "http://" not in text and "https://" not in text, "self-contained: no external resource"
    md = (tmp_path / "report.md").read_text()
    for name in re.findall(r"\]\(([\w_]+\.png)\)", md):
        assert (tmp_path / name).stat().st_size > 5000
    assert "| claim |" in md


def test_sections_without_data_are_left_out(tmp_path):
    page = build_report(result_set(runs=20, mechanisms=("negative_feedback",)), tmp_path)
    text = page.read_text()
    assert "System energy over time" not in text  # no time series kept
    assert "Effect sizes" not in text  # nothing to compare with


@pytest.mark.parametrize("seed", [0, 1])
def test_the_report_is_reproducible_by_seed(tmp_path, seed):
    data = result_set(runs=30, **TRUE)
    a = evaluate(data, Context(seed=seed))
    b = evaluate(data, Context(seed=seed))
    assert a.equals(b)


def test_a_run_belongs_to_the_count_its_design_asked_for_even_if_it_failed_before_anyone_was_taken():
    summary = pd.DataFrame({"mechanism": ["negative_feedback"] * 2, "recruit.count": [6, 6],
                            "recruit.choice": ["random"] * 2, "recruited": [6, 0], "survived": [True, False]})
    assert with_roles(summary, {})[RECRUITED].tolist() == [6, 6]


def test_factor_levels_are_listed_in_numeric_order():
    assert _levels(pd.Series([0, 1, 10, 11, 2])) == "0, 1, 2, 10, 11"
    assert _levels(pd.Series(range(20)), shown=3) == "0, 1, 2, ..."
