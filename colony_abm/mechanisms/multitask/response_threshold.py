"""Independent per-task response thresholds (Krieger and Billeter 2000, one threshold per task).

Robot i has, for each task k, its own fixed threshold T_ik on that task's
signal s_k = 1 - theta_k, given as a list or drawn once, uniformly in
[low_k, high_k], from the run's generator (task by task, in order), plus
``shift_k``. Task k *stimulates* robot i when s_k < T_ik. There is no game
and no feedback from the counts: a stimulated idle robot starts the task
that stimulates it most, the one of largest T_ik - s_k (ties split equally),
and a robot stimulated by none stays idle.

For the population (``probabilities``: thresholds drawn uniformly), the
chance that task k wins is P(D_k > 0 and D_k > D_j for every j), D_k = T_k - s_k
uniform and independent: an integral of a product of piecewise-linear
distribution functions, computed exactly (Gauss-Legendre on each piece
between breakpoints, exact for polynomials of degree K - 1). With one task
it is ``response_threshold``, value for value. For two tasks a timeseries'
column (:meth:`TasksResponseThreshold.equilibria`) is computed in compiled
code (:func:`_two_task_equilibria`) with the same operations in the same
order: the same values, bit for bit (tested).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from colony_abm.errors import ScenarioError
from colony_abm.fields import spec
from colony_abm.mechanisms.multitask.contract import MultiTaskDecentralised, TaskDecision, distinct_names
from colony_abm.mechanisms.response_threshold import ResponseThreshold


@dataclass(frozen=True)
class ThresholdTask:
    """One task's thresholds: drawn in [low, high], or given (one per robot), and shifted."""

    name: str = spec("task", doc="the task's name (distinct within the mechanism)")
    low: float = spec(0.3, doc="lowest drawn threshold on the task's signal 1 - theta")
    high: float = spec(0.7, doc="highest drawn threshold (>= low)")
    thresholds: tuple[float, ...] = spec((), doc="the robots' thresholds, one per robot (instead of draws)")
    shift: float = spec(0.0, doc="added to every threshold of the task")

    @property
    def single(self) -> ResponseThreshold:
        """The task's own single-task mechanism."""
        return ResponseThreshold(low=self.low, high=self.high, thresholds=self.thresholds, shift=self.shift)


DEFAULT_TASKS = (ThresholdTask("forage"), ThresholdTask("survey", 0.2, 0.6))


