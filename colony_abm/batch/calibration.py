"""Calibration: each mechanism tuned to keep the reference mechanism's baseline effort.

The target (issue 11, item 4): with no removal, a calibrated mechanism keeps
the same time-mean number of active robots (``mean_n_active``) as the
reference (negative feedback by default), within ``tolerance`` (5 %), on
common random numbers. Each mechanism declares the one parameter that is
tuned, ``calibration_parameter``, and the range searched,
``calibration_range`` (class attributes); it shifts *when* a mechanism
responds, never *how* (its feedback): kappa for the games (the benefit of
foraging, which moves their threshold on theta), ``shift`` for the response
thresholds, kappa for the central authority's target.

The rule, per regime and mechanism: the scenario is the experiment's for
(regime, mechanism, tuning = default), with the other factors at the first
design point's values and no recruitment. Every evaluation runs the same
``seeds`` seeds (derived from the root seed, distinct from the runs'). The
mean of ``mean_n_active`` over them, less the baseline, is evaluated on a grid
of ``grid`` values over the range; of the brackets where it changes sign, the
one nearest the default value is halved up to ``steps`` times (bisection,
robust to a curve that is noisy or not monotone elsewhere), stopping once
both its ends are within the tolerance. The default value itself is
evaluated too. The value kept is, of the values evaluated within the
tolerance, the one nearest the default (the smallest change that reaches the
target); if none is, the one closest to the baseline, with ``reached`` false.
All mechanisms' evaluations of a step are submitted together, so the
executor's workers share them.

With viability tuning in the same experiment (:mod:`colony_abm.batch.viability`),
the reference is the *viable* reference mechanism of the regime (its tuned
parameters), where it is viable: the effort matched is that of a colony that
lives. The reference's own calibrated record then carries those parameters
(``params``), so its calibrated runs are its viable ones.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import pickle
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from colony_abm.batch import progress, regimes, seeds
from colony_abm.config import Scenario
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import registry

T = TypeVar("T")
MEASURE = "mean_n_active"
PIECE = 25  # the most seeds one task runs (about 0.15 s): a stage's rounds end with both cores busy


@dataclass(frozen=True)
class Settings:
    """How calibration searches: reference mechanism, seeds, tolerance, grid size, bisection steps."""

    reference: str = "negative_feedback"
    seeds: int = 24
    tolerance: float = 0.05
    grid: int = 5
    steps: int = 8


def settings(table: Mapping[str, Any]) -> Settings:
    """The ``[calibration]`` table; raise ScenarioError on bad input."""
    out = table_settings(Settings, table, "calibration", {"seeds": 2, "grid": 2, "steps": 0}, ("tolerance",))
    registry.get(out.reference)
    return out


def table_settings(cls: type[T], table: Mapping[str, Any], section: str, integers: Mapping[str, int],
                   fractions: Sequence[str]) -> T:
    """An experiment's settings table as the dataclass ``cls``: its keys known, each of ``integers`` an
    integer at least its bound, each of ``fractions`` in (0, 1); one line naming ``section.key`` if not."""
    known = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    for key in table:
        if key not in known:
            raise ScenarioError(f"{section}.{key}: unknown key (known: {', '.join(known)})")
    out = cls(**table)
    for name, low in integers.items():
        value = getattr(out, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ScenarioError(f"{section}.{name}: must be an integer >= {low}, got {value!r}")
    for name in fractions:
        value = getattr(out, name)
        if isinstance(value, bool) or not (isinstance(value, int | float) and 0 < value < 1):
            raise ScenarioError(f"{section}.{name}: must be in (0, 1), got {value!r}")
    return out


def check_mechanisms(levels: Sequence[Any]) -> None:
    """Calibrated values are keyed by mechanism name: two levels may not share one."""
    names = [level["name"] if isinstance(level, Mapping) else level for level in levels]
    for name in names:
        if names.count(name) > 1:
            raise ScenarioError(f"factors.mechanism: {name} appears in two levels; calibration keys its "
                                "values by mechanism name, so give each calibrated mechanism one level")
        parameter(name)


def parameter(mechanism: str) -> tuple[str, tuple[float, float]]:
    """The calibration parameter a mechanism declares and the range searched."""
    cls = registry.get(mechanism)
    if hasattr(cls, "calibration_parameter"):
        return cls.calibration_parameter, tuple(cls.calibration_range)
    raise ScenarioError(f"tuning: mechanism {mechanism} declares no calibration_parameter")


def default_value(scenario: Scenario, name: str) -> float:
    """The value the scenario's mechanism gives parameter ``name`` (its own default if unset)."""
    mech = scenario.mechanism
    if name in mech.params:
        return float(mech.params[name])
    instance = registry.build(mech.name, mech.params)
    aliases = getattr(type(instance), "aliases", {})
    return float(getattr(instance, aliases.get(name, name)))


