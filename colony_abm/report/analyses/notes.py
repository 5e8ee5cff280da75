"""Notes: every claim's rule and the reason for its verdict, and the report's methods.

The claims section refers here. The notes are written from the same rules the
claims are computed by (``claims.RULES``) and from the claims section's rows,
so they cannot disagree with it. Power is written as the claims section writes
it (:mod:`colony_abm.report.verdicts`): only beside an undecided claim.
"""

from __future__ import annotations

from typing import ClassVar

import pandas as pd

from colony_abm.report.analyses.claims import RULES, Claims
from colony_abm.report.base import Context, Section
from colony_abm.report.data import ResultSet
from colony_abm.report.format import FLOOR
from colony_abm.report.verdicts import DETECTABLE

METHODS = (
    "Regressions of failure are Firth's penalised logistic regressions (profile penalised likelihood "
    "intervals, penalised likelihood ratio p-values): finite where a group never or always failed, and "
    "no standard error is ever 0.",
    f"p-values below {FLOOR:g} are written \"< 1e-4\".",
    "Power is shown only for an inconclusive claim, as the smallest effect detectable with 80 % power at the "
    "observed numbers of runs (arcsine approximation for proportions, Connor's for paired proportions, the "
    "normal one for means); a decided claim shows none. A claim the experiment has no data for is *not tested*.",
    "Energy curves: runs aligned on the recorder's time grid; a failed colony counts as 0 after its failure.",
    "Survival axes are zoomed to the data when every curve stays high; the caption then says where the axis starts.",
)


class Notes:
    """The rules behind the claims, with each verdict's reason (and, undecided, what was detectable)."""

    name: ClassVar[str] = "notes"
    title: ClassVar[str] = "Notes: the rules of the claims"
    reads_earlier: ClassVar[bool] = True  # the claims' section: a report with notes runs its analyses in turn

    def applies(self, data: ResultSet) -> bool:
        return True

    def run(self, data: ResultSet, context: Context) -> Section:
        options = {"survive": 0.8, "cascade_effect": 0.10} | context.options.get("claims", {})
        lines = [f"- **{title}.** {rule}" for title, rule in RULES.values()]
        lines.append("- Effects and thresholds in this report: "
                     + ", ".join(f"`{k}` = {v}" for k, v in options.items()) + ".")
        lines += [f"- {m}" for m in METHODS]
        section = Section(self.title, "\n".join(lines))
        claims = context.earlier.get(Claims.name)
        if claims is None:
            section.text += "\n\nThis report has no claims section, so no verdict to explain."
            return section
        rows = pd.DataFrame([{"claim": c.claim, "verdict": c.verdict, "rule": c.rule, DETECTABLE: c.shown_detectable,
                              "reason": c.reason} for c in claims.results["claims"]])
        section.tables.append(("Each verdict, its rule and its reason (undecided: what was detectable)", rows))
        return section
