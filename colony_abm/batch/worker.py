"""What a worker does: run a chunk of runs and give back compact rows.

A worker never writes anything: it returns, for each run, one flat summary
row (the run's identity, its factor values and ``simulation.summarise``'s
outcome), optionally its timeseries, or, if the run raised, an error row
with the key and the traceback. Only the parent writes the store.

A chunk stopped by SIGINT or SIGTERM (see :mod:`colony_abm.batch.lifeline`)
returns the runs it finished, with ``stopped`` set to the signal's number.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.batch import design, lifeline
from colony_abm.batch.experiment import Output, Run
from colony_abm.batch.regimes import Plan
from colony_abm.config import Scenario

IDENTITY = ("run", "key", "replicate", "seed")


@dataclass(frozen=True)
class Chunk:
    """Runs to do with their shared base scenario, output rule and plan (regimes, calibration)."""

    base: Scenario
    output: Output
    runs: list[Run]
    plan: Plan = field(default_factory=Plan)


@dataclass
class ChunkResult:
    """What came back from one chunk: summary rows, error rows, timeseries rows, compute seconds."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    errors: list[dict[str, Any]] = field(default_factory=list)
    timeseries: list[pd.DataFrame] = field(default_factory=list)
    seconds: float = 0.0  # the worker's wall time over the chunk's runs (for chunk sizing)
    stopped: int = 0  # the signal that stopped the chunk before its end (0: it ran whole)

    def __len__(self) -> int:
        return len(self.rows) + len(self.errors)


def run_chunk(chunk: Chunk) -> ChunkResult:
    """Run every run of ``chunk``; a run that raises is recorded and the rest go on.

    A stop signal (Ctrl-C) ends the chunk early: the runs finished so far come back.
    """
    result = ChunkResult(stopped=lifeline.stop_signal())
    if result.stopped:
        return result
    start = time.perf_counter()
    try:
        with lifeline.busy():
            _run_all(chunk, result)
    except KeyboardInterrupt as exc:
        result.stopped = getattr(exc, "signum", 2)  # 2: SIGINT
        if chunk.output.keeps_timeseries() and len(result.timeseries) < len(result.rows):
            result.rows.pop()  # stopped between a row and its timeseries: the run is redone on resume
    result.seconds = time.perf_counter() - start
    return result


def _run_all(chunk: Chunk, result: ChunkResult) -> None:
    # at first use: the batch's parent never loads the simulation (a pool's forkserver preloads it)
    from colony_abm.runs.simulation import run as simulate

    scenarios: dict[str, Scenario] = {}
    for run in chunk.runs:
        lifeline.check()
        identity = _identity(run)
        try:
            scenario = _scenario(chunk, run, scenarios)
            outcome = simulate(scenario, seed=run.seed)
        except Exception as exc:  # every failure is recorded with its traceback, never lost
            result.errors.append({**identity, "error": f"{type(exc).__name__}: {exc}",
                                  "traceback": traceback.format_exc()})
            continue
        row = {**identity, **flat(outcome.summary)}
        series = kept_timeseries(run, outcome.timeseries, chunk.output) if chunk.output.keeps_timeseries() else None
        result.rows.append(row)
        if series is not None:
            result.timeseries.append(series)


def _identity(run: Run) -> dict[str, Any]:
    row: dict[str, Any] = {"run": run.index, "key": run.key, "replicate": run.replicate, "seed": run.seed}
    row.update({name: design.column_value(value) for name, value in run.factors.items()})
    return row


def _scenario(chunk: Chunk, run: Run, cache: dict[str, Scenario]) -> Scenario:
    point = json.dumps(run.factors, sort_keys=True)
    if point not in cache:
        scenario = chunk.base.replace(chunk.plan.overrides(chunk.base, run.factors))
        keep = chunk.output.keeps_timeseries()
        cache[point] = scenario if scenario.recording.timeseries == keep else scenario.replace(
            {"recording.timeseries": keep})
    return cache[point]


def flat(summary: dict[str, Any]) -> dict[str, Any]:
    """A summary as flat typed cells: NumPy scalars unwrapped, a missing time as NaN."""
    out = {}
    for name, value in summary.items():
        if isinstance(value, np.generic):
            value = value.item()
        out[name] = math.nan if value is None else value
    return out


def kept_timeseries(run: Run, ts: pd.DataFrame, output: Output) -> pd.DataFrame:
    """The run's timeseries as the store keeps it (every ``output.every``-th step, and the last one), keyed."""
    if output.timeseries == "decimated" and output.every > 1:
        keep = np.zeros(len(ts), dtype=bool)
        keep[:: output.every] = True
        keep[-1:] = True
        ts = ts[keep]
    ts = ts.reset_index(drop=True)
    ts.insert(0, "key", run.key)
    ts.insert(0, "run", np.int64(run.index))
    return ts
