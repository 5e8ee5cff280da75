"""The claims are refutable: a known cascade is called supported, its absence not supported.

Power is shown only beside an undecided claim (the smallest effect detectable with 80 % power); a
claim with no data is "not tested".
"""

from __future__ import annotations

import numpy as np
from synthetic import result_set

from colony_abm.report.analyses.claims import INCONCLUSIVE, NOT_SUPPORTED, NOT_TESTED, SUPPORTED, evaluate
from colony_abm.report.base import Context

BOTH = ("negative_feedback", "positive_feedback", "positive_feedback_best_response")


def cascade_rows(data) -> dict[str, dict]:
    table = evaluate(data, Context(seed=0))
    rows = table[table["claim"].str.contains("cascades")]
    return {claim: row for claim, row in zip(rows["claim"], rows.to_dict("records"), strict=True)}


def known_cascade(**extra):
    """Best response cascades (coordination failures) where theory allows it (regime "gamma"; the
    threshold variant ignores n, so theory excludes it there); in "paper" every failure is a
    capacity failure, as theory says."""
    def p_fail(mech):
        def p(k, choice, regime):
            if regime == "gamma" and mech == "positive_feedback_best_response" and choice == "foragers_first":
                return min(1.0, 0.08 * k)
            return 0.15 if k >= 9 else 0.0
        return p

    def kind(mech, k, choice, regime):
        cascading = regime == "gamma" and mech == "positive_feedback_best_response" and k < 9
        return "coordination" if cascading else "capacity"

    return result_set(runs=24, mechanisms=BOTH, regimes=("paper", "gamma"), recruited=(0, 3, 6, 9),
                      p_fail={m: p_fail(m) for m in BOTH}, kind=kind,
                      cascade_possible=lambda mech, regime: regime == "gamma" and mech == BOTH[2], **extra)


def test_a_known_cascade_is_supported_and_its_absence_is_not():
    rows = cascade_rows(known_cascade())
    assert len(rows) == 4, "one row per regime and per positive variant, never pooled"
    by = {(r.split(" cascades")[0], "gamma" in r): row for r, row in rows.items()}
    assert by[("positive_feedback_best_response", True)]["verdict"] == SUPPORTED
    assert by[("positive_feedback", True)]["verdict"] == NOT_SUPPORTED
    assert "expected not supported, as found" in by[("positive_feedback", True)]["evidence"]
    assert by[("positive_feedback_best_response", False)]["verdict"] == NOT_SUPPORTED
    assert by[("positive_feedback", False)]["verdict"] == NOT_SUPPORTED
    cascade = by[("positive_feedback_best_response", True)]
    assert "coordination failure" in cascade["statistic"] and "paired" in cascade["statistic"]
    assert "theory allows a cascade: expected supported, as found" in cascade["evidence"]
    assert "McNemar" in cascade["evidence"] and "Firth log-OR" in cascade["evidence"]
    absent = by[("positive_feedback_best_response", False)]
    assert "theory excludes a cascade: expected not supported, as found" in absent["evidence"]
    assert absent["detectable (80 % power)"] == "-", "a decided claim shows no power"
    assert "power" not in absent["evidence"]
    assert "equivalence rule (margin 0.1)" in absent["rule"]


def test_capacity_failures_are_not_counted_as_a_cascade():
    """In "paper" both mechanisms fail at 9 recruited, all by capacity: no excess of coordination."""
    rows = cascade_rows(known_cascade())
    paper = next(row for claim, row in rows.items() if "regime=paper" in claim)
    assert paper["estimate"] == 0 and paper["verdict"] == NOT_SUPPORTED


def test_without_failure_attribution_every_failure_after_the_removal_counts_and_the_claim_says_so():
    cascade = {"negative_feedback": lambda k, c: 0.0, "positive_feedback": lambda k, c: min(1.0, 0.1 * k)}
    rows = cascade_rows(result_set(runs=24, p_fail=cascade))
    (row,) = rows.values()
    assert row["verdict"] == SUPPORTED and "failure after the recruitment" in row["statistic"]
    rows = cascade_rows(result_set(runs=24, p_fail={m: (lambda k, c: 0.1) for m in cascade}))
    (row,) = rows.values()
    assert row["verdict"] == NOT_SUPPORTED  # the same draws (common random numbers): no excess at all


