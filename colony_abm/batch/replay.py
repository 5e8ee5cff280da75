"""A stored run, rebuilt: from a store and a run's key to its scenario, its seed and its outcome again.

The worker ran each run as ``simulate(scenario, seed)`` with

    scenario = base.replace(plan.overrides(base, factors))   (recording.timeseries = the store keeps them)
    seed     = seeds.run_seed(root seed, seeds.seed_key(factors, replicate, common random numbers))

and every piece is in the store: the base scenario, the root seed, the common
random numbers, the regimes' overrides and the calibrated values in its
manifest; the factor values and the replicate in the run's key (JSON, the
values exactly as the design gave them, not the summary's flattened cells).
:func:`rebuild` puts them back together the same way, and refuses (one line)
a run whose seed does not come out as the stored one. :func:`summary_row`
builds the row the worker would have stored, :func:`differences` compares it
with the stored row column by column: a replay is the stored run only when
the list is empty.

A run is named by its key or by its ``run`` number (its position in the
design, the summary's ``run`` column), which is shorter to type.
"""

from __future__ import annotations

import json
import math
import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.batch import design, seeds
from colony_abm.batch.experiment import Output, Run
from colony_abm.batch.regimes import Plan
from colony_abm.batch.store import Store
from colony_abm.batch.worker import flat, kept_timeseries
from colony_abm.config import Scenario, load
from colony_abm.errors import ScenarioError
from colony_abm.runs.simulation import RunResult
from colony_abm.runs.simulation import run as simulate


@dataclass(frozen=True)
class StoredRun:
    """One stored run: its key, its row in the summary, and the scenario and seed that replay it."""

    key: str
    row: dict[str, Any]
    factors: dict[str, Any]
    replicate: int
    scenario: Scenario
    seed: int

    @property
    def index(self) -> int:
        """The run's position in the design (the summary's ``run`` column)."""
        return int(self.row["run"])

    @property
    def failure_time(self) -> float | None:
        """When the stored run failed (None if it survived)."""
        value = self.row.get("failure_time")
        return None if value is None or _missing(value) else float(value)

    @property
    def failure_kind(self) -> str | None:
        """The stored attribution of the failure (None for a store without it, or a survivor)."""
        kind = self.row.get("failure_kind")
        return None if kind is None or _missing(kind) or kind == "survived" else str(kind)

    @property
    def recruitment_times(self) -> list[float]:
        """The stored recruitment instants (``recruitment{i}_time``)."""
        times = [float(v) for k, v in sorted(self.row.items()) if k.startswith("recruitment")
                 and k.endswith("_time") and k[len("recruitment"):-len("_time")].isdigit() and not _missing(v)]
        return sorted(times)

    def replay(self) -> RunResult:
        """The run again, as the worker ran it."""
        return simulate(self.scenario, seed=self.seed)


def viz_command(results: str | Path, run: int | str) -> str:
    """The command that replays ``run`` of the store ``results`` on the live page (shell-quoted)."""
    return f"colony-abm viz {shlex.quote(str(results))} --run {shlex.quote(str(run))}"


def run_command(results: str | Path, run: int | str) -> str:
    """The command that writes ``run``'s tables and figures (``colony-abm run --from-store``)."""
    return f"colony-abm run --from-store {shlex.quote(str(results))} --run {shlex.quote(str(run))}"


def find(store: Store, run: str | int, summary: pd.DataFrame | None = None) -> StoredRun:
    """The stored run named by ``run`` (its key, or its run number); one line if there is none."""
    table = store.summary() if summary is None else summary
    text = str(run).strip()
    by_number = text.lstrip("-").isdigit()
    rows = table[table["run"] == int(text)] if by_number else table[table["key"] == _canonical(text)]
    if rows.empty:
        raise ScenarioError(f"--run: {store.folder} holds no finished run {text} "
                            f"(give a run number, 0..{store.manifest.get('runs', 1) - 1}, or a key "
                            f"from the summary's key column)")
    return rebuild(store, rows.iloc[0].to_dict())


def rebuild(store: Store, row: dict[str, Any]) -> StoredRun:
    """The scenario and seed of the run of summary ``row``, exactly as the worker built them."""
    manifest = store.manifest
    named = json.loads(row["key"])
    replicate = int(named.pop(seeds.REPLICATE))
    plan = plan_of(manifest)
    base = base_of(manifest)
    # a tuning's key also names its trial (colony_abm.tune): the scenario is set by the searched parameters
    given = {k: v for k, v in named.items() if k in manifest.get("factors", [])} if "tuning" in manifest else named
    scenario = base.replace(plan.overrides(base, given))
    keep = has_timeseries(store)
    if scenario.recording.timeseries != keep:
        scenario = scenario.replace({"recording.timeseries": keep})
    common = manifest.get("common_random_numbers", [])
    seed = seeds.run_seed(int(manifest["seed"]), seeds.seed_key(named, replicate, common))
    if seed != int(row["seed"]):
        raise ScenarioError(f"--run: the seed of run {row['run']} does not follow from the store's root seed "
                            f"and its key ({seed} computed, {row['seed']} stored): the store was not "
                            f"written by this version of colony_abm")
    return StoredRun(row["key"], row, named, replicate, scenario, seed)


