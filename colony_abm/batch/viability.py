"""Viability tuning: each mechanism tuned, per regime, to the least effort whose intact colony survives.

The rule (issue 24, item 1), per regime and mechanism, with no removal:

- **The parameter.** The mechanism's declared ``calibration_parameter`` (kappa
  for the games, no_feedback and centralised; ``shift`` for the response
  thresholds), searched over its ``calibration_range`` *restricted to the
  values that keep the regime's theory verdict*: whether forage dominance is
  within reach before failure (``theory.regimes.forage_dominance`` < 1 for the
  colony's N robots) must be the same as at the regime's own value. A kappa
  that brings dominance within reach in ``unreachable`` is outside the range.
  If that range cannot reach the target, a mechanism with a fallback
  (:data:`FALLBACK`: negative feedback's lambda, on a log scale up to 10^4)
  searches it instead, its primary parameter left at the regime's value.
- **The search** is a bracketing search (bisection), which assumes survival
  and effort are both monotone in the parameter, in the same direction (more
  kappa or lambda, or less shift: more robots forage, and a colony that forages
  more survives longer). The direction is measured, not assumed: the end of the
  range with the larger effort is the "rich" end. The two ends and the regime's
  value are evaluated, then the bracket between the least-effort value that
  fails and the nearest that passes is halved ``steps`` times (on a log scale
  for a log parameter). A value *passes* when its survival on the tuning seeds
  is at least ``target`` (default 0.95). The value kept is the least-effort
  value that passed; if none did, the one that survived most (``reached``
  false).
- **Common random numbers.** Every candidate value of every mechanism runs the
  same ``seeds`` tuning seeds, so candidates differ only by the parameter.
- **Confirmation.** The value kept is run on ``confirm`` fresh seeds, disjoint
  from the tuning seeds and from every run's (their keys are not run keys; the
  project's seed rule, :func:`colony_abm.batch.seeds.run_seed`). A mechanism is
  *viable* in the regime when the Wilson lower bound of its confirmation
  survival is at least ``viable_low`` (default 0.85). A mechanism that is not
  viable gets no resilience verdict (the report says "not viable here").

*Effort* is robot-seconds of foraging: a run's time-mean active robots times
the time it ran (its failure time, or the horizon), averaged over runs.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np

from colony_abm.batch import calibration, progress, regimes, seeds
from colony_abm.config import Scenario
from colony_abm.mechanisms import registry

TUNING = "viable"  # the tuning level whose runs use the viability values
FALLBACK: dict[str, tuple[str, tuple[float, float], bool]] = {
    # mechanism: (parameter, (low, high), log scale); the search starts at the regime's own value, not low
    "negative_feedback": ("lambda", (0.0, 1e4), True),
}
RANGE_POINTS = 41  # grid on which the verdict-keeping range is found


@dataclass(frozen=True)
class Settings:
    """How viability tuning searches and confirms (the ``[viability]`` table)."""

    target: float = 0.95
    seeds: int = 40
    confirm: int = 80
    viable_low: float = 0.85
    steps: int = 6


def settings(table: Mapping[str, Any]) -> Settings:
    """The ``[viability]`` table; raise ScenarioError on bad input."""
    return calibration.table_settings(Settings, table, "viability", {"seeds": 2, "confirm": 2, "steps": 0},
                                      ("target", "viable_low"))


def resized(opts: Settings, replicates: int, default_replicates: int) -> Settings:
    """``opts`` with its seed counts scaled by ``replicates / default_replicates`` (at least 2 each)."""
    scale = replicates / default_replicates
    return dataclasses.replace(opts, seeds=max(2, round(opts.seeds * scale)),
                               confirm=max(2, round(opts.confirm * scale)))


def fewest_to_pass(viable_low: float) -> int:
    """The fewest confirmation runs whose Wilson lower bound reaches ``viable_low`` when all survive."""
    from colony_abm.stats.proportions import wilson  # scipy.stats: at first use, not on every batch's path

    n = 2
    while wilson(n, n)[0] < viable_low:
        n += 1
    return n


def seed_list(root_seed: int, stage: str, count: int) -> list[int]:
    """The common seeds of a stage ("tuning" or "confirmation"): disjoint stages, no run's key."""
    return [seeds.run_seed(root_seed, json.dumps({"viability": stage, "i": i})) for i in range(count)]


