"""The safety step: pairwise-separation projection and projection into the arena.

This stands in for the paper's control-barrier-function QP. After the
kinematic step, every pair of robots closer than 2 r is pushed apart along
the line between their centres (each by half the overlap, or the movable
one by all of it when the other is a static obstacle), then every robot
outside the disc of radius R - r is put back on its edge. Sweeps repeat
until a sweep finds no overlap above half the ``tolerance`` (it then moves
nobody, so the state it measured is the final one) or ``max_iterations``
sweeps have run. Pairs are pushed to 2 r plus half the tolerance, so a
sweep that resolves a pair leaves a little slack and the iteration settles.

Roles: ``ABSENT`` robots take no part, ``MOVABLE`` robots are pushed,
``OBSTACLE`` robots block but never move.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm.core.motion import spatial

ABSENT = 0
MOVABLE = 1
OBSTACLE = 2
MARGIN = 2.0  # a step's first listing's margin, in robot radii (a first sweep rarely moves anyone farther)
FLOOR = 0.5  # the narrowest margin, in robot radii
NO_ROOM = -1.0  # what a sweep returns when the listing's pool is full
HALF_STENCIL = ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1))  # a cell and the neighbours it pairs with


@njit(cache=True)
def _unit(i: int, j: int, delta: complex, d: float) -> complex:
    """The unit vector from j to i; coincident centres get a fixed direction per pair."""
    if d > 1e-12:
        return delta / d
    angle = 2.399963229728653 * (i * 7919 + j)  # golden angle: distinct, reproducible
    return complex(math.cos(angle), math.sin(angle))


@njit(cache=True, inline="always")
def _resolve(z, role, i, j, contact, slack):
    """Push pair (i, j) apart if it overlaps by more than ``slack``; return the overlap.

    The overlap returned is exact when positive; -1 means surely apart.
    """
    delta = z[i] - z[j]
    if delta.real * delta.real + delta.imag * delta.imag > contact * contact * (1.0 + 1e-9):
        return -1.0  # surely apart: skip the square root
    d = abs(delta)
    overlap = contact - d
    if overlap <= slack:
        return overlap
    u = _unit(i, j, delta, d)
    push = overlap + slack
    if role[j] == OBSTACLE:
        z[i] += u * push
    elif role[i] == OBSTACLE:
        z[j] -= u * push
    else:
        z[i] += u * (0.5 * push)
        z[j] -= u * (0.5 * push)
    return overlap


@njit(cache=True)
def _sweep_pairs(z, role, radius, slack):
    """One Gauss-Seidel sweep over all pairs i < j, i then j ascending; return the largest overlap met.

    Pairs surely apart are skipped by :func:`_next_near`'s tight scan (no
    stores, so it runs several times faster than the resolving loop); the
    pairs it stops at are resolved in the same order as a plain double loop.
    """
    worst = 0.0
    contact = 2.0 * radius
    near = contact * contact * (1.0 + 1e-9)  # the test of _resolve's early exit, exactly
    n = z.size
    for i in range(n):
        if role[i] == ABSENT:
            continue
        j = _next_near(z, role, i, i + 1, near)
        while j < n:
            worst = max(worst, _resolve(z, role, i, j, contact, slack))
            j = _next_near(z, role, i, j + 1, near)
    return worst


@njit(cache=True, inline="always")
def _next_near(z, role, i, j, near):
    """The first robot from ``j`` on that robot i must be checked against (z.size if none).

    Skipped: absent robots, obstacle pairs, and robots whose squared distance exceeds ``near``.
    """
    zi = z[i]
    obstacle = role[i] == OBSTACLE
    n = z.size
    while j < n:
        d = zi - z[j]
        if d.real * d.real + d.imag * d.imag <= near and role[j] != ABSENT and not (
                obstacle and role[j] == OBSTACLE):
            return j
        j += 1
    return n


@njit(cache=True)
def _beyond(p, limit):
    """|p| if p lies farther than ``limit`` from the centre, else 0 (the square first: abs is slow)."""
    if p.real * p.real + p.imag * p.imag <= limit * limit * (1.0 - 1e-9):
        return 0.0
    r = abs(p)
    return r if r > limit else 0.0


@njit(cache=True)
def into_arena(z, role, limit):
    """Put every movable robot farther than ``limit`` from the centre back on that circle."""
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = _beyond(z[i], limit)
            if r > 0.0:
                z[i] *= limit / r


@njit(cache=True)
def _into_arena_tracked(z, role, limit, origin, far, dirty):
    """:func:`into_arena`, marking each robot it moves dirty and updating its ``far`` (see :func:`_strayed`)."""
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = _beyond(z[i], limit)
            if r > 0.0:
                z[i] *= limit / r
                dirty[i] = True
                _strayed(z, origin, far, i)


@njit(cache=True)
def project(z, role, radius, limit, tolerance, max_iterations, indexed=True):
    """Separate overlapping robots and keep them in the arena.

    Returns the sweeps used, or ``max_iterations + 1`` if overlaps above the
    tolerance remain after the last one.

    ``indexed`` finds pairs through the spatial grid (:func:`_project_indexed`),
    else by scanning all pairs: the two give identical positions, bit for bit.
    """
    if indexed:
        restless = np.ones(z.size, dtype=np.bool_)
        return project_restless(z, role, radius, limit, tolerance, max_iterations, restless)
    into_arena(z, role, limit)
    slack = 0.5 * tolerance
    for sweep in range(max_iterations):
        worst = _sweep_pairs(z, role, radius, slack)
        if worst <= slack:
            return sweep + 1  # nobody moved in this sweep: every overlap is <= tolerance / 2
        into_arena(z, role, limit)
    return max_iterations + 1


@njit(cache=True)
def _strayed(z, origin, far, i):
    """Record robot i's distance from its listing position if it is the farthest it has been."""
    d = z[i] - origin[i]
    far[i] = max(far[i], math.sqrt(d.real * d.real + d.imag * d.imag))


