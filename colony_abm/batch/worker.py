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
import pickle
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
    timeseries: list[pd.DataFrame] = field(default_factory=list)  # their rows, in run order (a frame per run or more)
    kept: int = 0  # the runs whose timeseries rows are in ``timeseries``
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
        if chunk.output.keeps_timeseries() and result.kept < len(result.rows):
            result.rows.pop()  # stopped between a row and its timeseries: the run is redone on resume
    result.seconds = time.perf_counter() - start
    return result


def _run_all(chunk: Chunk, result: ChunkResult) -> None:
    # at first use: the batch's parent never loads the simulation (a pool's forkserver preloads it)
    from colony_abm.runs.simulation import run as simulate

    scenarios = _built(chunk)
    kept: list[tuple[Run, pd.DataFrame | Cut]] = []  # each run's timeseries, joined into the result at the end
    layouts: dict[tuple[str, ...], Layout] = {}  # the frame's names and types, per recorder's extra columns
    try:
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
            series = kept_series(outcome, chunk.output, layouts) if chunk.output.keeps_timeseries() else None
            result.rows.append(row)
            if series is not None:
                kept.append((run, series))
    finally:
        result.kept = len(kept)
        result.timeseries += joined_timeseries(kept, chunk.output)


def _identity(run: Run) -> dict[str, Any]:
    row: dict[str, Any] = {"run": run.index, "key": run.key, "replicate": run.replicate, "seed": run.seed}
    row.update({name: design.column_value(value) for name, value in run.factors.items()})
    return row


_BUILT: dict[bytes, dict[str, Scenario]] = {}  # a process's scenarios per (base, plan, output), as pickled
KEPT_EXPERIMENTS = 2  # the experiments whose scenarios a worker remembers (the oldest forgotten first)


def _built(chunk: Chunk) -> dict[str, Scenario]:
    """The scenarios this process built for earlier chunks of the same base, plan and output (by their pickled
    bytes: equal bytes, equal parts), so that a design point's scenario is one object across chunks and the
    simulation's per-scenario memos (its seed-free theory, its prepared parts) hold across them."""
    key = pickle.dumps((chunk.base, chunk.plan, chunk.output), protocol=pickle.HIGHEST_PROTOCOL)
    held = _BUILT.get(key)
    if held is None:
        if len(_BUILT) >= KEPT_EXPERIMENTS:
            _BUILT.pop(next(iter(_BUILT)), None)  # the oldest (None: a thread of a Dask worker took it first)
        held = _BUILT.setdefault(key, {})
    return held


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


def kept_rows(count: int, output: Output) -> np.ndarray | None:
    """The rows of a ``count``-row timeseries the store keeps (every ``output.every``-th and the last); None: all."""
    if output.timeseries == "decimated" and output.every > 1 and count:
        rows = np.arange(0, count, output.every)
        return rows if rows[-1] == count - 1 else np.append(rows, count - 1)
    return None


Layout = tuple[tuple[str, ...], tuple[np.dtype, ...]]  # a timeseries frame's column names and their types


@dataclass(frozen=True)
class Cut:
    """One run's timeseries as the store keeps it (:func:`kept_rows`), column by column, with the names, order
    and types of its frame, which is never built."""

    columns: dict[str, np.ndarray]


def kept_series(outcome: Any, output: Output, layouts: dict[tuple[str, ...], Layout]) -> pd.DataFrame | Cut:
    """A run's (:class:`~colony_abm.runs.simulation.RunResult`) kept timeseries: as a :class:`Cut` of its
    recorder's columns, or its frame where the recorder's columns are not the frame's own (several tasks).

    The rule: the cut's values and types are those of the frame's kept rows. The first run of each set of
    recorded columns builds its frame, whose names and types (``layouts``) the next ones are cast to; a frame
    of pandas' own types is given as it is.
    """
    records = outcome.records
    if records is None or not records.timeseries or records.recorder.extend is not None:
        return outcome.timeseries
    recorder = records.recorder
    layout = layouts.get(recorder.extra_columns)
    if layout is None:
        frame = outcome.timeseries
        if not all(isinstance(kind, np.dtype) for kind in frame.dtypes):
            return frame
        layout = layouts[recorder.extra_columns] = (tuple(frame.columns), tuple(frame.dtypes))
    columns, rows = recorder.columns(), kept_rows(recorder.rows, output)
    return Cut({name: (columns[name] if rows is None else columns[name][rows]).astype(kind)
                for name, kind in zip(*layout, strict=True)})


def kept_timeseries(run: Run, ts: pd.DataFrame, output: Output) -> pd.DataFrame:
    """The run's timeseries as the store keeps it (every ``output.every``-th step, and the last one), keyed."""
    return joined_timeseries([(run, ts)], output)[0]


def joined_timeseries(series: list[tuple[Run, pd.DataFrame | Cut]], output: Output) -> list[pd.DataFrame]:
    """The runs' timeseries as the store keeps them (:func:`kept_rows`), keyed by ``run`` and ``key``, joined.

    Runs whose tables have the same columns, one after another, make one frame, column by column: the
    rows and types are those of the runs' frames cut, keyed and concatenated one by one, at a fraction
    of pandas' cost for a frame each (the store concatenates what it is given). A :class:`Cut` is a
    run's frame already cut.
    """
    frames: list[pd.DataFrame] = []
    start = 0
    for end in range(1, len(series) + 1):
        if end == len(series) or _layout(series[end][1]) != _layout(series[start][1]):
            frames.append(_joined(series[start:end], output))
            start = end
    return frames


def _layout(ts: pd.DataFrame | Cut) -> tuple[Any, ...]:
    """What runs joined into one frame share: their column names (and whether they are cut already)."""
    return (True, *ts.columns) if isinstance(ts, Cut) else (False, *ts.columns)


def _joined(series: list[tuple[Run, pd.DataFrame | Cut]], output: Output) -> pd.DataFrame:
    """Runs whose frames (or cuts) have the same columns, cut, keyed and joined into one frame."""
    first = series[0][1]
    if isinstance(first, pd.DataFrame) and not all(isinstance(kind, np.dtype) for kind in first.dtypes):
        return pd.concat([_keyed(run, ts, kept_rows(len(ts), output))  # a pandas type: pandas joins them
                          for run, ts in series if isinstance(ts, pd.DataFrame)], ignore_index=True)
    parts = [_columns(ts, output) for _, ts in series]
    counts = [len(next(iter(part.values()))) if part else 0 for part in parts]
    columns: dict[str, Any] = {
        "run": np.repeat(np.array([run.index for run, _ in series], dtype=np.int64), counts),
        "key": np.repeat(np.array([run.key for run, _ in series], dtype=object), counts),  # typed as insert types it
    }
    for name in first.columns:
        columns[name] = np.concatenate([part[name] for part in parts])
    return pd.DataFrame(columns)


def _columns(ts: pd.DataFrame | Cut, output: Output) -> dict[str, np.ndarray]:
    """A run's kept rows, column by column (a cut's own; a frame's cut to :func:`kept_rows`)."""
    if isinstance(ts, Cut):
        return ts.columns
    rows = kept_rows(len(ts), output)
    return {name: ts[name].to_numpy() if rows is None else ts[name].to_numpy()[rows] for name in ts.columns}


def _keyed(run: Run, ts: pd.DataFrame, rows: np.ndarray | None) -> pd.DataFrame:
    """One run's frame cut to ``rows`` (None: all) and keyed, through pandas."""
    ts = (ts if rows is None else ts.iloc[rows]).reset_index(drop=True)
    ts.insert(0, "key", run.key)
    ts.insert(0, "run", np.int64(run.index))
    return ts