def tasks(experiment: Any) -> dict[tuple[str, str], Scenario]:
    """(regime, mechanism) -> the intact (no-removal) scenario, for every cell tuned for viability."""
    out: dict[tuple[str, str], Scenario] = {}
    first = experiment.points[0]
    for point in experiment.points:
        if point.get(regimes.TUNING) != TUNING:
            continue
        cell = {**first, **{k: point[k] for k in (regimes.REGIME, "mechanism") if k in point},
                regimes.TUNING: "default"}
        scenario = experiment.scenario(cell).replace({"human.recruitments": [], "recording.timeseries": False})
        out.setdefault((point.get(regimes.REGIME, regimes.NO_REGIME), scenario.mechanism.name), scenario)
    return out


@dataclass(frozen=True)
class Outcome:
    """What a set of runs of one scenario gave: survivals and the mean effort."""

    survived: int
    runs: int
    effort: float

    @property
    def survival(self) -> float:
        return self.survived / self.runs if self.runs else math.nan


def evaluate(job: tuple[Scenario, Sequence[int]]) -> Outcome:
    """Run a scenario on each seed: how many survived, and the mean effort (robot-seconds)."""
    return outcome(per_seed(job))


def per_seed(job: tuple[Scenario, Sequence[int]]) -> list[tuple[bool, float]]:
    """Run a scenario on each seed: whether it survived and its effort, seed by seed (a task's share)."""
    from colony_abm.runs.simulation import essentials  # the three figures read, not the whole summary

    scenario, seed_values = job
    scenario = calibration.same_scenario(scenario)  # one object for its pieces: its prepared parts built once
    out = []
    for s in seed_values:
        got = essentials(scenario, s)
        lived = scenario.time.horizon if got.failure_time is None else float(got.failure_time)
        out.append((bool(got.survived), float(got.mean_n_active) * lived))
    return out


def outcome(runs: Sequence[tuple[bool, float]]) -> Outcome:
    """The outcome of runs given seed by seed, in seed order (the mean taken over all at once)."""
    effort = [e for _, e in runs]
    return Outcome(sum(ok for ok, _ in runs), len(runs), float(np.mean(effort)) if effort else math.nan)


def verdict_range(scenario: Scenario, name: str, bounds: tuple[float, float]) -> tuple[float, float]:
    """The part of ``bounds`` around the scenario's value of ``name`` that keeps its theory verdict.

    The verdict is whether forage dominance is within reach before failure
    (dominance theta < 1 for the colony's robots); the range is the contiguous
    run of grid values (and the scenario's own) with the same verdict.
    """
    from colony_abm.theory.regimes import forage_dominance

    own = calibration.default_value(scenario, name)
    n = scenario.robots.count

    def reachable(value: float) -> bool:
        params = {**scenario.mechanism.params, name: value}
        return bool(forage_dominance(registry.build(scenario.mechanism.name, params), n) < 1.0)

    grid = sorted(set(np.linspace(bounds[0], bounds[1], RANGE_POINTS).tolist()) | {own})
    keep = reachable(own)
    at = grid.index(own)
    low = high = at
    while low > 0 and reachable(grid[low - 1]) == keep:
        low -= 1
    while high < len(grid) - 1 and reachable(grid[high + 1]) == keep:
        high += 1
    return grid[low], grid[high]


