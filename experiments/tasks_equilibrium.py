"""The two-task negative-feedback game's equilibrium against a brute-force search over mixed strategies.

For a two-task colony (forage: c = 1, kappa = 0.25, lambda = 5.5, the paper's;
survey: c = 1, kappa = 0.25, lambda = 3, or dearer) of N = 12 robots, at several
states, it prints the equilibrium the solver finds (closed form or numerical),
the strategy of least exploitability on the grid of every mixed strategy whose
probabilities are multiples of 1 / STEPS, the largest gap between the two, and
the exploitability of each (e = what a robot gains by deviating; 0 at an
equilibrium). The grid is searched by ``colony_abm.theory.tasks.brute_force``,
whose utilities are computed apart from the solver's.

    python experiments/tasks_equilibrium.py [--steps 1000] [--robots 12]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from colony_abm.mechanisms.multitask.negative_feedback import NegativeTask, TasksNegativeFeedback
from colony_abm.theory import tasks

FORAGE = NegativeTask("forage", 1.0, 0.25, 5.5)
SURVEY = NegativeTask("survey", 1.0, 0.25, 3.0)
DEAR_SURVEY = NegativeTask("survey", 5.0, 0.25, 3.0)

CASES = [  # (what it shows, the survey task, theta, robots already active)
    ("idle robots to spare", SURVEY, (0.5, 0.5), (0, 0)),
    ("some already active", SURVEY, (0.6, 0.4), (3, 1)),
    ("robots scarce: idle leaves", SURVEY, (0.748, 0.748), (0, 0)),
    ("survey dominant over idling", SURVEY, (0.2, 0.9), (0, 0)),
    ("survey without urgency: leaves", SURVEY, (0.5, -0.5), (0, 0)),
    ("survey far too dear: leaves", DEAR_SURVEY, (0.5, 0.5), (0, 0)),
    ("a tie of identical tasks", NegativeTask("survey", 1.0, 0.25, 5.5), (0.6, 0.6), (0, 0)),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=1000, help="grid resolution 1 / STEPS (default 1000)")
    parser.add_argument("--robots", type=int, default=12, help="robots N (default 12)")
    args = parser.parse_args()
    print(f"N = {args.robots}; grid: multiples of 1/{args.steps} over (idle, forage, survey)")
    header = (f"{'case':32} {'method':18} {'support':25} {'solver p (idle, forage, survey)':34} "
              f"{'grid best':23} {'max gap':>8} {'e(solver)':>9} {'e(grid)':>9}")
    print(header)
    print("-" * len(header))
    for label, survey, theta, active in CASES:
        mech = TasksNegativeFeedback(tasks=(FORAGE, survey))
        n, th = np.array(active, dtype=np.float64), np.array(theta)
        eq = mech.solve(n, th, args.robots)
        start = time.perf_counter()
        grid = tasks.brute_force(mech, n, th, args.robots, args.steps)
        seconds = time.perf_counter() - start
        e_solver = float(tasks.exploitability(mech, eq.probabilities, n, th, args.robots)[0])
        support = ", ".join(mech.task_names[k] for k in eq.support) + ("" if eq.idle_played else " (no idle)")
        p = ", ".join(f"{v:.6f}" for v in eq.probabilities)
        best = ", ".join(f"{v:.3f}" for v in grid.best)
        gap = float(np.abs(grid.best - eq.probabilities).max())
        print(f"{label:32} {eq.method:18} {support:25} {p:34} {best:23} {gap:8.1e} {e_solver:9.1e} "
              f"{grid.exploitability:9.1e}")
        print(f"{'':32} theta = {theta}, active = {active}; expected robots "
              f"{', '.join(f'{c:.4f}' for c in eq.counts)}; level u = {eq.level:.6f}; "
              f"{grid.points:,} grid points in {seconds:.2f} s")


if __name__ == "__main__":
    main()