def test_pre_removal_failures_are_left_out():
    def kind(mech, k, choice, regime):
        return "pre_removal" if mech == "negative_feedback" else "coordination"

    data = result_set(runs=24, p_fail={"negative_feedback": lambda k, c: 0.3, "positive_feedback": lambda k, c: 0.3},
                      kind=kind)
    (row,) = cascade_rows(data).values()
    assert "pre-removal failures left out" in row["evidence"]


def test_unpaired_runs_use_the_independent_interval_and_fishers_test():
    data = result_set(runs=24, p_fail={"negative_feedback": lambda k, c: 0.0,
                                       "positive_feedback": lambda k, c: min(1.0, 0.1 * k)})
    data.summary["seed"] = np.arange(len(data.summary))  # no common random numbers
    (row,) = cascade_rows(data).values()
    assert row["verdict"] == SUPPORTED and "Fisher" in row["evidence"] and "paired" not in row["statistic"]


def test_an_inconclusive_cascade_states_its_power():
    data = result_set(runs=3, recruited=(0, 6), p_fail={"negative_feedback": lambda k, c: 0.0,
                                                         "positive_feedback": lambda k, c: 0.3})
    (row,) = cascade_rows(data).values()
    assert row["verdict"] == INCONCLUSIVE
    assert "decides neither way" in row["evidence"]
    assert "smallest effect detectable with 80 % power" in row["evidence"]
    assert 0.1 < float(row["detectable (80 % power)"]) <= 1  # 9 pairs detect only a large excess


def test_compensation_is_measured_against_no_removal_controls_not_by_the_share():
    """A mechanism that keeps the control's rate per remaining robot (E = 0) does not compensate,
    although its share of robots foraging after the removal is the control's."""
    data = result_set(runs=24, compensation={"negative_feedback": 0.6, "positive_feedback": 0.0})
    table = evaluate(data, Context())
    rows = dict(zip(table["claim"], table["verdict"], strict=True))
    assert rows["Negative feedback compensates: the remaining robots forage more than they would have"] == SUPPORTED
    assert rows["positive_feedback: the remaining robots forage less than they would have"] in (
        INCONCLUSIVE, NOT_SUPPORTED)
    data = result_set(runs=24, recruited=(3, 6), compensation={"negative_feedback": 0.6})
    row = evaluate(data, Context()).set_index("claim").filter(like="compensates", axis=0).iloc[0]
    assert row["verdict"] == NOT_TESTED and "no no-removal controls" in row["evidence"]


def test_a_report_of_regimes_never_pools_them(tmp_path):
    from colony_abm.report import build_report

    page = build_report(known_cascade(with_timeseries=True), tmp_path)
    text = page.read_text()
    for slice_ in ("regime=paper", "regime=gamma"):
        assert f"Log-rank tests between mechanisms (Holm-adjusted), {slice_}" in text
        assert f"cascades: more failures than negative feedback after removals [{slice_}]" in text
    assert "Main effect of regime" in text


def test_the_cascade_row_gives_the_share_of_failures_attributed_to_coordination():
    rows = cascade_rows(known_cascade())
    row = next(r for c, r in rows.items() if c.startswith("positive_feedback_best_response") and "gamma" in c)
    share = row["evidence"].split("failures attributed to coordination: ")[1]
    assert share.startswith("positive_feedback_best_response ") and ", negative feedback 0/" in share


def test_the_claims_section_shows_each_cascade_rows_model_with_no_zero_standard_error():
    from colony_abm.report.analyses.claims import Claims

    section = Claims().run(known_cascade(), Context())
    models = dict(section.tables)[next(c for c, _ in section.tables if "mechanism x count" in c)]
    assert models["claim"].nunique() == 4 and set(models["term"]) == {"intercept", "positive", "count",
                                                                      "positive:count"}
    assert (models["se"] > 0).all() and models["coef"].notna().all()