@njit(cache=True)
def _listing_holds(origin, grid, far, contact, margin, buffer):
    """Whether no pair left out of the listing can have come within ``contact``.

    A pair left out started more than contact + 2 margin apart (at ``origin``);
    it may have closed in by at most the farthest each of its two robots has
    been from its ``origin`` since (``far``). Only a robot that went at
    least ``margin`` away can be part of such a pair: each of those is checked
    against every robot within reach, pair by pair.
    """
    reach = contact + 2.0 * margin
    farthest = far.max()
    if farthest < 0.999 * margin:
        return True
    inv = grid[4]
    for x in range(origin.size):
        if far[x] < 0.999 * margin:
            continue
        k = math.ceil((contact + far[x] + farthest) * inv)
        if 2 * k + 1 > 64:  # too far to check locally: take a wider margin
            return False
        count = spatial.block(grid, grid[2][x], grid[3][x], k, -1, buffer)
        for m in range(count):
            y = buffer[m]
            d = abs(origin[x] - origin[y])
            if y != x and d > reach and d <= 1.001 * (contact + far[x] + far[y]):
                return False
    return True


@njit(cache=True)
def project_restless(z, role, radius, limit, tolerance, max_iterations, restless):
    """:func:`project` through the grid, told which robots may have moved since the last call.

    ``restless`` marks the robots moved since the previous projection ended
    (by their own motion, or pushed in its last sweep); on return it marks
    those this projection's last sweep moved. The first call must mark all.
    """
    for i in range(z.size):
        if role[i] == MOVABLE:
            r = _beyond(z[i], limit)
            if r > 0.0:
                z[i] *= limit / r
                restless[i] = True
    return _project_indexed(z, role, radius, limit, tolerance, max_iterations, restless)