class Search:
    """One mechanism's bracketing search for the least effort that survives, in one regime."""

    def __init__(self, scenario: Scenario, name: str, bounds: tuple[float, float], log: bool,
                 opts: Settings) -> None:
        self.scenario, self.name, self.log, self.opts = scenario, name, log, opts
        self.own = calibration.default_value(scenario, name)
        self.low, self.high = bounds
        self.seen: dict[float, Outcome] = {}
        self.bracket: tuple[float, float] | None = None  # (least-effort fail, nearest pass)
        self.steps_left = opts.steps

    def first_values(self) -> list[float]:
        """The range's ends and the regime's own value."""
        return sorted({self.low, self.high, min(max(self.own, self.low), self.high)})

    def at(self, value: float) -> Scenario:
        """The intact scenario with the parameter at ``value``."""
        return self.scenario.replace({"mechanism.params": {**self.scenario.mechanism.params, self.name: value}})

    def passes(self, value: float) -> bool:
        return self.seen[value].survival >= self.opts.target

    def observe(self, value: float, outcome: Outcome) -> None:
        self.seen[value] = outcome
        if self.bracket is not None:
            fail, ok = self.bracket
            self.bracket = (fail, value) if self.passes(value) else (value, ok)
            self.steps_left -= 1

    def start(self) -> None:
        """After the first values: order them from least to most effort and bracket the target."""
        ends = sorted((self.low, self.high), key=lambda v: self.seen[v].effort)
        self.lean, self.rich = ends
        ordered = sorted(self.seen, key=lambda v: abs(v - self.lean))
        passing = [v for v in ordered if self.passes(v)]
        if passing and passing[0] != self.lean:
            ok = passing[0]
            fail = max((v for v in ordered if abs(v - self.lean) < abs(ok - self.lean)),
                       key=lambda v: abs(v - self.lean))
            self.bracket = (fail, ok)

    def next_value(self) -> float | None:
        """The bracket's midpoint (geometric on a log scale), or None when done."""
        if self.bracket is None or self.steps_left <= 0:
            return None
        a, b = self.bracket
        mid = math.sqrt(a * b) if self.log and a > 0 and b > 0 else (a + b) / 2
        return None if mid in self.seen else mid

    @property
    def reached(self) -> bool:
        return any(self.passes(v) for v in self.seen)

    def result(self) -> float:
        """The least-effort value that passed; if none did, the one that survived most."""
        passing = [v for v in self.seen if self.passes(v)]
        if passing:
            return min(passing, key=lambda v: abs(v - self.lean))
        return max(self.seen, key=lambda v: (self.seen[v].survival, -abs(v - self.lean)))


def searches(scenario: Scenario) -> list[tuple[str, tuple[float, float], bool]]:
    """The (parameter, range, log) a mechanism tries in this scenario: its own, then its fallback."""
    mechanism = scenario.mechanism.name
    name, bounds = calibration.parameter(mechanism)
    out = [(name, verdict_range(scenario, name, bounds), False)]
    if mechanism in FALLBACK:
        extra, (_, high), log = FALLBACK[mechanism]
        out.append((extra, (calibration.default_value(scenario, extra), high), log))
    return out


def tune(experiment: Any, executor: Executor | None = None,
         show_progress: bool | None = False) -> dict[str, dict[str, dict[str, Any]]]:
    """{regime: {mechanism: record}} for every cell with tuning "viable" (see :func:`record`)."""
    opts: Settings = experiment.viability or Settings()
    cells = tasks(experiment)
    tuning_seeds = seed_list(experiment.seed, "tuning", opts.seeds)
    confirm_seeds = seed_list(experiment.seed, "confirmation", opts.confirm)
    plans = {cell: searches(s) for cell, s in cells.items()}
    most = sum(len(p) * (3 + opts.steps) for p in plans.values()) * opts.seeds + len(cells) * opts.confirm
    chosen: dict[tuple[str, str], Search] = {}
    with progress.bar(most, 0, f"{experiment.name}: viability", show_progress) as bar:
        run = _Evaluator(executor, bar)
        todo = {cell: 0 for cell in cells}  # the index of the search each cell is on
        while todo:
            current = {cell: Search(cells[cell], *plans[cell][i], opts) for cell, i in todo.items()}
            _search(current, run, tuning_seeds)
            for cell, search in current.items():
                chosen[cell] = search
                if search.reached or todo[cell] + 1 >= len(plans[cell]):
                    del todo[cell]
                else:
                    todo[cell] += 1
        confirmed = run.many([(chosen[c].at(chosen[c].result()), confirm_seeds) for c in cells])
        bar.total = run.done
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (cell, search), check in zip(chosen.items(), confirmed, strict=True):
        out.setdefault(cell[0], {})[cell[1]] = record(search, check, opts)
    return out


