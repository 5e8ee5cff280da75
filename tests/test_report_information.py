"""The information section: paired differences from the broadcast, verdicts at the margin, the tolerance."""

from __future__ import annotations

import numpy as np
import pandas as pd

from colony_abm.report.analyses.information import InformationTolerance, conditions, paired_differences, tolerance
from colony_abm.report.base import Context
from colony_abm.report.data import ResultSet

REGIMES = {"broadcast": {"overrides": {"information.model": "broadcast"}},
           "delayed_30": {"overrides": {"information.model": "delayed", "information.latency": 30.0}},
           "delayed_300": {"overrides": {"information.model": "delayed", "information.latency": 300.0}},
           "local_5": {"overrides": {"information.model": "local", "information.radius": 5.0}}}


def summary(failures: dict[tuple[str, int], int], runs: int = 100) -> pd.DataFrame:
    """negative_feedback runs; in each (regime, removal) the first ``failures`` replicates fail."""
    rows = []
    for regime in REGIMES:
        for k in (0, 6):
            for r in range(runs):
                rows.append({"mechanism": "negative_feedback", "regime": regime, "recruit.count": k, "replicate": r,
                             "survived": r >= failures.get((regime, k), 0)})
    return pd.DataFrame(rows)


def test_the_regimes_are_read_from_the_manifest():
    where = conditions({"regimes": REGIMES}).set_index("regime")
    assert where.loc["delayed_300", "latency_s"] == 300.0 and where.loc["local_5", "radius_m"] == 5.0
    assert np.isnan(where.loc["broadcast", "latency_s"]) and where.loc["local_5", "theta"] == "beacon"


def test_a_regime_that_fails_far_more_often_cascades_and_one_that_fails_alike_holds():
    s = summary({("broadcast", 6): 2, ("delayed_30", 6): 2, ("delayed_300", 6): 40, ("local_5", 6): 8})
    diffs = paired_differences(ResultSet(s).summary, margin=0.10).set_index(["regime", "recruited"])
    assert diffs.loc[("delayed_30", 6), "verdict"] == "holds" and diffs.loc[("delayed_30", 6), "difference"] == 0
    assert diffs.loc[("delayed_300", 6), "verdict"] == "cascades"
    assert diffs.loc[("delayed_300", 6), "lower"] > 0.10  # 0.38 more failures, paired
    assert diffs.loc[("local_5", 6), "verdict"] in ("worse", "undecided")  # 0.06 more: not placed by 100 pairs
    assert diffs.loc[("delayed_30", 0), "verdict"] == "-"  # controls get no verdict on a removal
    found = tolerance(diffs.reset_index(), conditions({"regimes": REGIMES}))
    assert found["latency"] == {"tolerated": 30.0, "broken": 300.0}
    assert found["radius"]["broken"] is None


def test_the_section_quotes_the_rule_the_answer_and_the_intervals():
    s = summary({("delayed_300", 6): 40, ("delayed_300", 0): 30})
    data = ResultSet(s, manifest={"regimes": REGIMES})
    analysis = InformationTolerance()
    assert analysis.applies(data)
    section = analysis.run(data, Context())
    assert "**Rule (stated before the data).**" in section.text and "**Power.**" in section.text
    assert "cascades first at 300 s" in section.text and "holds at latencies up to 30 s" in section.text
    assert "delayed_300, 6 removed: difference +0.400 [" in section.text
    assert "negative_feedback under delayed_300" in section.text  # the controls fail too: the information's doing
    assert not InformationTolerance().applies(ResultSet(s.assign(regime="broadcast"), manifest={}))
    (figure,) = section.figures
    assert len(figure.figure.legends) == 1 and all(ax.get_legend() is None for ax in figure.figure.axes)
    diffs = section.results["differences"]
    assert (diffs["verdict"] != "undecided").any()
    assert diffs.loc[diffs["verdict"] != "undecided", "detectable (80% power)"].isna().all(), \
        "power only beside an undecided verdict"


def test_the_answer_reads_plainly_when_no_setting_holds_or_cascades():
    from colony_abm.report.analyses.information import _answer

    words = ("latency", "latencies", "up to")
    assert _answer(words, "s", {"tolerated": 30.0, "broken": 300.0}) == (
        "every removal holds at latencies up to 30 s, and cascades first at 300 s")
    assert _answer(words, "s", {"tolerated": None, "broken": None}) == (
        "at no latency run does every removal hold (the mildest is already undecided or worse), "
        "and no latency run cascades")
