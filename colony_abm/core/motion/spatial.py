"""A spatial index: a uniform grid over the plane, hashed, built by a counting sort.

Points fall into square cells of side ``cell`` (cell (cx, cy) holds the points
with ``floor(x / cell) = cx`` and ``floor(y / cell) = cy``). Rules:

- two points closer than ``cell`` (in x and in y) lie in the same or in
  adjacent cells, so the 3 x 3 block of cells around a point holds every
  point within ``cell`` of it;
- cells are hashed into a table of about twice as many buckets as points, so
  building costs O(n) whatever the arena's size (a dense grid over a
  kilometre-wide arena would cost more to clear than the points it holds);
- a bucket may hold several cells: queries keep only the points of the cell
  asked for, so no point is returned twice;
- within a cell, points come in ascending index order (the sort is stable),
  and :func:`neighbours` returns its candidates sorted, so code that visits
  them reproduces a brute-force loop over ascending indices exactly.

A built grid is the tuple ``(start, items, cx, cy, inv_cell)``: the points of
bucket b are ``items[start[b]:start[b + 1]]``; ``cx``, ``cy`` are every
point's cell (meaningless for excluded points).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros  # LLVM's cttz, for a bitmap's set bits

SMALL = 32  # the most points within() sorts by insertion


@njit(cache=True)
def _table_size(n: int) -> int:
    size = 16
    while size < 2 * n:
        size *= 2
    return size


@njit(cache=True)
def bucket(cx: int, cy: int, mask: int) -> int:
    """The bucket of cell (cx, cy) in a table of mask + 1 buckets."""
    return ((cx * 73856093) ^ (cy * 19349663)) & mask


@njit(cache=True)
def build(z, include, cell):
    """The grid of the points ``z[i]`` with ``include[i]`` (all finite), cells of side ``cell``."""
    n = z.size
    inv = 1.0 / cell
    included = 0
    for i in range(n):
        if include[i]:
            included += 1
    size = _table_size(included)
    mask = size - 1
    cx = np.zeros(n, dtype=np.int64)
    cy = np.zeros(n, dtype=np.int64)
    start = np.zeros(size + 1, dtype=np.int64)
    for i in range(n):
        if include[i]:
            cx[i] = math.floor(z[i].real * inv)
            cy[i] = math.floor(z[i].imag * inv)
            start[bucket(cx[i], cy[i], mask) + 1] += 1
    for b in range(size):
        start[b + 1] += start[b]
    fill = start[:size].copy()
    items = np.empty(included, dtype=np.int64)
    for i in range(n):
        if include[i]:
            b = bucket(cx[i], cy[i], mask)
            items[fill[b]] = i
            fill[b] += 1
    return start, items, cx, cy, inv


@njit(cache=True)
def neighbours(grid, p, after, out):
    """Write into ``out`` the points j > ``after`` in the 3 x 3 cells around ``p``, ascending.

    Returns how many were written. ``out`` must have room for every point.
    """
    inv = grid[4]
    count = block(grid, math.floor(p.real * inv), math.floor(p.imag * inv), 1, after, out)
    insertion_sort(out, count)
    return count


@njit(cache=True)
def block(grid, px, py, k, after, out):
    """Write into ``out`` the points j > ``after`` of the (2k + 1)^2 cells around cell (px, py).

    Unordered; returns how many were written.
    """
    start, items, cx, cy, _ = grid
    mask = start.size - 2
    count = 0
    for qx in range(px - k, px + k + 1):
        for qy in range(py - k, py + k + 1):
            b = bucket(qx, qy, mask)
            for m in range(start[b], start[b + 1]):
                j = items[m]
                if j > after and cx[j] == qx and cy[j] == qy:
                    out[count] = j
                    count += 1
    return count


@njit(cache=True)
def insertion_sort(a, n):
    """Sort ``a[:n]`` in place (fast for the few points of a neighbourhood)."""
    for k in range(1, n):
        v = a[k]
        m = k - 1
        while m >= 0 and a[m] > v:
            a[m + 1] = a[m]
            m -= 1
        a[m + 1] = v


@njit(cache=True)
def within(grid, px, py, k, p, reach2, seen, skip, out, marks):
    """Write into ``out`` the points j != ``skip`` of the (2k + 1)^2 cells around cell (px, py) within reach, ascending.

    Within reach: |seen[j] - p|^2 <= ``reach2``. Returns how many were
    written. ``out`` needs room for every point; ``marks`` is a bitmap of
    (points + 63) // 64 words, zero on entry and again on return. Up to
    SMALL points are sorted by insertion; more (a moving robot's block in a
    crowd holds some 150, where insertion would make about n^2 / 4 moves)
    are read back in order from their bits.
    """
    start, items, cx, cy, _ = grid
    mask = start.size - 2
    count, low, high = 0, marks.size, -1
    for qx in range(px - k, px + k + 1):
        for qy in range(py - k, py + k + 1):
            b = bucket(qx, qy, mask)
            for m in range(start[b], start[b + 1]):
                j = items[m]
                if j != skip and cx[j] == qx and cy[j] == qy:
                    dp = seen[j] - p
                    if dp.real * dp.real + dp.imag * dp.imag <= reach2:
                        out[count] = j
                        count += 1
                        word = j >> 6
                        marks[word] |= np.uint64(1) << np.uint64(j & 63)
                        low, high = min(low, word), max(high, word)
    drain_sorted(out, count, marks, low, high)
    return count


@njit(cache=True)
def drain_sorted(out, count, marks, low, high):
    """Put ``out[:count]``, the points whose bits are set in ``marks`` (words ``low`` to ``high``), in
    ascending order and clear ``marks``: by insertion up to SMALL points, else read back from the bits."""
    if count <= SMALL:
        for x in range(count):
            marks[out[x] >> 6] = 0
        insertion_sort(out, count)
        return
    written = 0
    for word in range(low, high + 1):
        bits = marks[word]
        marks[word] = 0
        while bits:
            out[written] = (word << 6) + np.int64(trailing_zeros(bits))
            written += 1
            bits &= bits - np.uint64(1)


@njit(cache=True)
def nearest(grid, points, p, within):
    """The nearest indexed point to ``p`` no farther than ``within`` (<= the cell side).

    Returns (index, distance), or (-1, inf) when there is none; equal
    distances go to the lowest index, as a forward scan with ``<`` does.
    """
    start, items, cx, cy, inv = grid
    mask = start.size - 2
    px = math.floor(p.real * inv)
    py = math.floor(p.imag * inv)
    best = np.inf
    index = -1
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            qx, qy = px + dx, py + dy
            b = bucket(qx, qy, mask)
            for k in range(start[b], start[b + 1]):
                j = items[k]
                if cx[j] != qx or cy[j] != qy:
                    continue
                d = abs(points[j] - p)
                if d <= within and (d < best or (d == best and j < index)):
                    best = d
                    index = j
    return index, best
