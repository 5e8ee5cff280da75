"""Replaying runs: for each design point and each failed run, the command that shows it again.

Every run of a store can be replayed from its scenario and seed
(:mod:`colony_abm.batch.replay`): ``colony-abm viz RESULTS --run N`` plays it
on the live page with its failure marked, ``colony-abm run --from-store
RESULTS --run N`` writes its tables and figures. ``N`` is the run's number
(the summary's ``run`` column); its key works too.

Two tables: one row per design point (its runs, its failures, and the
command replaying its first failed run, else its first run), and the failed
runs, earliest first within each point (at most ``max_failed`` rows, option
of the recipe; the viewer's picker lists them all).
"""

from __future__ import annotations

from typing import ClassVar

import pandas as pd

from colony_abm.batch.replay import viz_command
from colony_abm.report.base import Context, Section
from colony_abm.report.data import ResultSet

MAX_FAILED = 100


class Replay:
    """The commands that replay each design point and each failed run."""

    name: ClassVar[str] = "replay"
    title: ClassVar[str] = "Replaying runs"

    def applies(self, data: ResultSet) -> bool:
        return data.folder is not None and {"run", "key"} <= set(data.summary.columns)

    def run(self, data: ResultSet, context: Context) -> Section:
        s = data.summary
        factors = [f for f in data.manifest.get("factors", []) if f in s]
        limit = int(context.option(self.name, "max_failed", MAX_FAILED))
        failed = failed_runs(s, factors, data.folder)
        text = (f"Any run replays from its scenario and seed, identical to its row. "
                f"`colony-abm viz {data.folder}` opens a picker over all {len(s)} runs (filter by outcome, "
                f"failure kind and factor levels); `colony-abm viz {data.folder} --run N` opens run N; "
                f"`colony-abm run --from-store {data.folder} --run N` writes its tables and figures.")
        tables = [("Design points: the command replays the point's first failed run, else its first run",
                   design_points(s, factors, data.folder))]
        if len(failed):
            shown = failed.head(limit)
            more = f" (the first {limit} of {len(failed)})" if len(failed) > limit else ""
            tables.append((f"Failed runs{more}", shown))
        return Section(self.title, text, tables, results={"failed_runs": len(failed)})


def design_points(summary: pd.DataFrame, factors: list[str], folder) -> pd.DataFrame:
    """One row per design point: its factor values, runs, failures and a replay command."""
    rows = []
    groups = summary.groupby(factors, sort=False, dropna=False) if factors else [((), summary)]
    for values, runs in groups:
        values = values if isinstance(values, tuple) else (values,)
        dead = runs[~runs["survived"].astype(bool)]
        pick = (dead if len(dead) else runs).sort_values("run").iloc[0]
        rows.append({**dict(zip(factors, values, strict=True)), "runs": len(runs), "failed": len(dead),
                     "replay": viz_command(folder, int(pick["run"]))})
    return pd.DataFrame(rows)


def failed_runs(summary: pd.DataFrame, factors: list[str], folder) -> pd.DataFrame:
    """Every failed run: its number, factor values, replicate, failure time and kind, and its command."""
    dead = summary[~summary["survived"].astype(bool)].sort_values("run")
    columns = ["run", *factors, "replicate", "failure_time"]
    if "failure_kind" in dead:
        columns.append("failure_kind")
    out = dead[columns].reset_index(drop=True)
    out["replay"] = [viz_command(folder, int(n)) for n in out["run"]]
    return out
