"""Centralised assignment: one authority solves an assignment program each decision epoch.

The paper's MILP row. Every ``epoch`` seconds the colony decides how many
robots should be active, k = ceil(n*(theta)) (the same target as the
negative-feedback equilibrium, so the two differ only in *how* robots are
chosen), and, if fewer are active, sends m = min(k - n_active, idle robots)
idle robots to sources by solving

    minimise    sum_ij  c_i * d_ij * x_ij
    subject to  sum_j x_ij <= 1                 each robot to at most one source
                sum_i x_ij <= ceil(m / F)       spread over the F sources present
                sum_ij x_ij  = m
                x_ij in {0, 1}

with d_ij the distance from robot i to source j and c_i the robot's own cost
(the robots' costs are data). ``solver`` chooses how (``assignment.py``):
``"assignment"`` (the default) solves it exactly in polynomial time as a
linear assignment problem (the program is a transportation problem, totally
unimodular); ``"milp"`` hands the integer program to HiGHS through
``scipy.optimize.milp``, as the paper's table does. Both reach the same
optimal cost; they may differ only in which of several equal-cost optima
they return. A robot sent is told where its source is (its memory is set to
it) and then forages as any robot does. After a delivery a robot goes idle:
only the authority sends robots out.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.assignment import SOLVERS, solve_assignment
from colony_abm.mechanisms.contract import Assignment, Centralised, ColonyView

__all__ = ["CentralisedMILP", "solve_assignment"]


@dataclass(frozen=True)
class CentralisedMILP(Centralised):
    """A central assignment program sends the cheapest robots to the nearest sources."""

    cost: float = 1.0
    kappa: float = 0.25
    lam: float = 5.5
    epoch: float = 5.0
    time_limit: float = 10.0   # seconds, for the MILP only
    solver: str = "assignment"  # or "milp" (see colony_abm/mechanisms/assignment.py)

    name: ClassVar[str] = "centralised"
    aliases: ClassVar[dict[str, str]] = {"lambda": "lam"}
    # Up to kappa = c_a = 1, where its target is every robot present: it keeps few robots busy (each
    # sent to a known source), so with the CBF filter it needs kappa near 1 to match negative feedback.
    calibration_parameter: ClassVar[str] = "kappa"
    calibration_range: ClassVar[tuple[float, float]] = (-0.75, 1.0)

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ScenarioError(
                f"mechanism.params.solver: must be one of {', '.join(SOLVERS)}, got {self.solver!r}")

    def target(self, theta: float, n_present: int) -> int:
        """k = ceil(n*(theta)), capped at the robots present."""
        gap = self.cost - self.kappa - theta
        ratio = gap / self.lam if self.lam > 0 else 0.0
        if gap <= 0 or ratio <= 0:  # a gap of a few ulps over lambda underflows to 0: every robot, too
            return n_present
        n_star = -math.log(ratio) - 1.0
        return int(min(n_present, max(0, math.ceil(n_star - 1e-9))))

    def equilibrium(self, theta: float, n_present: int) -> float:
        return float(self.target(theta, n_present))

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, equal value for value.

        NumPy's arithmetic is the same IEEE operations in :meth:`target`'s
        order; the logarithm is ``math.log`` value by value (NumPy's may
        differ from it in the last bit).
        """
        present = np.asarray(n_present, dtype=np.float64)
        gap = self.cost - self.kappa - np.asarray(theta, dtype=np.float64)
        ratio = gap / self.lam if self.lam > 0 else np.zeros(gap.shape)
        mixed = (gap > 0.0) & (ratio > 0.0)
        n_star = np.zeros(gap.shape)
        n_star[mixed] = [-math.log(x) - 1.0 for x in ratio[mixed].tolist()]
        target = np.minimum(present, np.maximum(0.0, np.ceil(n_star - 1e-9)))
        return np.where(mixed, target, present)

    def sends_nobody(self, theta: float, n_present: int, n_active: int, n_idle: int) -> bool:
        """Whether :meth:`assign` sends no one: enough robots active, or none idle."""
        return min(self.target(theta, n_present) - n_active, n_idle) <= 0

    def assign(self, view: ColonyView) -> Assignment:
        """Solve the assignment program for this epoch (nothing to do if enough are active)."""
        m = min(self.target(view.theta, view.n_present) - view.n_active, view.idle.size)
        if m <= 0 or view.sources.size == 0:
            return Assignment(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.complex128))
        start = time.perf_counter()
        chosen, source = solve_assignment(view.positions, view.sources, view.cost, m, self.time_limit,
                                          self.solver)
        seconds = time.perf_counter() - start
        return Assignment(view.idle[chosen], view.sources[source], seconds)