@dataclass(frozen=True)
class TasksResponseThreshold(MultiTaskDecentralised):
    """Fixed per-task thresholds: start the task whose signal is furthest below the robot's own threshold."""

    tasks: tuple[ThresholdTask, ...] = spec(DEFAULT_TASKS, doc="the tasks, each with name, low, high, "
                                                               "thresholds, shift")

    name: ClassVar[str] = "tasks_response_threshold"
    feedback: ClassVar[str] = "thresholds"
    uniform: ClassVar[bool] = False
    robot_attributes: ClassVar[tuple[str, ...]] = ("threshold",)

    def __post_init__(self) -> None:
        distinct_names([t.name for t in self.tasks], "mechanism.params.tasks")
        for i, t in enumerate(self.tasks):
            if not t.low <= t.high:
                raise ScenarioError(f"mechanism.params.tasks[{i}].low: must be <= high ({t.high}), got {t.low}")

    def robot_values(self, robots: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Each robot's threshold per task (robots, K): given, or drawn task by task."""
        columns = []
        for i, t in enumerate(self.tasks):
            if t.thresholds and len(t.thresholds) != robots:
                raise ScenarioError(f"mechanism.params.tasks[{i}].thresholds: needs one per robot ({robots}), "
                                    f"got {len(t.thresholds)}")
            columns.append(t.single.robot_values(robots, rng)["threshold"])
        return {"threshold": np.column_stack(columns) if columns else np.zeros((robots, 0))}

    def choices(self, decision: TaskDecision) -> np.ndarray:
        """Per robot: the most stimulating task (ties split), idle if none stimulates."""
        excess = decision.attributes["threshold"] - (1.0 - np.asarray(decision.theta, dtype=np.float64))
        stimulated = excess > 0.0
        best = np.where(stimulated, excess, -np.inf).max(axis=1, initial=-np.inf)
        winners = stimulated & (excess == best[:, None])
        count = winners.sum(axis=1)
        rows = np.zeros((excess.shape[0], self.task_count + 1))
        rows[:, 1:] = np.divide(winners, count[:, None], out=np.zeros(winners.shape), where=count[:, None] > 0)
        rows[:, 0] = (count == 0).astype(np.float64)
        return rows

    def probabilities(self, n: np.ndarray, theta: np.ndarray, n_present: int,
                      cost: np.ndarray | None = None) -> np.ndarray:
        """The fractions of a population with uniform thresholds that stay idle and start each task."""
        if self.task_count == 1:
            p = self.tasks[0].single.probability(0, float(theta[0]), n_present)
            return np.array([1.0 - p, p])
        lo = np.array([t.low + t.shift for t in self.tasks]) - (1.0 - np.asarray(theta, dtype=np.float64))
        hi = np.array([t.high + t.shift for t in self.tasks]) - (1.0 - np.asarray(theta, dtype=np.float64))
        tasks = winning_chances(lo, hi)
        return np.concatenate([[max(0.0, 1.0 - float(tasks.sum()))], tasks])

    def equilibrium(self, theta: np.ndarray, n_present: int) -> np.ndarray:
        """Expected responders per task among ``n_present`` robots with uniform thresholds."""
        return n_present * self.probabilities(np.zeros(self.task_count), theta, n_present)[1:]

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a timeseries (T, K), value for value (compiled for two tasks)."""
        if self.task_count != 2:
            return super().equilibria(theta, n_present)
        low = np.array([t.low + t.shift for t in self.tasks])
        high = np.array([t.high + t.shift for t in self.tasks])
        present = np.array([float(int(n)) for n in np.asarray(n_present).tolist()])
        return _two_task_equilibria(low, high, np.asarray(theta, dtype=np.float64).reshape(-1, 2), present,
                                    _gauss_legendre(2)[0])


def winning_chances(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """P(D_k > 0 and D_k beats every other D_j) for independent D_k uniform on [lo_k, hi_k] (ties split)."""
    k_count = lo.size
    nodes, weights = _gauss_legendre(max(k_count, 1))
    out = np.zeros(k_count)
    for k in range(k_count):
        if hi[k] <= lo[k]:
            out[k] = _point_chance(k, lo, hi)
            continue
        start, end = max(0.0, lo[k]), hi[k]
        if end <= start:
            continue
        cuts = np.unique(np.clip(np.r_[start, end, lo, hi], start, end))
        for a, b in itertools.pairwise(cuts):
            d = 0.5 * (b - a) * nodes + 0.5 * (a + b)
            value = np.prod([_cdf(d, lo[j], hi[j]) if hi[j] > lo[j] else np.full(d.size, float(a >= lo[j]))
                             for j in range(k_count) if j != k], axis=0)  # a point's step lies on a cut
            out[k] += 0.5 * (b - a) * float(np.sum(weights * value)) / (hi[k] - lo[k])
    return out


@functools.lru_cache(maxsize=8)
def _gauss_legendre(degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights of ``degree`` (computed once: the same arrays every call)."""
    nodes, weights = np.polynomial.legendre.leggauss(degree)
    nodes.flags.writeable = weights.flags.writeable = False
    return nodes, weights


def _cdf(d: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """P(D < d) for D uniform on [lo, hi] (a point mass when hi <= lo)."""
    if hi <= lo:
        return (d > lo).astype(np.float64)
    return np.clip((d - lo) / (hi - lo), 0.0, 1.0)


def _point_chance(k: int, lo: np.ndarray, hi: np.ndarray) -> float:
    """A task with no spread: it wins if its value is positive and above the others (ties with points split)."""
    d = lo[k]
    if d <= 0.0:
        return 0.0
    chance, tied = 1.0, 1
    for j in range(lo.size):
        if j == k:
            continue
        if hi[j] <= lo[j]:
            if lo[j] > d:
                return 0.0
            tied += int(lo[j] == d)
        else:
            chance *= float(_cdf(np.array([d]), lo[j], hi[j])[0])
    return chance / tied


@njit(cache=True)
def _two_task_equilibria(low: np.ndarray, high: np.ndarray, theta: np.ndarray, n_present: np.ndarray,
                         nodes: np.ndarray) -> np.ndarray:
    """N P_k(theta) per row of ``theta`` (T, 2): :meth:`TasksResponseThreshold.equilibrium`, operation for operation."""
    out = np.empty(theta.shape)
    lo, hi, chances = np.empty(2), np.empty(2), np.empty(2)
    for t in range(theta.shape[0]):
        for k in range(2):
            signal = 1.0 - theta[t, k]
            lo[k], hi[k] = low[k] - signal, high[k] - signal
        _two_winning_chances(lo, hi, nodes, chances)
        for k in range(2):
            out[t, k] = n_present[t] * chances[k]
    return out


@njit(cache=True)
def _two_winning_chances(lo: np.ndarray, hi: np.ndarray, nodes: np.ndarray, out: np.ndarray) -> None:
    """:func:`winning_chances` for K = 2 (Gauss-Legendre of degree 2: both weights 1)."""
    cuts = np.empty(6)
    for k in range(2):
        j = 1 - k
        out[k] = 0.0
        if hi[k] <= lo[k]:  # _point_chance
            d = lo[k]
            if d <= 0.0:
                continue
            if hi[j] <= lo[j]:
                if lo[j] > d:
                    continue
                out[k] = 1.0 / (2 if lo[j] == d else 1)
            else:
                out[k] = min(max((d - lo[j]) / (hi[j] - lo[j]), 0.0), 1.0)
            continue
        start = lo[k] if lo[k] > 0.0 else 0.0
        end = hi[k]
        if end <= start:
            continue
        cuts[0], cuts[1], cuts[2], cuts[3], cuts[4], cuts[5] = start, end, lo[0], lo[1], hi[0], hi[1]
        for m in range(6):
            cuts[m] = min(max(cuts[m], start), end)
        unique, count = _sorted_unique(cuts)
        for m in range(count - 1):
            a, b = unique[m], unique[m + 1]
            total = 0.0
            for node in nodes:
                d = 0.5 * (b - a) * node + 0.5 * (a + b)
                if hi[j] > lo[j]:
                    value = min(max((d - lo[j]) / (hi[j] - lo[j]), 0.0), 1.0)
                else:
                    value = 1.0 if a >= lo[j] else 0.0
                total += 1.0 * value
            out[k] += 0.5 * (b - a) * total / (hi[k] - lo[k])


@njit(cache=True)
def _sorted_unique(cuts: np.ndarray) -> tuple[np.ndarray, int]:
    """``np.unique(cuts)``'s values in place (sorted, each once) and how many: no array made (NaN: np.unique's)."""
    for m in range(cuts.size):
        if math.isnan(cuts[m]):
            unique = np.unique(cuts)
            return unique, unique.size
    for m in range(1, cuts.size):  # insertion sort: six values
        value, i = cuts[m], m
        while i > 0 and cuts[i - 1] > value:
            cuts[i] = cuts[i - 1]
            i -= 1
        cuts[i] = value
    count = 1
    for m in range(1, cuts.size):
        if cuts[m] != cuts[count - 1]:
            cuts[count] = cuts[m]
            count += 1
    return cuts, count
