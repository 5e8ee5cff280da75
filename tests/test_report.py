"""Reports: the claims table is computed from the data, and the report is written whole."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from synthetic import result_set

from colony_abm.report import build_report
from colony_abm.report.analyses.claims import INCONCLUSIVE, NOT_SUPPORTED, NOT_TESTED, SUPPORTED, evaluate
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


def test_a_claim_without_its_data_is_not_tested_and_says_why():
    data = result_set(mechanisms=("negative_feedback",), **{**TRUE, "cost_rho": None})
    table = evaluate(data, Context())
    row = table[table["claim"].str.contains("cascades")].iloc[0]
    assert row["verdict"] == NOT_TESTED and row["evidence"].startswith("no data")
    assert row["detectable (80 % power)"] == "-"
    assert _pick(verdicts(data), "Heterogeneous") == NOT_TESTED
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


# --- the report's visible defects, fixed -----------------------------------------------------------

def test_the_energy_curve_of_a_set_with_failed_runs_has_no_drop_to_zero_and_no_spike():
    from colony_abm.report.analyses.energy import EnergyOverTime

    data = result_set(runs=20, with_timeseries=True, p_fail={"negative_feedback": lambda k, c: 0.3,
                                                             "positive_feedback": lambda k, c: 0.5})
    failed = set(data.summary.loc[~data.summary["survived"], "key"]) & set(data.timeseries["key"])
    assert len(failed) > 10, "the set has failed runs with time series, each ending off the grid"
    from colony_abm.report.analyses.energy import aligned
    from colony_abm.report.analyses.energy import curve as mean_curve

    section = EnergyOverTime().run(data, Context(palette={}))
    grid = np.arange(0.0, 1800.0 + 1e-9, 30)
    s = data.summary
    for mechanism in ("negative_feedback", "positive_feedback"):  # the alignment, over a mechanism's runs
        runs = s[s["mechanism"] == mechanism]
        pooled = mean_curve(aligned(data.timeseries[data.timeseries["key"].isin(runs["key"])], runs))
        assert pooled["t"].to_numpy() == pytest.approx(grid), "only the common grid's times"
        assert pooled["mean"].min() > 10, "no time point held by a dying run alone"
        assert np.abs(np.diff(pooled["mean"])).max() < 6, "no spike"
        assert pooled["alive"].iloc[-1] < 1
    for curve in section.results["curves"].values():
        assert curve["t"].to_numpy() == pytest.approx(grid)
    assert any(curve["alive"].iloc[-1] < 1 for curve in section.results["curves"].values())
    # a curve per (slice, mechanism, number removed, choice): never pooled over the count
    assert {len(key) for key in section.results["curves"]} == {4}
    assert len({key[2] for key in section.results["curves"]}) == data.summary["recruited"].nunique()


def test_failed_runs_count_as_zero_after_their_failure_on_the_common_grid():
    from colony_abm.report.analyses.energy import aligned

    ts = pd.DataFrame({"key": ["a"] * 4 + ["b"] * 3, "t": [0, 10, 20, 30, 0, 10, 14.5],
                       "system_energy": [5.0, 6.0, 7.0, 8.0, 5.0, 2.0, 0.0]})
    summary = pd.DataFrame({"key": ["a", "b"], "survived": [True, False], "failure_time": [np.nan, 14.5]})
    wide = aligned(ts, summary)
    assert wide.index.tolist() == [0, 10, 20, 30]
    assert wide["b"].tolist() == [5.0, 2.0, 0.0, 0.0] and wide["a"].tolist() == [5.0, 6.0, 7.0, 8.0]


def test_survival_axes_are_zoomed_to_the_data_with_a_note():
    from colony_abm.report.analyses.survival import Survival

    data = result_set(runs=100, p_fail={"negative_feedback": lambda k, c: 0.03, "positive_feedback": lambda k, c: 0.05})
    section = Survival().run(data, Context(palette={}))
    for fig in section.figures:
        low, high = fig.figure.axes[0].get_ylim()
        assert 0.8 < low < 0.96 and high > 1.0
        assert "zoomed to the data" in fig.caption


def test_p_values_below_1e_4_are_written_so_everywhere():
    from colony_abm.report.format import format_p
    from colony_abm.report.render import _md_table

    assert [format_p(p) for p in (0.0, 3e-5, 0.00032, 0.0123, 0.5, float("nan"))] == [
        "< 1e-4", "< 1e-4", "0.00032", "0.012", "0.500", "-"]
    md = _md_table(pd.DataFrame({"p": [0.0, 0.2], "p (Holm)": [1e-9, 0.3], "x": [0.0, 1.0]}))
    assert "| < 1e-4 | < 1e-4 | 0 |" in md and "| 0.200 | 0.300 | 1 |" in md


def test_the_failure_regression_on_separated_groups_has_finite_estimates_and_no_zero_standard_error():
    from colony_abm.report.analyses.failure import FailureProbability

    section = FailureProbability().run(result_set(runs=30, **TRUE), Context(palette={}))
    fit = section.results["regression"]
    numbers = fit.table[["coef", "se", "lower", "upper", "p_value"]]
    assert np.isfinite(numbers.to_numpy()).all() and (fit.table["se"] > 0).all()
    table = dict(section.tables)[next(c for c, _ in section.tables if "Firth" in c)]
    assert (table["p"] > 0).all()
    assert fit.table["separated"].dtype == bool  # a separated term is flagged, its estimate not shown as an effect
    assert (table.loc[fit.table["separated"].to_numpy(), "95% interval"] == "-").all()


def test_the_notes_section_exists_and_states_every_rule_power_and_reason(tmp_path):
    from colony_abm.report.analyses.claims import RULES

    page = build_report(result_set(runs=20, **TRUE), tmp_path)
    text = page.read_text()
    assert "Notes: the rules of the claims" in text
    notes = text[text.index("Notes: the rules of the claims"):]
    for title, _ in RULES.values():
        assert title.split(":")[0] in notes
    assert "Each verdict, its rule and its reason (undecided: what was detectable)" in notes


def test_the_provenance_shows_the_mechanisms_parameters_and_the_calibration():
    from colony_abm.report.analyses.provenance import Provenance

    data = result_set(runs=4)
    data.manifest["calibration"] = {"paper": {"positive_feedback": {
        "parameter": "gamma", "value": 0.031, "baseline": 3.28, "achieved": 3.21}}}
    section = Provenance().run(data, Context())
    assert "base scenario's mechanism: `negative_feedback` with cost = 1, kappa = 0.25, lambda = 5.5" in section.text
    tables = dict(section.tables)
    mechanisms = tables["Mechanisms as run (every parameter, resolved)"].set_index("mechanism")["parameters"]
    assert "gamma = 0.05" in mechanisms["positive_feedback"] and "sigma = 0.05" in mechanisms["positive_feedback"]
    calibration = next(t for c, t in section.tables if c.startswith("Calibrated"))
    assert calibration.iloc[0].to_dict() == {"regime": "paper", "mechanism": "positive_feedback",
                                             "parameter": "gamma", "calibrated value": 0.031,
                                             "target baseline": 3.28, "achieved": 3.21, "within tolerance": "-"}


def test_a_level_given_as_a_table_shows_its_own_parameters():
    from colony_abm.report.analyses.provenance import mechanism_levels
    from colony_abm.report.data import ResultSet

    summary = pd.DataFrame({"mechanism": ['{"name": "positive_feedback", "params": {"gamma": 0.2}}'],
                            "survived": [True]})
    (row,) = mechanism_levels(ResultSet(summary)).to_dict("records")
    assert row["mechanism"] == "positive_feedback" and "gamma = 0.2" in row["parameters"]


def test_every_factor_of_a_users_experiment_gets_its_own_main_effect_section(tmp_path):
    from colony_abm.report.analyses.factors import MainEffects

    gammas = list(np.round(np.linspace(0.01, 0.3, 40), 4))
    data = result_set(runs=10, extra_factor=("mechanism.params.gamma", gammas))
    sections = MainEffects().run(data, Context())
    titles = [s.title for s in sections]
    assert titles == [f"Main effect of {f}" for f in ("mechanism", "recruit.choice", "recruit.count",
                                                      "mechanism.params.gamma")]
    gamma = sections[-1].results["table"]
    assert len(gamma) == 6 and gamma["runs"].sum() == len(data.summary)  # quantile bins, every run once
    assert "Wilson 95%" in gamma and "quantile bins" in sections[-1].text
    text = build_report(data, tmp_path).read_text()
    assert "Main effect of mechanism.params.gamma" in text


def test_the_calibration_table_says_which_values_reached_the_target():
    from colony_abm.report.analyses.provenance import calibration_table

    table = calibration_table({"gamma": {
        "positive_feedback": {"parameter": "kappa", "value": -0.55, "baseline": 2.89, "achieved": 3.04,
                              "reached": True},
        "positive_feedback_best_response": {"parameter": "kappa", "value": -0.08, "baseline": 2.89, "achieved": 3.2,
                                            "reached": False},
        "no_feedback": {"parameter": "kappa", "value": 0.1, "baseline": 2.89, "achieved": 2.9}}})
    assert table["within tolerance"].tolist() == ["yes", "no", "-"]


@pytest.mark.parametrize(("text", "message"), [
    ('title = 3\n', "recipe.title: must be a string, got int 3"),
    ('analyses = "failure"\n', "recipe.analyses: must be a list, got str 'failure'"),
    ('analyses = ["failure", 3]\n', r"recipe.analyses\[1\]: must be a string, got int 3"),
    ('analyses = ["failures"]\n', "recipe.analyses: unknown analysis 'failures'"),
    ('seed = "x"\n', "recipe.seed: must be an integer, got str 'x'"),
    ('options = {failure = 3}\n', "recipe.options.failure: must be a table, got int 3"),
    ('colour = "red"\n', r"recipe.colour: unknown key \(known here: title, analyses, seed, options, appendices\)"),
    ('[options.claims]\nrho_effect = 0.1\n', r"recipe.options.claims.rho_effect: no longer an option \(no analysis "
     r"reads it\); remove it$"),
])
def test_a_bad_recipe_is_one_line_naming_the_field(tmp_path, text, message):
    from colony_abm.errors import ScenarioError
    from colony_abm.report.recipe import load_recipe

    path = tmp_path / "recipe.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match="^" + message):
        load_recipe(path)


@pytest.mark.parametrize("key", ["survival_effect", "robots_effect", "rho_effect"])
def test_a_recipe_naming_a_removed_option_is_refused_in_one_line_exit_2(tmp_path, capsys, key):
    from colony_abm.commands.main import main

    recipe = tmp_path / "recipe.toml"
    recipe.write_text(f'analyses = ["claims"]\n[options.claims]\nsurvive = 0.8\n{key} = 0.1\n')
    (tmp_path / "results").mkdir()
    assert main(["report", str(tmp_path / "results"), "--recipe", str(recipe)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"recipe.options.claims.{key}: no longer an option (no analysis reads it); remove it")
    assert len(err.splitlines()) == 1


def test_a_recipe_without_analyses_runs_every_one_in_the_registrys_order(tmp_path):
    from colony_abm.report.analyses import DEFAULT_ORDER
    from colony_abm.report.recipe import load_recipe

    path = tmp_path / "recipe.toml"
    path.write_text('title = "Mine"\nseed = 4\n[options.claims]\nsurvive = 0.7\n')
    recipe = load_recipe(path)
    assert (recipe.title, recipe.analyses, recipe.seed) == ("Mine", tuple(DEFAULT_ORDER), 4)
    assert recipe.options == {"claims": {"survive": 0.7}}


def test_the_survival_figures_are_small_multiples_with_one_legend_outside_the_axes():
    """Never pooled over the count removed: a panel per (slice, count); one figure legend, no axes' own."""
    from colony_abm.report.analyses.survival import Survival

    data = result_set(runs=6, **TRUE)
    section = Survival().run(data, Context(palette={"negative_feedback": "C0", "positive_feedback": "C1"}))
    main = section.figures[0]
    assert main.name == "survival_by_mechanism"
    assert len(main.figure.axes) == data.summary[RECRUITED].nunique()  # one slice: a panel per count
    for fig in section.figures:
        assert len(fig.figure.legends) == 1 and all(ax.get_legend() is None for ax in fig.figure.axes)


def test_the_energy_figure_has_a_panel_per_count_and_one_legend_outside_the_axes():
    from colony_abm.report.analyses.energy import EnergyOverTime

    data = result_set(runs=4, with_timeseries=True, **TRUE)
    (fig,) = EnergyOverTime().run(data, Context()).figures
    assert len(fig.figure.axes) == data.summary[RECRUITED].nunique()
    assert len(fig.figure.legends) == 1 and all(ax.get_legend() is None for ax in fig.figure.axes)
