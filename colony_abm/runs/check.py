"""``check_mechanism``: the public checker of the mechanism contract.

The tests run it over every registered mechanism, so a new mechanism is
tested by being registered. It raises :class:`MechanismError` with a
message naming the mechanism and the first broken rule.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from colony_abm.mechanisms.contract import (
    Decision,
    MechanismError,
    checked_assignment,
    checked_probabilities,
    checked_probability,
)

THETAS = (-2.0, -0.5, 0.0, 0.1, 0.25, 0.5, 0.7, 0.74, 0.75, 0.76, 0.9, 1.0, 1.5, 3.0)


def check_mechanism(mechanism: Any, robots: int = 12, simulate: bool = True) -> None:
    """Check that ``mechanism`` (an instance, or a registered name) keeps the contract.

    - it has a ``name``, a ``kind`` and ``notes()`` returning strings;
    - decentralised: ``probability`` is a number in [0, 1] for every n in 0..N and
      theta well outside [0, 1]; ``probabilities`` gives one such number per robot,
      and agrees with ``probability`` for a mechanism that declares itself uniform;
    - centralised: ``assign`` sends distinct idle robots;
    - ``equilibrium`` lies in [0, N] (or is NaN: none defined), and ``equilibria``
      gives the same values for a whole column;
    - per-robot attributes it declares come back with one value per robot;
    - the same inputs give the same outputs, and (``simulate``) a short `paper` run completes.
    """
    from colony_abm.mechanisms import registry

    mech = registry.build(mechanism, {}) if isinstance(mechanism, str) else mechanism
    label = getattr(mech, "name", type(mech).__name__)
    _require(isinstance(label, str) and bool(label), label, "has no name")
    _require(getattr(mech, "kind", None) in ("decentralised", "centralised"), label,
             "kind must be 'decentralised' or 'centralised'")
    _require(all(isinstance(line, str) for line in mech.notes()), label, "notes() must return strings")
    rng = np.random.default_rng(0)
    attrs = mech.robot_values(robots, rng)
    for name in mech.robot_attributes:
        _require(name in attrs and np.shape(attrs[name]) == (robots,), label,
                 f"robot attribute {name!r} must have one value per robot")
    for theta in THETAS:
        eq = mech.equilibrium(theta, robots)
        _require(math.isnan(eq) or 0.0 <= eq <= robots, label,
                 f"equilibrium({theta}, {robots}) = {eq!r} is outside [0, {robots}]")
    _check_equilibria(mech, label, robots)
    if mech.kind == "decentralised":
        _check_decentralised(mech, label, robots, attrs)
    else:
        _check_centralised(mech, label, robots)
    if simulate:
        _check_run(label, mech)


def _require(ok: bool, label: str, rule: str) -> None:
    if not ok:
        raise MechanismError(f"mechanism {label!r}: {rule}")


def _check_equilibria(mech: Any, label: str, robots: int) -> None:
    """The column version gives what the scalar gives, value for value (the timeseries' n* uses it)."""
    theta = np.repeat(np.r_[THETAS, np.linspace(-1.0, 2.0, 61)], 3)
    n_present = np.resize(np.array([robots, robots // 2, 0]), theta.size)
    column = np.asarray(mech.equilibria(theta, n_present), dtype=np.float64)
    one_by_one = np.array([mech.equilibrium(float(t), int(n)) for t, n in zip(theta, n_present, strict=True)])
    _require(column.shape == theta.shape and bool(np.array_equal(column, one_by_one, equal_nan=True)),
             label, "equilibria disagrees with equilibrium value by value")


def _check_decentralised(mech: Any, label: str, robots: int, attrs: dict[str, np.ndarray]) -> None:
    for theta in THETAS:
        for n in range(robots + 1):
            p = checked_probability(mech, n, theta, robots)
            _require(p == mech.probability(n, theta, robots), label, "probability is not repeatable")
        idle = np.arange(robots)
        decision = Decision(idle, np.full(robots, 3.0), np.full(robots, theta), robots,
                            np.ones(robots), {k: v[idle] for k, v in attrs.items()})
        column = checked_probabilities(mech, decision)
        if mech.uniform:
            one = checked_probability(mech, 3.0, theta, robots, 1.0)
            _require(bool(np.allclose(column, one, rtol=0, atol=1e-12)), label,
                     "probabilities disagree with probability for identical robots")


def _check_centralised(mech: Any, label: str, robots: int) -> None:
    from colony_abm.mechanisms.contract import ColonyView

    rng = np.random.default_rng(1)
    idle = np.arange(robots)
    z = rng.uniform(-4, 4, robots) + 1j * rng.uniform(-4, 4, robots)
    sources = 20 * np.exp(2j * np.pi * np.arange(6) / 6)
    for theta in (0.0, 0.5, 0.9):
        plan = mech.assign(ColonyView(idle, z, np.ones(robots), sources, 0, robots, theta))
        checked_assignment(mech, plan.robots, idle)
        _require(len(plan.targets) == len(plan.robots), label, "one target per robot sent")


def _check_run(label: str, mech: Any) -> None:
    from colony_abm.mechanisms import registry
    from colony_abm.runs.simulation import run

    if registry.names().count(label) == 0:
        return  # an unregistered instance cannot be named in a scenario
    overrides = {"mechanism.name": label, "time.horizon": 120.0, "time.steps": 121,
                 "human.recruitments": [{"time": 60.0, "count": 6, "choice": "random"}]}
    result = run("paper", seed=0, overrides=overrides)
    _require(len(result.timeseries) > 0, label, "a short paper run recorded nothing")