def seed_list(root_seed: int, count: int) -> list[int]:
    """The calibration's common seeds: distinct from every run's (their key is not a run key)."""
    return [seeds.run_seed(root_seed, json.dumps({"calibration": i})) for i in range(count)]


def tasks(experiment: Any) -> dict[tuple[str, str], Scenario]:
    """(regime, mechanism) -> the no-removal scenario calibration runs, for every calibrated cell."""
    out: dict[tuple[str, str], Scenario] = {}
    first = experiment.points[0]
    for point in experiment.points:
        if point.get(regimes.TUNING) != "calibrated":
            continue
        cell = {**first, **{k: point[k] for k in (regimes.REGIME, "mechanism") if k in point},
                regimes.TUNING: "default"}
        scenario = experiment.scenario(cell).replace({"human.recruitments": [],
                                                      "recording.timeseries": False})
        out.setdefault((point.get(regimes.REGIME, regimes.NO_REGIME), scenario.mechanism.name), scenario)
    return out


def calibrate(experiment: Any, executor: Executor | None = None,
              show_progress: bool | None = False) -> dict[str, dict[str, dict[str, Any]]]:
    """{regime: {mechanism: {"parameter", "value", "default", "baseline", "achieved", "reached", ...}}}.

    ``evaluations`` counts the parameter values tried (each on ``seeds`` runs).
    ``show_progress`` as for the runs (:func:`colony_abm.batch.progress.bar`:
    None chooses by stderr, False shows nothing): the runs done against the
    most the search can take (the references, the grids, every bisection
    step), lowered to what it took when the bisections stop early.
    """
    opts: Settings = experiment.calibration or Settings()
    cells = tasks(experiment)
    seed_values = seed_list(experiment.seed, opts.seeds)
    references = {}
    viable = viable_reference(experiment, opts.reference)
    for regime in dict.fromkeys(r for r, _ in cells):
        base = next(s for (r, _), s in cells.items() if r == regime)
        own = regimes.reached(experiment.plan.regimes.get(regime, {}), opts.reference)
        references[regime] = cells.get((regime, opts.reference)) or base.replace(
            {"mechanism.name": opts.reference, "mechanism.params": own})
        if regime in viable:
            params = {**references[regime].mechanism.params, **viable[regime]}
            references[regime] = references[regime].replace({"mechanism.params": params})
    searched = [(cell, scenario) for cell, scenario in cells.items() if cell[1] != opts.reference]
    most = len(references) + sum(len(_Search(cell, scenario, 0.0, opts).grid_values()) + opts.steps
                                 for cell, scenario in searched)
    with progress.bar(most * len(seed_values), 0, f"{experiment.name}: calibration", show_progress) as bar:
        run = _Evaluator(executor, seed_values, bar)
        baselines = dict(zip(references, run.many(list(references.values())), strict=True))
        searches = {cell: _Search(cell, scenario, baselines[cell[0]], opts) for cell, scenario in searched}
        grid = [(s, v) for s in searches.values() for v in s.grid_values()]
        for (search, value), mean in zip(grid, run.many([s.at(v) for s, v in grid]), strict=True):
            search.observe(value, mean)
        for _ in range(opts.steps):
            pending = [(s, v) for s in searches.values() if (v := s.next_value()) is not None]
            if not pending:
                break
            for (search, value), mean in zip(pending, run.many([s.at(v) for s, v in pending]), strict=True):
                search.observe(value, mean)
        bar.total = run.done  # the bisections may stop before their last step (shown on closing)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (regime, mechanism), scenario in cells.items():
        if mechanism == opts.reference:
            name, _ = parameter(mechanism)
            value = default_value(scenario, name)
            record = _record(name, value, value, baselines[regime], baselines[regime], opts, 1)
            if regime in viable:
                record["params"] = dict(viable[regime])
                record["reference_tuning"] = "viable"
        else:
            record = searches[(regime, mechanism)].result()
        out.setdefault(regime, {})[mechanism] = record
    return out