@njit(cache=True)
def _project_indexed(z, role, radius, limit, tolerance, max_iterations, dirty):
    """The brute-force sweeps, visiting only the pairs that can overlap.

    Two rules leave a pair out, and each leaves out only pairs that the
    brute-force sweep would not touch:

    - near pairs: a robot's neighbours within 2 r + 2 margin are listed
      (through the spatial grid, when first needed) from where the robots
      stood when the grid was built. A pair not listed started farther apart,
      so it is still more than 2 r apart while its two robots have strayed
      less than 2 margin between them since; :func:`_listing_holds` checks
      that after each sweep. If it does not hold, the sweep is undone and
      redone on a fresh grid from where it started (see :func:`_margin` for
      the new margin);
    - quiet pairs: a pair neither of whose robots moved since its visit in the
      previous sweep (of this step or, for the first sweep, of the previous
      step) overlapped by at most half the tolerance then, or it would have
      been pushed, so it still does and the brute-force sweep leaves it too.
      A robot is dirty once it moves; a sweep visits only the listed pairs
      with a dirty robot, in the brute-force sweep's order. Robots that
      nobody disturbs cost nothing but a flag test.

    A wide margin lists many pairs per robot, so a crowd that has settled
    (each sweep moving robots less than a quarter of the margin) while many
    robots are dirty gets a narrower listing where it stands. A sweep that
    finds the listing's pool full is undone and redone with a larger pool.
    """
    n = z.size
    contact = 2.0 * radius
    slack = 0.5 * tolerance
    present = role != ABSENT
    for i in range(n):
        dirty[i] = dirty[i] and present[i]
    far = np.zeros(n)
    flags = np.zeros((2, n), dtype=np.bool_)  # touched, moved in this sweep
    saved = z.copy()
    saved_dirty = dirty.copy()
    saved_far = far.copy()
    block = np.empty(n, dtype=np.int64)
    margin = MARGIN * radius
    listing = _listing(z, present, contact + 2.0 * margin, dirty)
    fresh = True
    sweep = 0
    while sweep < max_iterations:
        saved[:] = z
        saved_dirty[:] = dirty
        saved_far[:] = far
        worst = _sweep_near(z, role, contact, slack, listing, far, dirty, flags, block)
        if worst == NO_ROOM:
            z[:] = saved
            dirty[:] = saved_dirty
            far[:] = saved_far
            listing = _roomier(listing)
            continue
        stride, moving = _stride(z, saved, dirty)
        if not _listing_holds(listing[1], listing[0], far, contact, margin, block):
            z[:] = saved
            dirty[:] = saved_dirty
            far[:] = 0.0
            margin = 2.0 * margin if fresh else _margin(stride, radius)
            listing = _listing(z, present, contact + 2.0 * margin, dirty)
            fresh = True
            continue
        fresh = False
        sweep += 1
        if worst <= slack:
            return sweep  # nobody moved in this sweep, as in the brute-force path
        _into_arena_tracked(z, role, limit, listing[1], far, dirty)
        if 8 * moving > n and margin > 2.0 * _margin(stride, radius):
            margin = _margin(stride, radius)
            far[:] = 0.0
            listing = _listing(z, present, contact + 2.0 * margin, dirty)
            fresh = True
    return max_iterations + 1


@njit(cache=True)
def _margin(stride, radius):
    """The margin of a new listing after a sweep that moved robots up to ``stride``: twice that, at least FLOOR r."""
    return max(FLOOR * radius, 2.0 * stride)


@njit(cache=True)
def _stride(z, saved, dirty):
    """How far the farthest-moved robot went in the sweep from ``saved``, and how many moved."""
    farthest = 0.0
    moving = 0
    for i in range(z.size):
        if dirty[i]:
            moving += 1
            d = z[i] - saved[i]
            farthest = max(farthest, d.real * d.real + d.imag * d.imag)
    return math.sqrt(farthest), moving