def base_of(manifest: dict[str, Any]) -> Scenario:
    """The experiment's base scenario, from the manifest."""
    return load(manifest["base_scenario"])


def plan_of(manifest: dict[str, Any]) -> Plan:
    """The regimes' overrides, the calibrated and the viability values, from the manifest."""
    regimes = {name: spec["overrides"] for name, spec in (manifest.get("regimes") or {}).items()}
    return Plan(regimes, manifest.get("calibration"), manifest.get("viability"))


def has_timeseries(store: Store) -> bool:
    """Whether the store keeps the runs' timeseries: its manifest's rule, or (older stores) rows in a part."""
    rule = store.manifest.get("output")
    if rule is not None:
        return Output(rule["timeseries"], int(rule["every"])).keeps_timeseries()
    return any(p.get("timeseries_rows", 0) for p in store.manifest.get("parts", []))


LABELS = ("role",)  # what a tuning's row says of its run (colony_abm.tune), not an outcome: kept as stored


def summary_row(run: StoredRun, result: RunResult) -> dict[str, Any]:
    """The row the worker would store for ``result``: identity, factor cells, the flat summary."""
    row: dict[str, Any] = {"run": run.index, "key": run.key, "replicate": run.replicate, "seed": run.seed}
    row.update({name: design.column_value(value) for name, value in run.factors.items()})
    row.update({name: run.row[name] for name in LABELS if name in run.row})
    row.update(flat(result.summary))
    return row


def differences(stored: dict[str, Any], replayed: dict[str, Any]) -> list[str]:
    """The columns where the replay's row is not the stored row ("name: stored != replayed").

    A column the stored table has but this run left empty (NaN: another run's
    recruitment column, say) must be missing or NaN in the replay too.
    """
    out = []
    for name in sorted(set(stored) | set(replayed)):
        a, b = stored.get(name, math.nan), replayed.get(name, math.nan)
        if not _same(a, b):
            out.append(f"{name}: {a!r} != {b!r}")
    return out


def as_stored(row: dict[str, Any], summary: pd.DataFrame) -> pd.DataFrame:
    """``row`` as a one-row table with the stored summary's columns and types (for hashing)."""
    frame = pd.DataFrame([row]).reindex(columns=summary.columns)
    return frame.astype(summary.dtypes.to_dict())


def output_of(store: Store, stored: pd.DataFrame) -> Output:
    """What the store kept of each run's timeseries: the manifest's rule, or (older stores) read off ``stored``.

    ``stored`` is one run's stored timeseries; without a rule in the manifest,
    its first two rows give the decimation (1: every step).
    """
    rule = store.manifest.get("output")
    if rule is not None:
        return Output(rule["timeseries"], int(rule["every"]))
    if len(stored) < 2:
        return Output("all" if len(stored) else "none")
    k = stored["t"].to_numpy()[:2] / base_of(store.manifest).time.dt
    every = round(float(k[1] - k[0]))
    return Output("decimated", every) if every > 1 else Output("all")


def stored_timeseries(store: Store, run: StoredRun) -> pd.DataFrame:
    """The timeseries the store kept for ``run`` (empty if it kept none), as the store holds it."""
    return store.rows("timeseries", run.key)


def as_kept(run: StoredRun, ts: pd.DataFrame, output: Output) -> pd.DataFrame:
    """A replay's timeseries cut and keyed as the store keeps it (:func:`worker.kept_timeseries`)."""
    return kept_timeseries(Run(run.index, run.key, run.factors, run.replicate, run.seed), ts, output)


def _same(a: Any, b: Any) -> bool:
    if _missing(a) or _missing(b):
        return _missing(a) and _missing(b)
    if isinstance(a, np.generic):
        a = a.item()
    if isinstance(b, np.generic):
        b = b.item()
    return a == b


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float | np.floating) and math.isnan(value))


def _canonical(key: str) -> str:
    """A key as the store writes it (compact JSON), whatever spacing it was typed with."""
    try:
        named = json.loads(key)
    except json.JSONDecodeError:
        raise ScenarioError(f"--run: {key!r} is neither a run number nor a run key (JSON)") from None
    if not isinstance(named, dict) or seeds.REPLICATE not in named:
        raise ScenarioError(f"--run: {key!r} is not a run key (a JSON table with {seeds.REPLICATE!r})")
    replicate = named.pop(seeds.REPLICATE)
    return seeds.run_key(named, replicate)