def viable_reference(experiment: Any, reference: str) -> dict[str, dict[str, float]]:
    """{regime: the reference's tuned params} where the experiment's viability made it viable."""
    table = getattr(experiment.plan, "viability", None) or {}
    return {regime: dict(mechanisms[reference]["params"]) for regime, mechanisms in table.items()
            if reference in mechanisms and mechanisms[reference].get("viable")}


def _record(name: str, value: float, default: float, baseline: float, achieved: float,
            opts: Settings, evaluations: int) -> dict[str, Any]:
    reached = baseline > 0 and abs(achieved - baseline) <= opts.tolerance * baseline
    return {"parameter": name, "value": float(value), "default": float(default),
            "baseline": float(baseline), "achieved": float(achieved), "reached": bool(reached),
            "seeds": opts.seeds, "evaluations": evaluations, "measure": MEASURE}


class _Search:
    """One mechanism's search in one regime: a grid, then bisection of the chosen bracket."""

    def __init__(self, cell: tuple[str, str], scenario: Scenario, baseline: float, opts: Settings) -> None:
        self.name, (self.low, self.high) = parameter(cell[1])
        self.scenario, self.baseline, self.opts = scenario, baseline, opts
        self.default = default_value(scenario, self.name)
        self.seen: dict[float, float] = {}
        self.bracket: tuple[float, float] | None = None

    def grid_values(self) -> list[float]:
        """The grid over the range, and the default value itself."""
        grid = [float(v) for v in np.linspace(self.low, self.high, self.opts.grid)]
        return sorted(set(grid) | {self.default})

    def at(self, value: float) -> Scenario:
        params = {**self.scenario.mechanism.params, self.name: value}
        return self.scenario.replace({"mechanism.params": params})

    def observe(self, value: float, mean: float) -> None:
        self.seen[value] = mean - self.baseline
        if self.bracket is None and len(self.seen) == len(self.grid_values()):
            self.bracket = self._first_bracket()
        elif self.bracket is not None:
            low, high = self.bracket
            self.bracket = (low, value) if _sign(self.seen[low]) != _sign(self.seen[value]) else (value, high)

    def _first_bracket(self) -> tuple[float, float] | None:
        xs = sorted(self.seen)
        pairs = [(a, b) for a, b in itertools.pairwise(xs)
                 if _sign(self.seen[a]) != _sign(self.seen[b])]
        return min(pairs, key=lambda ab: abs((ab[0] + ab[1]) / 2 - self.default), default=None)

    def next_value(self) -> float | None:
        if self.bracket is None or self._close_enough():
            return None
        return (self.bracket[0] + self.bracket[1]) / 2

    def _close_enough(self) -> bool:
        """Bisection stops once the bracket's ends are both within the tolerance."""
        if self.bracket is None:
            return False
        low, high = self.bracket
        return max(abs(self.seen[low]), abs(self.seen[high])) <= self.opts.tolerance * self.baseline

    def result(self) -> dict[str, Any]:
        """The value nearest the default among those within the tolerance, else the closest to the target."""
        within = [v for v, d in self.seen.items() if abs(d) <= self.opts.tolerance * self.baseline]
        if within:
            value = min(within, key=lambda v: abs(v - self.default))
        else:
            value = min(self.seen, key=lambda v: abs(self.seen[v]))
        return _record(self.name, value, self.default, self.baseline, self.baseline + self.seen[value],
                       self.opts, len(self.seen))


