"""The centralised mechanism's assignment program and its two exact solvers.

Given n idle robots (complex positions, costs c_i), F sources and a count m,
send m robots to sources at least total cost:

    minimise    sum_ij  c_i * d_ij * x_ij
    subject to  sum_j x_ij <= 1                 each robot to at most one source
                sum_i x_ij <= ceil(m / F)       spread over the F sources present
                sum_ij x_ij  = m
                x_ij in {0, 1}

with d_ij = |robot_i - source_j|. Fewer than m robots, or none: as many as
there are (m <- min(m, n), before the capacity is computed, as the mechanism
always does); no sources or m = 0: nothing to send.

Two solvers give the same optimal cost on every instance:

- ``"assignment"`` (the default): a linear assignment problem, solved by
  ``scipy.optimize.linear_sum_assignment`` in polynomial time. Each source
  becomes ceil(m / F) identical slots; n - m "stay idle" columns cost 0;
  F ceil(m / F) - m filler rows may take any slot at cost 0 but no idle
  column. The matrix is square, every idle column must go to a robot, so
  exactly n - m robots stay idle and m fill slots, each robot once and each
  source at most its capacity.
- ``"milp"``: the program itself, HiGHS through ``scipy.optimize.milp`` (the
  paper's MILP row; about N^2.3 in time).

Why the polynomial solver is exact: the program is a transportation problem
(each x_ij has coefficient 1 in one robot row, one source row and the total
row); its constraint matrix is totally unimodular (Ghouila-Houri: in any
set of rows, sign the total row +1 and the others -1 if the set holds it,
else robot rows +1 and source rows -1; every column then sums to -1, 0 or
1), so its linear relaxation has integral optima; and every assignment of
the matrix above is a feasible plan of the same cost, every plan one such
assignment.

Ties (equal-cost optima: robots at the same place, equal costs, a robot
standing on a source) are broken by whatever each solver's search meets
first, deterministically for a given instance: scipy's shortest augmenting
path (rows in index order) for ``"assignment"``, HiGHS's branch and bound
for ``"milp"``. The two may then choose different robots of equal total cost.
"""

from __future__ import annotations

import math

import numpy as np

from colony_abm.mechanisms.contract import MechanismError

SOLVERS = ("assignment", "milp")

Plan = tuple[np.ndarray, np.ndarray]


def solve_assignment(robots: np.ndarray, sources: np.ndarray, cost: np.ndarray, m: int,
                     time_limit: float = 10.0, solver: str = "assignment") -> Plan:
    """The program of the module docstring: (robot rows chosen, ascending; the source of each)."""
    m = min(int(m), robots.size)
    if m <= 0 or sources.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    weights = cost[:, None] * np.abs(robots[:, None] - sources[None, :])
    cap = math.ceil(m / sources.size)
    if solver == "assignment":
        return by_assignment(weights, m, cap)
    if solver == "milp":
        return by_milp(weights, m, cap, time_limit)
    raise MechanismError(f"mechanism 'centralised': unknown solver {solver!r} (known: {', '.join(SOLVERS)})")


def total_cost(weights: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> float:
    """The objective of a plan: sum of c_i d_ij over the robots sent."""
    return float(weights[rows, cols].sum())


def by_assignment(weights: np.ndarray, m: int, cap: int) -> Plan:
    """Exact, polynomial: the square assignment matrix of the module docstring."""
    from scipy.optimize import linear_sum_assignment  # at first use: scipy.optimize takes 0.2 s to import

    n, f = weights.shape
    slots, idle, fillers = f * cap, n - m, f * cap - m
    matrix = np.zeros((n + fillers, slots + idle))
    matrix[:n, :slots] = np.repeat(weights, cap, axis=1)  # slot s belongs to source s // cap
    matrix[n:, slots:] = np.inf                             # a filler never takes an idle column
    rows, cols = linear_sum_assignment(matrix)
    sent = (rows < n) & (cols < slots)
    return rows[sent].astype(np.int64), (cols[sent] // cap).astype(np.int64)


def by_milp(weights: np.ndarray, m: int, cap: int, time_limit: float = 10.0) -> Plan:
    """The integer program itself, by HiGHS (sparse constraints, binary variables)."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import csr_array, eye, hstack, kron

    n, f = weights.shape
    per_robot = kron(eye(n, format="csr"), csr_array(np.ones((1, f))), format="csr")
    per_source = kron(csr_array(np.ones((1, n))), eye(f, format="csr"), format="csr")
    total = csr_array(np.ones((1, n * f)))
    matrix = hstack([per_robot.T, per_source.T, total.T]).T
    lower = np.r_[np.zeros(n), np.zeros(f), m]
    upper = np.r_[np.ones(n), np.full(f, cap), m]
    result = milp(weights.ravel(), constraints=LinearConstraint(matrix, lower, upper),
                  integrality=np.ones(n * f), bounds=Bounds(0, 1),
                  options={"time_limit": time_limit})
    if result.x is None:
        raise MechanismError(f"mechanism 'centralised': the assignment program failed ({result.message})")
    x = np.round(result.x).reshape(n, f).astype(bool)
    rows, cols = np.nonzero(x)
    return rows.astype(np.int64), cols.astype(np.int64)
