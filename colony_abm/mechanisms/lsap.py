"""The linear assignment problem in compiled code, step for step SciPy's ``linear_sum_assignment``.

:func:`assign` solves min sum_i cost[i, col[i]] over injective col for a
matrix with no more rows than columns, by the shortest augmenting path of
Crouse (2016) exactly as SciPy's ``rectangular_lsap.cpp`` does it (SciPy
1.17's: on the matrix as given; later versions shift it by its least entry
first, which can break ties otherwise), the rows taken in order, the columns
scanned in descending order, a tie for the shortest path broken toward a
column no row holds yet, the duals updated in SciPy's order. The same
floating-point operations in the same order give the same assignment, ties
and all (tests compare them on random, tied and infeasible instances).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def assign(cost: np.ndarray, col4row: np.ndarray) -> bool:
    """Row i's column into ``col4row[i]`` (cost (nr, nc), nr <= nc); False where SciPy would raise.

    SciPy raises for a NaN or -inf entry, and for an infeasible matrix (every
    remaining path of infinite cost); ``col4row`` is then undefined.
    """
    nr, nc = cost.shape
    if nr == 0 or nc == 0:
        return True
    for i in range(nr):
        for j in range(nc):
            if cost[i, j] != cost[i, j] or cost[i, j] == -math.inf:
                return False
    u, v = np.zeros(nr), np.zeros(nc)
    shortest = np.empty(nc)
    path = np.full(nc, -1, dtype=np.int64)
    row4col = np.full(nc, -1, dtype=np.int64)
    col4row[:] = -1
    in_rows, in_cols = np.zeros(nr, dtype=np.bool_), np.zeros(nc, dtype=np.bool_)
    remaining = np.empty(nc, dtype=np.int64)
    for row in range(nr):
        least_path, sink = _augmenting_path(cost, u, v, path, row4col, shortest, row, in_rows, in_cols,
                                            remaining)
        if sink < 0:
            return False
        u[row] += least_path
        for i in range(nr):
            if in_rows[i] and i != row:
                u[i] += least_path - shortest[col4row[i]]
        for j in range(nc):
            if in_cols[j]:
                v[j] -= least_path - shortest[j]
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            col4row[i], j = j, col4row[i]
            if i == row:
                break
    return True


@njit(cache=True)
def _augmenting_path(cost: np.ndarray, u: np.ndarray, v: np.ndarray, path: np.ndarray, row4col: np.ndarray,
                     shortest: np.ndarray, i: int, in_rows: np.ndarray, in_cols: np.ndarray,
                     remaining: np.ndarray) -> tuple[float, int]:
    """SciPy's ``augmenting_path`` from row i: (the path's reduced cost, its sink column, -1 if infeasible)."""
    nc = cost.shape[1]
    least_path = 0.0
    left = nc
    for it in range(nc):
        remaining[it] = nc - it - 1
    in_rows[:] = False
    in_cols[:] = False
    shortest[:] = math.inf
    sink = -1
    while sink == -1:
        index, lowest = -1, math.inf
        in_rows[i] = True
        for it in range(left):
            j = remaining[it]
            r = least_path + cost[i, j] - u[i] - v[j]
            if r < shortest[j]:
                path[j] = i
                shortest[j] = r
            if shortest[j] < lowest or (shortest[j] == lowest and row4col[j] == -1):
                lowest = shortest[j]
                index = it
        least_path = lowest
        if least_path == math.inf:
            return least_path, -1
        j = remaining[index]
        if row4col[j] == -1:
            sink = j
        else:
            i = row4col[j]
        in_cols[j] = True
        left -= 1
        remaining[index] = remaining[left]
    return least_path, sink