@njit(cache=True)
def _listing(z, present, reach, dirty):
    """A listing: (grid, origin, reach^2, rows, pool, fill); rows[0, i] < 0 until i is listed.

    Robots are listed when first needed, or all at once when many are dirty.

    Robot i's neighbours, once listed, are ``pool[rows[0, i]:rows[2, i]]``
    ascending, and those after it (j > i) begin at ``rows[1, i]``; the pool's
    first ``fill[0]`` entries are in use.
    """
    listed = reach * reach * (1.0 + 1e-9)  # a pair not listed is surely farther than reach
    restless = 0
    for i in range(z.size):
        restless += dirty[i]
    if 8 * restless > z.size:
        return _all_listed(z, present, reach, listed)
    rows = np.full((3, z.size), -1, dtype=np.int64)
    pool = np.empty(max(64, 4 * z.size), dtype=np.int64)
    return spatial.build(z, present, reach), z.copy(), listed, rows, pool, np.zeros(1, dtype=np.int64)


@njit(cache=True)
def _all_listed(z, present, reach, listed):
    """A listing with every robot listed at once (what :func:`_listed` would find for each).

    Each pair is found once, from the lower of its two cells in a half
    stencil, scanning copies of the robots' cells and positions laid out in
    the grid's order, and filed under both robots; filing them once more,
    robot by robot in ascending order, sorts every row. Faster than one robot
    at a time when most robots need their neighbours.
    """
    n = z.size
    grid = spatial.build(z, present, reach)
    table, order, cx, cy, _ = grid
    mask = table.size - 2
    zs, xs, ys = z[order], cx[order], cy[order]
    capacity = 0
    for m in range(order.size):
        for dx, dy in HALF_STENCIL:
            b = spatial.bucket(xs[m] + dx, ys[m] + dy, mask)
            capacity += table[b + 1] - table[b]
    first = np.empty(capacity, dtype=np.int64)
    second = np.empty(capacity, dtype=np.int64)
    pairs = 0
    for m in range(order.size):
        for dx, dy in HALF_STENCIL:
            qx, qy = xs[m] + dx, ys[m] + dy
            b = spatial.bucket(qx, qy, mask)
            # a bucket holds its robots in ascending order: in m's own cell, those after m
            for q in range(m + 1 if dx == 0 and dy == 0 else table[b], table[b + 1]):
                if xs[q] != qx or ys[q] != qy:
                    continue
                delta = zs[m] - zs[q]
                if delta.real * delta.real + delta.imag * delta.imag <= listed:
                    first[pairs] = order[m]
                    second[pairs] = order[q]
                    pairs += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for p in range(pairs):
        start[first[p] + 1] += 1
        start[second[p] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    fill = start[:n].copy()
    loose = np.empty(2 * pairs, dtype=np.int64)
    for p in range(pairs):
        i, j = first[p], second[p]
        loose[fill[i]] = j
        fill[i] += 1
        loose[fill[j]] = i
        fill[j] += 1
    fill[:] = start[:n]
    items = np.empty(2 * pairs, dtype=np.int64)
    for j in range(n):
        for k in range(start[j], start[j + 1]):
            i = loose[k]
            items[fill[i]] = j
            fill[i] += 1
    rows = np.empty((3, n), dtype=np.int64)
    for i in range(n):
        rows[0, i] = start[i]
        rows[1, i] = start[i]
        rows[2, i] = start[i + 1]
        while rows[1, i] < rows[2, i] and items[rows[1, i]] < i:
            rows[1, i] += 1
    return grid, z.copy(), listed, rows, items, np.full(1, 2 * pairs, dtype=np.int64)


@njit(cache=True)
def _grown(a, used):
    out = np.empty(2 * a.size, dtype=a.dtype)
    out[:used] = a[:used]
    return out


@njit(cache=True)
def _roomier(listing):
    """``listing`` with a pool twice as large."""
    grid, origin, listed, rows, pool, fill = listing
    return grid, origin, listed, rows, _grown(pool, fill[0]), fill


@njit(cache=True)
def _listed(i, listing, block):
    """List robot i's neighbours (see :func:`_listing`); False if the pool has no room for them."""
    grid, origin, listed, rows, pool, fill = listing
    kept = 0
    for k in range(spatial.block(grid, grid[2][i], grid[3][i], 1, -1, block)):
        j = block[k]
        delta = origin[i] - origin[j]
        if j != i and delta.real * delta.real + delta.imag * delta.imag <= listed:
            block[kept] = j
            kept += 1
    used = fill[0]
    if used + kept > pool.size:
        return False
    spatial.insertion_sort(block, kept)
    rows[0, i] = used
    rows[1, i] = used
    for k in range(kept):
        pool[used] = block[k]
        used += 1
        if block[k] < i:
            rows[1, i] = used
    rows[2, i] = used
    fill[0] = used
    return True


@njit(cache=True)
def _sweep_near(z, role, contact, slack, listing, far, dirty, flags, block):
    """One sweep over the listed pairs (i < j, ascending) that have a dirty robot.

    Returns the largest overlap met, or NO_ROOM (stopping there) if the
    listing's pool has no room for a robot it must list. On return ``dirty``
    marks the robots this sweep moved: the next sweep's dirty set.
    """
    origin, rows, pool = listing[1], listing[3], listing[4]  # locals: a tuple read per pair is slow
    touched, now = flags[0], flags[1]
    touched[:] = False
    now[:] = False
    for x in range(z.size):
        if dirty[x]:
            if rows[0, x] < 0 and not _listed(x, listing, block):
                return NO_ROOM
            _touch(x, rows, pool, touched)
    worst = 0.0
    for i in range(z.size):
        if not (dirty[i] or touched[i]):
            continue
        if rows[0, i] < 0 and not _listed(i, listing, block):
            return NO_ROOM
        for k in range(rows[1, i], rows[2, i]):
            j = pool[k]
            if not (dirty[i] or dirty[j]) or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                continue
            overlap = _resolve(z, role, i, j, contact, slack)
            if overlap > slack:
                worst = max(worst, overlap)
                for x in (i, j):
                    if role[x] == MOVABLE:
                        now[x] = True
                        _strayed(z, origin, far, x)
                        if not dirty[x]:
                            dirty[x] = True
                            if rows[0, x] < 0 and not _listed(x, listing, block):
                                return NO_ROOM
                            _touch(x, rows, pool, touched)
    dirty[:] = now
    return worst


@njit(cache=True)
def _touch(x, rows, pool, touched):
    """Mark listed robot x's neighbours: their pairs with x must be visited."""
    for k in range(rows[0, x], rows[2, x]):
        touched[pool[k]] = True


@njit(cache=True)
def max_overlap(z, role, radius):
    """The largest overlap 2 r - d over pairs that take part (0 when none overlap)."""
    worst = 0.0
    n = z.size
    for i in range(n):
        if role[i] == ABSENT:
            continue
        for j in range(i + 1, n):
            if role[j] == ABSENT or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                continue
            worst = max(worst, 2.0 * radius - abs(z[i] - z[j]))
    return worst


@njit(cache=True)
def max_overlap_indexed(z, role, radius):
    """:func:`max_overlap` through the spatial grid: the same value in O(N) for sparse swarms."""
    worst = 0.0
    contact = 2.0 * radius
    grid = spatial.build(z, role != ABSENT, contact)
    candidates = np.empty(z.size, dtype=np.int64)
    for i in range(z.size):
        if role[i] == ABSENT:
            continue
        for k in range(spatial.neighbours(grid, z[i], i, candidates)):
            j = candidates[k]
            if role[i] == OBSTACLE and role[j] == OBSTACLE:
                continue
            worst = max(worst, contact - abs(z[i] - z[j]))
    return worst


def roles(state: np.ndarray, removed: int, obstacles: bool) -> np.ndarray:
    """The role of each robot: removed ones are absent, or static obstacles if ``obstacles``."""
    out = np.full(state.size, MOVABLE, dtype=np.int8)
    out[state == removed] = OBSTACLE if obstacles else ABSENT
    return out