def test_only_an_undecided_claim_shows_power_and_one_without_data_is_not_tested():
    """Every section that prints claims writes them by one rule (report/verdicts.py)."""
    data = result_set(runs=20, p_fail={"negative_feedback": lambda k, c: 0.0, "positive_feedback": lambda k, c: 0.2},
                      gap=0.0, cost_rho=None)
    table = evaluate(data, Context(seed=0))
    assert {SUPPORTED, INCONCLUSIVE, NOT_TESTED} <= set(table["verdict"])
    for row in table.to_dict("records"):
        shown = row["detectable (80 % power)"]
        assert (shown != "-") == (row["verdict"] == INCONCLUSIVE), row
        if row["verdict"] != INCONCLUSIVE:
            assert "power" not in row["evidence"], row
    heterogeneity = table[table["claim"].str.startswith("Heterogeneous")].iloc[0]
    assert heterogeneity["verdict"] == NOT_TESTED and heterogeneity["evidence"].startswith("no data")
    assert "inconclusive" not in heterogeneity["evidence"]


def test_a_cascade_rows_log_odds_from_separation_is_flagged_not_printed_as_an_effect():
    """Negative feedback never fails: the Firth log-OR exists only by the penalty."""
    from colony_abm.report.analyses.claims import Claims

    data = result_set(runs=24, p_fail={"negative_feedback": lambda k, c: 0.0,
                                       "positive_feedback": lambda k, c: min(1.0, 0.1 * k)})
    (row,) = cascade_rows(data).values()
    assert "Firth log-OR: from separation" in row["evidence"]
    assert "Firth log-OR at the mean count" not in row["evidence"]
    models = dict(Claims().run(data, Context()).tables)
    terms = next(t for c, t in models.items() if "mechanism x count" in c).set_index("term")
    assert terms.loc["positive", "coef"].startswith("separation") and terms.loc["positive", "95% interval"] == "-"


def two_tunings():
    """Negative feedback's calibrated runs are its viable ones (the calibration's reference); positive
    feedback's two tunings differ."""
    import pandas as pd

    from colony_abm.report import ResultSet

    one = result_set(runs=20, p_fail={"negative_feedback": lambda k, c: 0.0, "positive_feedback": lambda k, c: 0.2})
    s = one.summary.drop(columns=["slice", "mechanism_level"])
    s["mechanism_params"] = s["mechanism"].map({"negative_feedback": "lambda=5.5", "positive_feedback": "kappa=0"})
    calibrated = s.assign(tuning="calibrated")
    calibrated.loc[calibrated["mechanism"] == "positive_feedback", "mechanism_params"] = "kappa=0.3"
    data = ResultSet(pd.concat([s.assign(tuning="viable"), calibrated], ignore_index=True), manifest=one.manifest)
    return one, data


def test_slices_holding_the_same_runs_make_one_claim_and_one_row():
    from colony_abm.report.analyses.failure import FailureProbability
    from colony_abm.report.data import distinct_runs

    one, data = two_tunings()
    table = evaluate(data, Context(seed=0))
    survives = table[table["claim"].str.startswith("Negative feedback survives")]
    assert list(survives["claim"]) == ["Negative feedback survives the loss of half the robots "
                                       "[tuning=viable; the same runs as tuning=calibrated]"]
    assert table["claim"].str.contains("cascades").sum() == 2  # positive feedback differs between tunings
    once = distinct_runs(data.summary)
    assert (once["mechanism"] == "negative_feedback").sum() == len(distinct_runs(one.summary)) // 2
    caption, cells = FailureProbability().run(data, Context()).tables[0]
    shown = cells[cells["mechanism"] == "negative_feedback"]
    assert set(shown["slice"]) == {"tuning=viable"} and len(shown) == 2  # one row per choice
    assert "negative_feedback in tuning=calibrated (the runs of tuning=viable)" in caption
