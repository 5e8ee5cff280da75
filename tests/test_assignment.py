"""The centralised mechanism's assignment program: the polynomial solver is exact; its n* column.

On seeded random instances of every awkward kind, the linear-assignment
solver's plan is feasible for the program and costs what the MILP's costs
(to 1e-9 relative); on tiny instances both equal an exhaustive search.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import build
from colony_abm.mechanisms.assignment import SOLVERS, solve_assignment, total_cost
from colony_abm.mechanisms.centralised import CentralisedMILP
from colony_abm.mechanisms.contract import ColonyView, MechanismError

Instance = tuple[np.ndarray, np.ndarray, np.ndarray, int]
INSTANCES_PER_KIND = 200


def _points(rng: np.random.Generator, k: int, scale: float) -> np.ndarray:
    return rng.uniform(-scale, scale, k) + 1j * rng.uniform(-scale, scale, k)


def generic(rng: np.random.Generator) -> Instance:
    """Continuous positions and costs: the optimum is unique (almost surely)."""
    n, f = int(rng.integers(1, 16)), int(rng.integers(1, 8))
    return _points(rng, n, 5), _points(rng, f, 25), rng.uniform(0.5, 1.5, n), int(rng.integers(1, n + 1))


def ties(rng: np.random.Generator) -> Instance:
    """Robots stacked on a few integer points, sources duplicated, two costs: many equal optima."""
    n, f = int(rng.integers(1, 16)), int(rng.integers(1, 8))
    spots = rng.integers(-2, 3, (3, 2)) @ np.array([1, 1j])
    robots = spots[rng.integers(0, 3, n)]
    sources = rng.integers(-4, 5, (max(1, f // 2), 2)) @ np.array([1, 1j])
    return robots, sources[rng.integers(0, sources.size, f)], rng.choice([0.5, 1.0], n), int(rng.integers(1, n + 1))


def crowded(rng: np.random.Generator) -> Instance:
    """Many more robots than slots: F ceil(m / F) is far below n."""
    n, f = int(rng.integers(10, 30)), int(rng.integers(1, 4))
    return _points(rng, n, 5), _points(rng, f, 25), rng.uniform(0.5, 1.5, n), int(rng.integers(1, 4))


def short(rng: np.random.Generator) -> Instance:
    """Fewer robots than required (m > n): all are sent."""
    n, f = int(rng.integers(0, 6)), int(rng.integers(1, 8))
    return _points(rng, n, 5), _points(rng, f, 25), rng.uniform(0.5, 1.5, n), n + int(rng.integers(1, 6))


def no_sources(rng: np.random.Generator) -> Instance:
    """No source present: nothing can be sent."""
    n = int(rng.integers(0, 10))
    return _points(rng, n, 5), np.zeros(0, dtype=complex), rng.uniform(0.5, 1.5, n), int(rng.integers(0, 10))


def nothing_asked(rng: np.random.Generator) -> Instance:
    """m = 0 (or below, as k - n_active may be): nothing is sent."""
    robots, sources, cost, _ = generic(rng)
    return robots, sources, cost, -int(rng.integers(0, 3))


def signed_costs(rng: np.random.Generator) -> Instance:
    """Costs zero or negative (robots.cost_spread may exceed c_a): the count m still binds."""
    robots, sources, _, m = generic(rng)
    return robots, sources, rng.choice([-1.0, 0.0, 0.7], robots.size), m


KINDS: dict[str, Callable[[np.random.Generator], Instance]] = {
    f.__name__: f for f in (generic, ties, crowded, short, no_sources, nothing_asked, signed_costs)}


def weights(robots: np.ndarray, sources: np.ndarray, cost: np.ndarray) -> np.ndarray:
    return cost[:, None] * np.abs(robots[:, None] - sources[None, :])


def assert_feasible(plan: tuple[np.ndarray, np.ndarray], robots: np.ndarray, sources: np.ndarray,
                    m: int) -> None:
    """Each robot at most once, each source at most ceil(m / F), min(m, n) sent if any source."""
    rows, cols = plan
    sent = min(max(m, 0), robots.size) if sources.size else 0
    assert rows.size == cols.size == sent
    assert np.unique(rows).size == rows.size and np.all(np.diff(rows) > 0)  # distinct, ascending
    if sent:
        assert rows.min() >= 0 and rows.max() < robots.size
        assert cols.min() >= 0 and cols.max() < sources.size
        assert np.bincount(cols, minlength=sources.size).max() <= math.ceil(sent / sources.size)


@pytest.mark.parametrize("kind", KINDS)
def test_the_assignment_solver_costs_what_the_milp_costs(kind):
    rng = np.random.default_rng([12, list(KINDS).index(kind)])
    for _ in range(INSTANCES_PER_KIND):
        robots, sources, cost, m = KINDS[kind](rng)
        fast = solve_assignment(robots, sources, cost, m, solver="assignment")
        exact = solve_assignment(robots, sources, cost, m, solver="milp")
        assert_feasible(fast, robots, sources, m)
        assert_feasible(exact, robots, sources, m)
        if sources.size:
            w = weights(robots, sources, cost)
            assert total_cost(w, *fast) == pytest.approx(total_cost(w, *exact), rel=1e-9, abs=1e-12)


def test_at_least_a_thousand_instances_are_compared():
    assert len(KINDS) * INSTANCES_PER_KIND >= 1000


@pytest.mark.parametrize("solver", SOLVERS)
def test_both_solvers_find_the_optimum_of_an_exhaustive_search(solver):
    rng = np.random.default_rng(7)
    for _ in range(150):
        robots, sources, cost, m = (ties if rng.random() < 0.5 else generic)(rng)
        robots, cost, sources = robots[:5], cost[:5], sources[:3]
        m = min(m, robots.size)
        cap, w = math.ceil(m / sources.size), weights(robots, sources, cost)
        best = min(sum(w[i, j] for i, j in zip(pick, to, strict=True))
                   for pick in itertools.combinations(range(robots.size), m)
                   for to in itertools.product(range(sources.size), repeat=m)
                   if max(np.bincount(to, minlength=1)) <= cap)
        plan = solve_assignment(robots, sources, cost, m, solver=solver)
        assert total_cost(w, *plan) == pytest.approx(best, rel=1e-9, abs=1e-12)


def test_without_ties_both_solvers_send_the_same_robots_to_the_same_sources():
    rng = np.random.default_rng(5)
    mechs = {s: build("centralised", {"solver": s}) for s in SOLVERS}
    for _ in range(200):
        robots, sources, cost, _ = generic(rng)
        view = ColonyView(np.sort(rng.choice(40, robots.size, replace=False)), robots, cost, sources,
                          n_active=int(rng.integers(0, 3)), n_present=40, theta=float(rng.uniform(0.3, 0.8)))
        fast, exact = (mechs[s].assign(view) for s in SOLVERS)
        assert np.array_equal(fast.robots, exact.robots)
        assert np.array_equal(fast.targets, exact.targets)


def test_the_polynomial_solver_is_the_default_and_the_milp_one_setting_away():
    assert build("centralised", {}).solver == "assignment"
    assert build("centralised", {"solver": "milp"}).solver == "milp"


def test_an_unknown_solver_is_named_in_one_line():
    with pytest.raises(ScenarioError, match=r"^mechanism.params.solver: must be one of assignment, milp, got 'lp'$"):
        build("centralised", {"solver": "lp"})
    with pytest.raises(MechanismError, match="unknown solver 'lp'"):
        solve_assignment(np.zeros(2, dtype=complex), np.ones(1, dtype=complex), np.ones(2), 1, solver="lp")


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.75, 1.0), st.floats(0.01, 8.0), st.floats(0.5, 3.0),
       st.lists(st.floats(-2.0, 3.0, allow_nan=False), min_size=1, max_size=40))
def test_centralised_target_for_a_column_equals_it_value_by_value(kappa, lam, cost, thetas):
    mech = CentralisedMILP(cost=cost, kappa=kappa, lam=lam)
    theta = np.array([*thetas, cost - kappa, np.nextafter(cost - kappa, 9.0)])
    n_present = np.arange(theta.size) % 13
    expected = [mech.equilibrium(float(t), int(n)) for t, n in zip(theta, n_present, strict=True)]
    np.testing.assert_array_equal(mech.equilibria(theta, n_present), expected)
