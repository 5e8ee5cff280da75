"""``check_task_mechanism``: the public checker of the multi-task contract.

The tests run it over every registered multi-task mechanism, so a new one is
tested by being registered. It raises :class:`MechanismError` naming the
mechanism and the first broken rule. It needs no simulation (the simulation
side of several tasks comes later): it asks the mechanism on a grid of
counts and urgencies and, for a central one, on random colonies.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from colony_abm.mechanisms.contract import MechanismError
from colony_abm.mechanisms.multitask.contract import (
    TaskColonyView,
    TaskDecision,
    check_rows,
    checked_task_assignment,
    checked_task_probabilities,
)

THETAS = (-0.5, 0.0, 0.3, 0.6, 0.75, 0.9, 1.0, 1.5)


def _require(ok: bool, label: str, rule: str) -> None:
    if not ok:
        raise MechanismError(f"mechanism {label!r}: {rule}")


def check_task_mechanism(mechanism: Any, robots: int = 12) -> None:
    """Check that a multi-task mechanism (an instance, or a registered name) keeps the contract.

    - a ``name``, a ``kind``, ``notes()`` of strings, one or more distinctly named tasks;
    - per-robot attributes of shape (robots, K);
    - ``equilibrium`` (K,) in [0, N] or NaN, and ``equilibria`` equal to it row by row;
    - decentralised: every row of ``probabilities`` has K + 1 entries in [0, 1] summing to 1, on a
      grid of counts (totals 0..N - 1) and urgencies; ``choices`` gives one such row per robot and,
      for a uniform mechanism, the row ``probabilities`` gives; the same inputs give the same rows;
    - centralised: ``assign`` sends distinct idle robots, each to a task that has sites, to one of its sites.
    """
    from colony_abm.mechanisms import registry

    mech = registry.build_tasks(mechanism, {}) if isinstance(mechanism, str) else mechanism
    label = getattr(mech, "name", type(mech).__name__)
    _require(getattr(mech, "kind", None) in ("decentralised", "centralised"), label,
             "kind must be 'decentralised' or 'centralised'")
    _require(all(isinstance(line, str) for line in mech.notes()), label, "notes() must return strings")
    names = list(mech.task_names)
    _require(len(names) >= 1 and len(set(names)) == len(names), label, "needs one or more distinct task names")
    k_count = mech.task_count
    attrs = mech.robot_values(robots, np.random.default_rng(0))
    for name in mech.robot_attributes:
        _require(name in attrs and np.shape(attrs[name]) == (robots, k_count), label,
                 f"robot attribute {name!r} must have shape (robots, K) = ({robots}, {k_count})")
    _check_equilibria(mech, label, robots)
    if mech.kind == "decentralised":
        _check_decentralised(mech, label, robots, attrs)
    else:
        _check_centralised(mech, label, robots)


def _grid(k_count: int) -> list[np.ndarray]:
    return [np.array(t, dtype=np.float64) for t in itertools.islice(itertools.product(THETAS, repeat=k_count), 200)]


def _counts(k_count: int, robots: int) -> list[np.ndarray]:
    out = [np.zeros(k_count), np.full(k_count, (robots - 1) // k_count, dtype=np.float64)]
    out.append(np.eye(k_count)[0] * (robots - 1))
    return out


def _check_equilibria(mech: Any, label: str, robots: int) -> None:
    thetas = _grid(mech.task_count)
    rows = [np.asarray(mech.equilibrium(t, robots), dtype=np.float64) for t in thetas]
    for t, eq in zip(thetas, rows, strict=True):
        _require(eq.shape == (mech.task_count,), label, f"equilibrium({t.tolist()}) must have one value per task")
        _require(bool(np.all(np.isnan(eq) | ((eq >= 0.0) & (eq <= robots)))), label,
                 f"equilibrium({t.tolist()}, {robots}) = {eq.tolist()} is outside [0, {robots}]")
    column = np.asarray(mech.equilibria(np.array(thetas), np.full(len(thetas), robots)))
    _require(np.array_equal(column, np.array(rows), equal_nan=True), label,
             "equilibria() must equal equilibrium() row by row")


def _check_decentralised(mech: Any, label: str, robots: int, attrs: dict[str, np.ndarray]) -> None:
    k_count = mech.task_count
    for theta in _grid(k_count):
        for n in _counts(k_count, robots):
            p = np.asarray(mech.probabilities(n, theta, robots), dtype=np.float64)
            _require(p.shape == (k_count + 1,), label, f"probabilities must have K + 1 = {k_count + 1} entries")
            check_rows(mech, p[None, :], np.zeros(1, dtype=np.int64))
            _require(np.array_equal(p, mech.probabilities(n, theta, robots)), label,
                     "the same inputs must give the same probabilities")
    theta = np.full((robots, k_count), 0.6)
    decision = TaskDecision(np.arange(robots), np.zeros((robots, k_count)), theta, robots,
                            np.tile(mech.default_costs(), (robots, 1)), attrs)
    rows = checked_task_probabilities(mech, decision)
    if mech.uniform:
        one = mech.probabilities(np.zeros(k_count), theta[0], robots)
        _require(bool(np.allclose(rows, one[None, :], rtol=0.0, atol=1e-12)), label,
                 "a uniform mechanism's choices() must be its probabilities() for every robot")


def _check_centralised(mech: Any, label: str, robots: int) -> None:
    rng = np.random.default_rng(0)
    k_count = mech.task_count
    for theta in _grid(k_count)[:40]:
        idle = rng.choice(robots, size=int(rng.integers(0, robots + 1)), replace=False)
        sites = tuple(rng.normal(size=int(rng.integers(0, 4))) + 1j * rng.normal(size=1) for _ in range(k_count))
        n_active = np.zeros(k_count, dtype=np.float64)
        view = TaskColonyView(np.sort(idle), rng.normal(size=idle.size) + 0j, np.ones((idle.size, k_count)),
                              sites, n_active, robots, theta)
        plan = checked_task_assignment(mech, mech.assign(view), view.idle)
        for task, target in zip(plan.tasks.tolist(), plan.targets.tolist(), strict=True):
            _require(bool(np.any(sites[task] == target)), label,
                     f"a robot sent to task {task} must go to one of its sites")