def _sign(x: float) -> bool:
    return x > 0


class _Evaluator:
    """Means of ``mean_n_active`` over the common seeds, one job per scenario, on an executor.

    Each job goes out as tasks of at most :data:`PIECE` seeds (:func:`pieces`),
    joined in seed order, so the mean is the one a single task gives; each
    finished task advances ``bar`` by its runs (``done`` counts them).
    """

    def __init__(self, executor: Executor | None, seed_values: Sequence[int], bar: Any) -> None:
        self.executor, self.seeds, self.bar = executor, list(seed_values), bar
        self.done = 0

    def many(self, scenarios: Sequence[Scenario]) -> list[float]:
        jobs = [(s, self.seeds) for s in scenarios]
        if self.executor is None:
            return [self._counted(mean_measure(job)) for job in jobs]
        return [_mean(values) for values in in_pieces(self.executor, measures, jobs, self._advance)]

    def _advance(self, runs: int) -> None:
        self.done += runs
        self.bar.update(runs)

    def _counted(self, mean: float) -> float:
        self.done += len(self.seeds)
        self.bar.update(len(self.seeds))
        return mean


def pieces(executor: Executor, fn: Callable[[tuple[Scenario, Sequence[int]]], list[Any]],
           job: tuple[Scenario, Sequence[int]]) -> list[Future]:
    """``fn`` over a (scenario, seeds) job as tasks of at most :data:`PIECE` consecutive seeds, in seed order."""
    scenario, seed_values = job
    seed_values = list(seed_values)
    count = max(1, math.ceil(len(seed_values) / PIECE))
    size = math.ceil(len(seed_values) / count)
    return [executor.submit(fn, (scenario, seed_values[i:i + size])) for i in range(0, len(seed_values), size)]


def in_pieces(executor: Executor, fn: Callable[[tuple[Scenario, Sequence[int]]], list[T]],
              jobs: Sequence[tuple[Scenario, Sequence[int]]], advance: Callable[[int], None]) -> list[list[T]]:
    """``fn``'s per-seed results for each job, its :func:`pieces` joined in seed order; ``advance(runs)``
    as each task comes back, in the order they finish."""
    tasks = [pieces(executor, fn, job) for job in jobs]
    for future in as_completed([f for fs in tasks for f in fs]):
        advance(len(future.result()))
    return [[value for f in fs for value in f.result()] for fs in tasks]


_SAME: dict[bytes, Scenario] = {}  # a process's stage scenarios, by their pickled bytes
KEPT_SCENARIOS = 16  # as many as the simulation's per-scenario memos hold


def same_scenario(scenario: Scenario) -> Scenario:
    """The scenario this process already holds equal to ``scenario`` (equal pickled bytes), else ``scenario``
    itself, kept: a tuning stage's jobs, each pickled anew, then run one object per scenario (see
    :func:`colony_abm.batch.worker._built`)."""
    key = pickle.dumps(scenario, protocol=pickle.HIGHEST_PROTOCOL)
    held = _SAME.get(key)
    if held is not None:
        return held
    if len(_SAME) >= KEPT_SCENARIOS:
        _SAME.pop(next(iter(_SAME)), None)  # the oldest (None: a thread of a Dask worker took it first)
    return _SAME.setdefault(key, scenario)


def measures(job: tuple[Scenario, Sequence[int]]) -> list[float]:
    """``mean_n_active`` of each seed's run (a run that fails early counts as it ran)."""
    from colony_abm.runs.simulation import essentials  # MEASURE alone, not the whole summary

    scenario, seed_values = job
    scenario = same_scenario(scenario)  # one object for its pieces: its prepared parts built once
    return [getattr(essentials(scenario, s), MEASURE) for s in seed_values]


def mean_measure(job: tuple[Scenario, Sequence[int]]) -> float:
    """The mean of ``mean_n_active`` over the seeds (a run that fails early counts as it ran)."""
    return _mean(measures(job))


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if values else math.nan
