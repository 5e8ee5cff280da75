"""The multi-task authority's epoch in compiled code: its demands and its exact assignment program.

:func:`demands` is :meth:`.centralised.TasksCentralised.demands` on the
equilibrium's counts (the least-wanted last robots dropped one by one while
the demands exceed the idle robots), and :func:`plan` is
:func:`.centralised.solve_task_assignment`: the same square matrix, entry
for entry (NumPy's |z|, :mod:`colony_abm.mechanisms.cabs`; task k's sites as ceil(d_k / F_k) slots each, the "stay idle"
columns, the filler rows), solved by :func:`colony_abm.mechanisms.lsap.assign`,
SciPy's algorithm step for step. Both give the Python code's values, bit for
bit (tests/test_central_compiled.py), so that the kernel can plan an epoch
itself (core/tasks/allocation.py) and Python plans the same way.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm.mechanisms.cabs import absolute
from colony_abm.mechanisms.lsap import assign


@njit(cache=True)
def demands(counts: np.ndarray, active: np.ndarray, idle: int, d: np.ndarray) -> None:
    """d_k = max(0, ceil(m_k - 1e-9) - n_k) into ``d``, cut to ``idle`` in all (ties: the later task)."""
    total = 0
    for k in range(counts.size):
        d[k] = int(max(0.0, float(math.ceil(counts[k] - 1e-9)) - active[k]))
        total += d[k]
    while total > idle:
        best, at = math.inf, -1
        for k in range(counts.size):
            slack = (counts[k] - active[k]) - float(d[k] - 1) if d[k] > 0 else math.inf
            if slack <= best:
                best, at = slack, k
        d[at] -= 1
        total -= 1


@njit(cache=True)
def plan(robots: np.ndarray, sites: np.ndarray, starts: np.ndarray, cost: np.ndarray, d: np.ndarray,
         form: int, rows: np.ndarray, tasks: np.ndarray, chosen: np.ndarray) -> int:
    """The program of :func:`.centralised.solve_task_assignment`; return how many robots it sends (-1: infeasible).

    ``robots`` (n,) complex, task k's sites ``sites[starts[k]:starts[k + 1]]``,
    ``cost`` (n, K), ``d`` (K,) the robots each task gets (0 for a task without
    sites; at most n in all), ``form`` NumPy's form of |z| (:func:`colony_abm.mechanisms.cabs.numpy_form`,
    so that the weights are ``np.abs``'s). Robot row, task and site (within its task) of
    each robot sent, rows ascending, into ``rows``, ``tasks`` and ``chosen``.
    """
    n, k_count = robots.size, d.size
    caps = np.zeros(k_count, dtype=np.int64)
    slots = fillers = wanted = 0
    for k in range(k_count):
        f = starts[k + 1] - starts[k]
        if d[k] > 0:
            caps[k] = -(-d[k] // f)
            slots += f * caps[k]
            fillers += f * caps[k] - d[k]
            wanted += d[k]
    if wanted == 0:
        return 0
    idle_columns = n - wanted
    matrix = np.zeros((n + fillers, slots + idle_columns))
    owner, site_of = np.empty(slots, dtype=np.int64), np.empty(slots, dtype=np.int64)
    col, filler = 0, n
    for k in range(k_count):
        if d[k] == 0:
            continue
        first, f, cap = col, starts[k + 1] - starts[k], caps[k]
        for s in range(f):
            site = sites[starts[k] + s]
            for i in range(n):
                weight = cost[i, k] * absolute(robots[i] - site, form)
                for c in range(cap):
                    matrix[i, col + c] = weight
            for c in range(cap):
                owner[col + c], site_of[col + c] = k, s
            col += cap
        for _ in range(f * cap - d[k]):  # a filler row takes task k's slots (cost 0) and nothing else
            matrix[filler, :] = math.inf
            matrix[filler, first:col] = 0.0
            filler += 1
    col4row = np.empty(matrix.shape[0], dtype=np.int64)
    if not assign(matrix, col4row):
        return -1
    sent = 0
    for i in range(n):
        if col4row[i] < slots:
            rows[sent], tasks[sent], chosen[sent] = i, owner[col4row[i]], site_of[col4row[i]]
            sent += 1
    return sent
