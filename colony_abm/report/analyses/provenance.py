"""What was run: experiment, factors, replicates, seeds, versions, run time, failed runs."""

from __future__ import annotations

from typing import ClassVar

import pandas as pd

from colony_abm.report.base import Context, Section
from colony_abm.report.data import ResultSet

IDENTITY = {"run", "key", "replicate", "seed"}


class Provenance:
    """The experiment's identity and its run accounting."""

    name: ClassVar[str] = "provenance"
    title: ClassVar[str] = "What was run"

    def applies(self, data: ResultSet) -> bool:
        return True

    def run(self, data: ResultSet, context: Context) -> Section:
        m = data.manifest
        s = data.summary
        factors = list(m.get("factors", []))
        levels = pd.DataFrame([
            {"factor": f, "levels": s[f].nunique() if f in s else "?",
             "values": _levels(s[f]) if f in s else ""}
            for f in factors])
        failed = len(data.errors)
        lines = [
            f"- experiment: **{m.get('experiment', 'unnamed')}** ({m.get('design', 'grid')} design)",
            f"- runs finished: **{len(s)}**" + (f" of {m['runs']} planned" if "runs" in m else ""),
            f"- runs that raised: **{failed}**" + (" (listed below)" if failed else ""),
            f"- replicates per design point: {m.get('replicates', '?')}; root seed {m.get('seed', '?')} "
            "(each run's seed is derived from the root seed and its key)",
            f"- mechanisms: {', '.join(data.mechanisms)}",
        ]
        if "wall_seconds" in m:
            lines.append(f"- run time: {m['wall_seconds']:.0f} s")
        versions = m.get("versions") or {}
        if versions:
            lines.append("- versions: " + ", ".join(f"{k} {v}" for k, v in sorted(versions.items())))
        base = m.get("base_scenario") or {}
        if base:
            lines.append(f"- base scenario: `{base.get('name', '?')}` (N = {base.get('robots', {}).get('count')}, "
                         f"horizon {base.get('time', {}).get('horizon')} s)")
        tables = [("Factors", levels)] if len(levels) else []
        if failed:
            tables.append(("Runs that raised", data.errors[["key", "error"]].head(20)))
        return Section(self.title, "\n".join(lines), tables)


def _levels(column: pd.Series, shown: int = 12) -> str:
    """The first ``shown`` distinct values of a factor, in numeric order when they are numbers."""
    values = column.dropna().unique()
    try:
        ordered = sorted(values)
    except TypeError:
        ordered = sorted(values, key=str)
    text = ", ".join(map(str, ordered[:shown]))
    return text + (", ..." if len(ordered) > shown else "")
