"""The HTML report in a real headless browser: every figure loads, the claims table is there."""

from __future__ import annotations

import pytest
from browser import ARTIFACTS, page
from synthetic import result_set
from test_report import TRUE

from colony_abm.report import build_report
from colony_abm.report.analyses.claims import evaluate
from colony_abm.report.base import Context

pytestmark = pytest.mark.system

VERDICTS = {"supported", "not supported", "inconclusive", "not tested"}


def test_the_report_opens_offline_with_every_figure_and_the_claims_table(tmp_path):
    data = result_set(runs=30, with_timeseries=True, **TRUE)
    claims = evaluate(data, Context())
    report = build_report(data, tmp_path / "report")
    with page(tmp_path) as p:
        p.route("**/*", lambda route: route.abort() if not route.request.url.startswith(("file:", "data:"))
                else route.continue_())  # offline: anything from the network would fail
        p.goto(report.as_uri())
        images = p.eval_on_selector_all("img", "els => els.map(e => [e.complete, e.naturalWidth])")
        assert len(images) >= 5
        assert all(complete and width > 100 for complete, width in images)
        headers = p.eval_on_selector_all("h2", "els => els.map(e => e.textContent)")
        assert "The paper's claims, tested" in headers
        verdicts = p.eval_on_selector_all("td.supported, td.not-supported, td.inconclusive, td.not-tested",
                                          "els => els.map(e => e.textContent)")
        # each claim's verdict twice: in the claims table and in the notes that give its rule
        assert sorted(verdicts) == sorted(claims["verdict"].tolist() * 2)
        assert set(verdicts) <= VERDICTS
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        p.screenshot(path=str(ARTIFACTS / "report.png"), full_page=False)
    assert (ARTIFACTS / "report.png").stat().st_size > 10_000