def _search(current: Mapping[Any, Search], run: _Evaluator, tuning_seeds: Sequence[int]) -> None:
    """Run every search's first values, then their bisection steps, all cells together."""
    first = [(s, v) for s in current.values() for v in s.first_values()]
    for (search, value), outcome in zip(first, run.many([(s.at(v), tuning_seeds) for s, v in first]),
                                        strict=True):
        search.seen[value] = outcome
    for search in current.values():
        search.start()
    while pending := [(s, v) for s in current.values() if (v := s.next_value()) is not None]:
        for (search, value), outcome in zip(pending, run.many([(s.at(v), tuning_seeds) for s, v in pending]),
                                            strict=True):
            search.observe(value, outcome)


def record(search: Search, check: Outcome, opts: Settings) -> dict[str, Any]:
    """The manifest's record of one (regime, mechanism): the value kept, its tuning and confirmation."""
    from colony_abm.stats.proportions import wilson

    value = search.result()
    low, high = wilson(check.survived, check.runs)
    tuned = search.seen[value]
    return {"parameter": search.name, "value": float(value), "params": {search.name: float(value)},
            "default": float(search.own), "range": [float(search.low), float(search.high)],
            "log_scale": search.log, "reached": search.reached, "target": opts.target,
            "tuning_survived": tuned.survived, "tuning_runs": tuned.runs, "effort": check.effort,
            "intact_survived": check.survived, "intact_runs": check.runs,
            "intact_low": low, "intact_high": high,
            "viable": bool(search.reached and low >= opts.viable_low), "viable_low": opts.viable_low,
            "evaluations": {repr(v): [o.survived, o.runs, o.effort] for v, o in sorted(search.seen.items())}}


class _Evaluator:
    """Runs (scenario, seeds) jobs on an executor (or here), counting the runs on ``bar``.

    A job identical to one already run (the same scenario on the same seeds: a
    mechanism a regime's overrides do not reach) is not run again. On an
    executor, each job goes out as tasks of at most :data:`calibration.PIECE`
    seeds, so that both cores stay busy until a round's last runs (a round of
    few jobs, or of jobs of unequal cost, no longer waits on one worker); the
    bar moves as each task comes back. The pieces' runs are joined in seed
    order: the outcome is the one a single task gives.
    """

    def __init__(self, executor: Executor | None, bar: Any) -> None:
        self.executor, self.bar, self.done = executor, bar, 0
        self.memo: dict[str, Outcome] = {}

    def many(self, jobs: Sequence[tuple[Scenario, Sequence[int]]]) -> list[Outcome]:
        keys = [json.dumps([s.to_dict(), list(seed_values)], sort_keys=True, default=repr)
                for s, seed_values in jobs]
        fresh = {k: job for k, job in zip(keys, jobs, strict=True) if k not in self.memo}
        if self.executor is None:
            found = {}
            for k, job in fresh.items():
                found[k] = evaluate(job)
                self._advance(len(job[1]))
        else:
            runs = calibration.in_pieces(self.executor, per_seed, list(fresh.values()), self._advance)
            found = {k: outcome(r) for k, r in zip(fresh, runs, strict=True)}
        self.memo.update(found)
        return [self.memo[k] for k in keys]

    def _advance(self, runs: int) -> None:
        self.done += runs
        self.bar.update(runs)
