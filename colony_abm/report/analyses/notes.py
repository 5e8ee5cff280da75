"""Notes: every claim's rule, its power and the reason for its verdict, and the report's methods.

The claims section refers here. The notes are written from the same rules the
claims are computed by (``claims.RULES``) and from the claims section's rows,
so they cannot disagree with it.
"""

from __future__ import annotations

from typing import ClassVar

import pandas as pd

from colony_abm.report.analyses.claims import RULES, Claims
from colony_abm.report.base import Context, Section
from colony_abm.report.data import ResultSet
from colony_abm.report.format import FLOOR, format_power

METHODS = (
    "Regressions of failure are Firth's penalised logistic regressions (profile penalised likelihood "
    "intervals, penalised likelihood ratio p-values): finite where a group never or always failed, and "
    "no standard error is ever 0.",
    f"p-values below {FLOOR:g} are written \"< 1e-4\".",
    "Power is computed at the observed numbers of runs against the stated effect (arcsine approximation for "
    "proportions, Connor's for paired proportions, the normal one for means); the detectable effect is the "
    "smallest one with 80% power.",
    "Energy curves: runs aligned on the recorder's time grid; a failed colony counts as 0 after its failure.",
    "Survival axes are zoomed to the data when every curve stays high; the caption then says where the axis starts.",
)


class Notes:
    """The rules behind the claims, with each verdict's power and reason."""

    name: ClassVar[str] = "notes"
    title: ClassVar[str] = "Notes: the rules of the claims"

    def applies(self, data: ResultSet) -> bool:
        return True

    def run(self, data: ResultSet, context: Context) -> Section:
        options = {"survive": 0.8, "survival_effect": 0.1, "cascade_effect": 0.10, "robots_effect": 0.25,
                   "rho_effect": 0.1} | context.options.get("claims", {})
        lines = [f"- **{title}.** {rule}" for title, rule in RULES.values()]
        lines.append("- Effects and thresholds in this report: "
                     + ", ".join(f"`{k}` = {v}" for k, v in options.items()) + ".")
        lines += [f"- {m}" for m in METHODS]
        section = Section(self.title, "\n".join(lines))
        claims = context.earlier.get(Claims.name)
        if claims is None:
            section.text += "\n\nThis report has no claims section, so no verdict to explain."
            return section
        rows = pd.DataFrame([{"claim": c.claim, "verdict": c.verdict, "rule": c.rule, "power": format_power(c.power),
                              "reason": c.reason} for c in claims.results["claims"]])
        section.tables.append(("Each verdict, its rule, its power and its reason", rows))
        return section
