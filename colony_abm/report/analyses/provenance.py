"""What was run: experiment, factors, replicates, seeds, versions, run time, failed runs, mechanisms.

The mechanisms' parameters are shown resolved: the base scenario's mechanism
with its parameters, and each level of a ``mechanism`` factor with every
parameter it ran with (a level named by a mechanism runs that mechanism's
registered defaults; a table level, those defaults updated by its params).
Calibrated values, when the store's manifest has a ``calibration`` entry, are
listed per regime and mechanism with the baseline they were tuned to reach.
"""

from __future__ import annotations

import json
import math
from typing import Any, ClassVar

import pandas as pd

from colony_abm.errors import ScenarioError
from colony_abm.report.base import Context, Section
from colony_abm.report.data import LEVEL, ResultSet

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
        mechanism = base.get("mechanism") or {}
        if mechanism:
            lines.append(f"- base scenario's mechanism: `{mechanism.get('name', '?')}` with "
                         + _params_text(resolved(mechanism.get("name", "?"), mechanism.get("params") or {})))
        tables = [("Factors", levels)] if len(levels) else []
        params = mechanism_levels(data)
        if len(params):
            tables.append(("Mechanisms as run (every parameter, resolved)", params))
        calibration = calibration_table(m.get("calibration") or {})
        if len(calibration):
            tables.append(("Calibrated parameters (each tuned to negative feedback's no-removal baseline)",
                           calibration))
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


def resolved(name: str, params: dict[str, Any]) -> dict[str, Any]:
    """Every parameter mechanism ``name`` runs with: its registered defaults updated by ``params``."""
    from colony_abm.mechanisms import registry

    try:
        mechanism = registry.build(name, params)
    except ScenarioError:
        return dict(params)  # a mechanism this installation does not know: what the level gave
    return registry.settings(mechanism)


def _params_text(params: dict[str, Any]) -> str:
    shown = [f"{k} = {v:g}" if isinstance(v, float) and not math.isnan(v) else f"{k} = {v}"
             for k, v in params.items()]
    return ", ".join(shown) if shown else "no parameters"


def mechanism_levels(data: ResultSet) -> pd.DataFrame:
    """One row per level of the mechanism factor: its name and every parameter it ran with."""
    if LEVEL not in data.summary:
        return pd.DataFrame()
    rows = []
    for level in sorted(data.summary[LEVEL].dropna().unique()):
        try:
            spec = json.loads(level) if level.startswith("{") else {"name": level}
        except ValueError:
            spec = {"name": level}
        name = str(spec.get("name", level))
        rows.append({"mechanism": name, "parameters": _params_text(resolved(name, spec.get("params") or {}))})
    return pd.DataFrame(rows)


def calibration_table(calibration: dict[str, Any]) -> pd.DataFrame:
    """The manifest's calibration, one row per (regime, mechanism)."""
    rows = [{"regime": regime, "mechanism": mech, "parameter": entry.get("parameter"),
             "calibrated value": entry.get("value"), "target baseline": entry.get("baseline"),
             "achieved": entry.get("achieved"), "within tolerance": _reached(entry.get("reached"))}
            for regime, by_mech in calibration.items() for mech, entry in (by_mech or {}).items()]
    return pd.DataFrame(rows)


def _reached(flag: Any) -> str:
    """yes / no for the manifest's ``reached`` flag, - where an older manifest has none."""
    return "-" if flag is None else "yes" if flag else "no"
