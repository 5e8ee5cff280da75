"""The search: Optuna's TPE sampler asks for parameters, a trial's runs answer, the store records them.

Why Optuna's TPE and not a scipy optimiser: the objective is a mean over
noisy replicates under a constraint (P(survive) >= 0.95) that is itself
estimated, on a budget of a few dozen trials. TPE handles the constraint
(constrained TPE: ``Trial.set_constraint``, Optuna 5), needs no gradient and no smoothness,
and asks one trial at a time, so every trial is recorded before the next is
asked. scipy's ``differential_evolution`` or ``minimize`` would need a
population of 15 x D evaluations per generation or a smooth objective.

Determinism and resuming. Trial n is asked of a *fresh* ``TPESampler``
seeded from ``SeedSequence(root seed, spawn_key = hash("tune:trial:n"))``,
given a study holding trials 0..n-1. So a trial's parameters are a function
of the root seed, its number and the trials before it, and nothing else: a
resumed search re-adds the recorded trials (their parameters, values and
constraint values, read back from the store) and asks the next trial exactly
as the uninterrupted search would have. Same seed, same trials.

The record: each trial's runs are committed to the store (one part per
trial: the summary part is the commit), so a killed search loses at most the
trial in progress. Runs are keyed by trial and replicate; their seeds come
from the replicate alone (common random numbers across trials).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.batch import outputs, seeds
from colony_abm.batch.experiment import Run
from colony_abm.batch.store import Store
from colony_abm.batch.worker import ChunkResult
from colony_abm.errors import ScenarioError
from colony_abm.tune.spec import ROLE, TRIAL, Tuning

Evaluate = Callable[[list[Run]], ChunkResult]  # a trial's runs -> their summary (and error) rows
STARTUP_TRIALS = 8  # random trials before TPE models the history (the reference is one of them)
REFERENCE, SEARCH, CONFIRM_BEST, CONFIRM_REFERENCE = "reference", "search", "confirm best", "confirm reference"


@dataclass(frozen=True)
class Trial:
    """One trial: its number, role, parameters, objective value, constraint excesses and runs."""

    number: int
    role: str
    params: dict[str, Any]
    value: float
    excess: tuple[float, ...]
    runs: int
    failed_runs: int

    @property
    def feasible(self) -> bool:
        return not math.isnan(self.value) and all(e <= 0 for e in self.excess)


def trial_runs(tuning: Tuning, number: int, role: str, params: dict[str, Any], first_replicate: int = 0,
               count: int | None = None) -> list[Run]:
    """The runs of one trial: keyed by trial and replicate, seeded by the replicate only."""
    count = tuning.replicates if count is None else count
    runs = []
    for replicate in range(first_replicate, first_replicate + count):
        key = seeds.run_key({TRIAL: number, **params}, replicate)
        seed = seeds.run_seed(tuning.seed, seeds.run_key({}, replicate))
        runs.append(Run(_run_index(tuning, number, replicate - first_replicate), key, dict(params), replicate, seed))
    return runs


def _run_index(tuning: Tuning, number: int, offset: int) -> int:
    if number < tuning.trials or not tuning.confirm:
        return number * tuning.replicates + offset
    return tuning.trials * tuning.replicates + (number - tuning.trials) * tuning.confirm + offset


def score(tuning: Tuning, summary: pd.DataFrame) -> tuple[float, tuple[float, ...]]:
    """A trial's objective value (its mean) and constraint excesses, from its summary rows."""
    if summary.empty:
        return math.nan, tuple(math.inf for _ in tuning.constraints)
    value = float(outputs.values(summary, tuning.objective).mean())
    excess = tuple(c.excess(float(outputs.values(summary, c.output).mean())) for c in tuning.constraints)
    return value, excess


