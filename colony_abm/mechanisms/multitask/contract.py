"""The multi-task mechanism contract: K tasks, and an idle robot choosing among idle and each task.

It extends :mod:`colony_abm.mechanisms.contract` from one task to K. Every
quantity that was a number for one task is an array with one entry per task,
in the order of the mechanism's ``tasks``:

- ``n[k]``: the *other* robots active on task k (as the deciding robot observes them);
- ``theta[k]``: task k's urgency (its own signal);
- ``cost[k]``: the deciding robot's own cost of task k (default: the task's).

A **decentralised** multi-task mechanism gives, for one robot,
``probabilities(n, theta, n_present, cost)``: an array of K + 1 numbers, the
chance of staying idle (entry 0) and of starting task k (entry k + 1); they
sum to 1. ``choices(decision)`` gives one such row per deciding robot.
A **centralised** one returns from ``assign(view)`` the idle robots to send,
the task of each and its target.

The framework checks at once what a mechanism returns
(:func:`checked_task_probabilities`, :func:`checked_task_assignment`): a NaN, a
value outside [0, 1], a row that does not sum to 1, a wrong shape, a task
index out of range or a robot that is not idle raises :class:`MechanismError`
naming the mechanism. For K = 1, entry 1 is the single-task mechanism's
``probability`` (tested value for value for each mechanism that has a
single-task counterpart).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.contract import MechanismError

ROW_TOLERANCE = 1e-9  # how far a row of probabilities may sum from 1 (rounding only)


@dataclass(frozen=True)
class TaskDecision:
    """What the deciding robots know at one decision, one row per robot and one column per task.

    ``robots`` are their indices (shape (R,)); ``n``, ``theta`` and ``cost``
    have shape (R, K); ``attributes`` are per-robot arrays the mechanism asked
    for (see :attr:`MultiTaskDecentralised.robot_attributes`), each (R, K).
    """

    robots: np.ndarray
    n: np.ndarray
    theta: np.ndarray
    n_present: int
    cost: np.ndarray
    attributes: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskColonyView:
    """What a central authority knows at a decision epoch.

    ``idle`` (R,) the idle robots, ``positions`` (R,) theirs (complex),
    ``cost`` (R, K) each one's cost of each task, ``sites[k]`` the complex
    positions a robot of task k can be sent to (task k's sources, cells...),
    ``n_active[k]`` the robots on task k, ``theta[k]`` its urgency.
    """

    idle: np.ndarray
    positions: np.ndarray
    cost: np.ndarray
    sites: tuple[np.ndarray, ...]
    n_active: np.ndarray
    n_present: int
    theta: np.ndarray


@dataclass(frozen=True)
class TaskAssignment:
    """The robots sent (ascending), the task of each (0..K-1) and the site each is sent to."""

    robots: np.ndarray
    tasks: np.ndarray
    targets: np.ndarray
    solve_seconds: float = 0.0


def distinct_names(names: list[str], where: str) -> None:
    """At least one task, and no two tasks of the same name (one line naming ``where`` otherwise)."""
    if not names:
        raise ScenarioError(f"{where}: needs at least one task")
    for i, name in enumerate(names):
        if name in names[:i]:
            raise ScenarioError(f"{where}[{i}].name: task names must be distinct, {name!r} is used twice")


class _TaskDefaults:
    """What every multi-task mechanism shares: its tasks, no per-robot arrays, no notes.

    A subclass has a field ``tasks``: a tuple of per-task parameter sections,
    each with a ``name``.
    """

    tasks: tuple[Any, ...]
    robot_attributes: ClassVar[tuple[str, ...]] = ()

    @property
    def task_names(self) -> tuple[str, ...]:
        """The tasks' names, in order (entry k + 1 of a row of probabilities is task k)."""
        return tuple(t.name for t in self.tasks)

    @property
    def task_count(self) -> int:
        """K, the number of tasks."""
        return len(self.tasks)

    def default_costs(self) -> np.ndarray:
        """Each task's own cost c_k (a robot's cost when it has none of its own)."""
        return np.array([getattr(t, "cost", 0.0) for t in self.tasks], dtype=np.float64)

    def robot_values(self, robots: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Per-robot arrays (robots, K) named in ``robot_attributes``, drawn once per run."""
        return {}

    def equilibrium(self, theta: np.ndarray, n_present: int) -> np.ndarray:
        """The robots it aims for on each task at urgencies ``theta`` (K,), NaN where none is defined."""
        return np.full(self.task_count, math.nan)

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a timeseries: ``theta`` (T, K), ``n_present`` (T,) -> (T, K)."""
        rows = [self.equilibrium(np.asarray(t, dtype=np.float64), int(n))
                for t, n in zip(np.asarray(theta), np.asarray(n_present).tolist(), strict=True)]
        return np.array(rows, dtype=np.float64).reshape(len(rows), self.task_count)

    def notes(self) -> list[str]:
        return []


class MultiTaskDecentralised(_TaskDefaults):
    """Base of multi-task mechanisms where every idle robot chooses for itself.

    A subclass gives :meth:`probabilities` for one robot; it may override
    :meth:`choices` with a vectorised version (the default asks robot by
    robot). ``uniform`` says the row depends on nothing but (n, theta,
    n_present, cost): the framework may then ask once per step.
    """

    kind: ClassVar[str] = "decentralised"
    uniform: ClassVar[bool] = True
    feedback: ClassVar[str] = "negative"

    def probabilities(self, n: np.ndarray, theta: np.ndarray, n_present: int,
                      cost: np.ndarray | None = None) -> np.ndarray:
        """(K + 1,): P(stay idle), then P(start task k) for k = 0..K-1; they sum to 1."""
        raise NotImplementedError

    def choices(self, decision: TaskDecision) -> np.ndarray:
        """(R, K + 1): one row of :meth:`probabilities` per deciding robot."""
        rows = [self.probabilities(n, t, decision.n_present, c)
                for n, t, c in zip(decision.n, decision.theta, decision.cost, strict=True)]
        return np.array(rows, dtype=np.float64).reshape(len(rows), self.task_count + 1)


class MultiTaskCentralised(_TaskDefaults):
    """Base of multi-task mechanisms where one authority sends idle robots to tasks."""

    kind: ClassVar[str] = "centralised"
    uniform: ClassVar[bool] = False
    feedback: ClassVar[str] = "central"

    def assign(self, view: TaskColonyView) -> TaskAssignment:
        """The idle robots to send (each from ``view.idle``), the task of each and its site."""
        raise NotImplementedError


def _check_row_shape(mechanism: Any, p: np.ndarray, rows: int) -> None:
    want = (rows, mechanism.task_count + 1)
    if p.shape != want:
        raise MechanismError(f"mechanism {mechanism.name!r} returned probabilities of shape {p.shape} "
                             f"for {rows} deciding robots and {mechanism.task_count} tasks (want {want})")


def check_rows(mechanism: Any, p: np.ndarray, robots: np.ndarray) -> np.ndarray:
    """Reject a NaN, a value outside [0, 1] or a row not summing to 1; name the robot."""
    bad = ~((p >= 0.0) & (p <= 1.0))
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise MechanismError(f"mechanism {mechanism.name!r} returned p = {float(p[i, j])!r} for robot "
                             f"{int(robots[i])}, choice {j}; a probability must lie in [0, 1]")
    off = np.abs(p.sum(axis=1) - 1.0) > ROW_TOLERANCE
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise MechanismError(f"mechanism {mechanism.name!r} returned probabilities summing to "
                             f"{float(p[i].sum())!r} for robot {int(robots[i])}; they must sum to 1")
    return p


def checked_task_probabilities(mechanism: Any, decision: TaskDecision) -> np.ndarray:
    """Ask for one row per deciding robot (idle, then each task); reject what the framework cannot use."""
    p = np.asarray(mechanism.choices(decision), dtype=np.float64)
    _check_row_shape(mechanism, p, decision.robots.size)
    return check_rows(mechanism, p, decision.robots)


def checked_task_assignment(mechanism: Any, plan: TaskAssignment, idle: np.ndarray) -> TaskAssignment:
    """Validate a central plan: distinct idle robots, ascending, each with a task in 0..K-1 and a site."""
    robots = np.asarray(plan.robots, dtype=np.int64).ravel()
    tasks = np.asarray(plan.tasks, dtype=np.int64).ravel()
    targets = np.asarray(plan.targets).ravel()
    if not robots.size == tasks.size == targets.size:
        raise MechanismError(f"mechanism {mechanism.name!r} sent {robots.size} robots with {tasks.size} "
                             f"tasks and {targets.size} targets")
    sent = robots.tolist()  # Python sets: a colony's few robots cost less than np.unique and np.setdiff1d
    if len(set(sent)) != len(sent):
        raise MechanismError(f"mechanism {mechanism.name!r} sent the same robot twice: {sent}")
    wrong = set(sent).difference(np.asarray(idle).tolist())
    if wrong:
        raise MechanismError(f"mechanism {mechanism.name!r} sent robot {min(wrong)}, which is not idle")
    if tasks.size and not (tasks.min() >= 0 and tasks.max() < mechanism.task_count):
        raise MechanismError(f"mechanism {mechanism.name!r} sent a robot to task {int(tasks.max())}; "
                             f"the tasks are 0..{mechanism.task_count - 1}")
    order = np.argsort(robots, kind="stable")
    return TaskAssignment(robots[order], tasks[order], targets[order], plan.solve_seconds)