class Search:
    """A tuning's search over its store: recorded trials first, then new ones up to the budget."""

    def __init__(self, tuning: Tuning, store: Store, evaluate: Evaluate,
                 on_trial: Callable[[Trial, Trial | None], None] | None = None) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.tuning, self.store, self.evaluate = tuning, store, evaluate
        self.on_trial = on_trial or (lambda trial, best: None)
        self.trials: list[Trial] = []
        self.study = optuna.create_study(direction="minimize" if tuning.minimize else "maximize")
        self.distributions = {name: _distribution(r) for name, r in tuning.parameters.items()}

    def run(self) -> list[Trial]:
        """Every trial of the search and the confirmation, the recorded ones read back."""
        self._replay()
        while len(self.trials) < self.tuning.trials:
            number = len(self.trials)
            if number == 0:
                self._record(self._trial(0, REFERENCE, self.tuning.reference()))
            else:
                self._ask_and_tell(number)
        if self.tuning.confirm and len(self.trials) < self.tuning.trials + 2:
            self._confirm()
        return self.trials

    # ------------------------------------------------------------ trials

    def _trial(self, number: int, role: str, params: dict[str, Any], first: int = 0,
               count: int | None = None) -> Trial:
        result = self.evaluate(trial_runs(self.tuning, number, role, params, first, count))
        for row in (*result.rows, *result.errors):
            row[TRIAL], row[ROLE] = number, role
        with _deferred():
            self.store.add(result)
            self.store.flush()  # one part per trial: a trial is recorded whole or not at all
        return self._from_rows(number, role, params, pd.DataFrame(result.rows), len(result.errors))

    def _from_rows(self, number: int, role: str, params: dict[str, Any], rows: pd.DataFrame, failed: int) -> Trial:
        if failed:
            value, excess = math.nan, tuple(math.inf for _ in self.tuning.constraints)
        else:
            value, excess = score(self.tuning, rows.sort_values("run") if len(rows) else rows)
        return Trial(number, role, params, value, excess, len(rows) + failed, failed)

    def _record(self, trial: Trial) -> None:
        """Add a finished trial to the study (if it lies in the search space) and to the list."""
        self.trials.append(trial)
        if trial.role in (REFERENCE, SEARCH) and all(r.contains(trial.params[n])
                                                     for n, r in self.tuning.parameters.items()):
            self.study.add_trial(_frozen(trial, self.distributions))
        self.on_trial(trial, best(self.trials, self.tuning.minimize))

    def _ask_and_tell(self, number: int) -> None:
        self.study.sampler = _sampler(self.tuning.seed, number)
        asked = self.study.ask(self.distributions)
        params = {name: asked.params[name] for name in self.tuning.parameters}
        trial = self._trial(number, SEARCH, params)
        for key, value in _constraints(trial).items():
            asked.set_constraint(key.removeprefix("constraints:"), value)
        import optuna

        if math.isnan(trial.value):
            self.study.tell(asked, state=optuna.trial.TrialState.FAIL)
        else:
            self.study.tell(asked, trial.value)
        self.trials.append(trial)
        self.on_trial(trial, best(self.trials, self.tuning.minimize))

    def _confirm(self) -> None:
        """The best trial and the reference again, on ``confirm`` fresh replicates (common to both)."""
        found = best(self.trials[: self.tuning.trials], self.tuning.minimize)
        first = self.tuning.replicates  # replicates the search never used
        pairs = ((CONFIRM_BEST, found.params if found else self.tuning.reference()),
                 (CONFIRM_REFERENCE, self.tuning.reference()))
        for offset, (role, params) in enumerate(pairs):
            number = self.tuning.trials + offset
            if number >= len(self.trials):
                trial = self._trial(number, role, params, first, self.tuning.confirm)
                self.trials.append(trial)
                self.on_trial(trial, found)

    # ------------------------------------------------------------ resuming

    def _replay(self) -> None:
        """The trials the store already holds, in order, into the study."""
        summary, errors = self.store.summary(), self.store.errors()
        if TRIAL not in summary and TRIAL not in errors:
            return
        numbers = sorted(set(summary.get(TRIAL, pd.Series(dtype=int)).dropna().astype(int))
                         | set(errors.get(TRIAL, pd.Series(dtype=int)).dropna().astype(int)))
        for number in numbers:
            rows = summary[summary[TRIAL] == number] if TRIAL in summary else summary.iloc[:0]
            bad = errors[errors[TRIAL] == number] if TRIAL in errors else errors.iloc[:0]
            source = rows if len(rows) else bad
            role = str(source[ROLE].iloc[0])
            params = {name: _python(source[name].iloc[0]) for name in self.tuning.parameters}
            trial = self._from_rows(number, role, params, rows, len(bad))
            if number < self.tuning.trials and role not in (REFERENCE, SEARCH):
                raise ScenarioError(f"budget: {self.store.folder} holds a search already confirmed after "
                                    f"{number} trials; keep its budget ({number * self.tuning.replicates} runs)")
            if number < self.tuning.trials:
                self._record(trial)
            else:
                self.trials.append(trial)


def best(trials: list[Trial], minimize: bool = True) -> Trial | None:
    """The best feasible search trial (the reference included): the least (or greatest) value, earliest first."""
    pool = [t for t in trials if t.role in (REFERENCE, SEARCH) and t.feasible]
    if not pool:
        return None
    return min(pool, key=lambda t: (t.value if minimize else -t.value, t.number))


def _python(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def _distribution(r):
    import optuna

    if r.integer:
        return optuna.distributions.IntDistribution(int(r.low), int(r.high))
    return optuna.distributions.FloatDistribution(float(r.low), float(r.high))


def _frozen(trial: Trial, distributions: dict[str, Any]):
    import optuna

    params = {name: trial.params[name] for name in distributions}
    if math.isnan(trial.value):
        return optuna.trial.create_trial(state=optuna.trial.TrialState.FAIL, params=params,
                                         distributions=distributions)
    return optuna.trial.create_trial(params=params, distributions=distributions, value=trial.value,
                                     system_attrs=_constraints(trial))


def _constraints(trial: Trial) -> dict[str, float]:
    """A trial's constraint values as Optuna keeps them (feasible when all are <= 0)."""
    return {f"constraints:c{i}": float(e) for i, e in enumerate(trial.excess)}


def _sampler(root_seed: int, number: int):
    """Trial ``number``'s sampler: TPE seeded from the root seed and the trial number alone.

    TPE reads the trials' constraint values (``Trial.set_constraint``) itself.
    """
    import optuna

    seed = int(seeds.stream(root_seed, f"tune:trial:{number}").integers(2**31))
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=STARTUP_TRIALS)


def _deferred():
    from colony_abm.runtime.interrupts import deferred

    return deferred()
