"""The safety filter of the published simulation: a control-barrier-function velocity projection.

Each movable robot i replaces its desired velocity u_d (its wanted
displacement / dt) by the velocity u nearest to ``aim`` x u_d, that is
minimising |u - aim u_d|^2, subject to one linear constraint per other robot j
present (d = |p_j - p_i|, contact = r_i + r_j, c = ``speed_term`` x v_max)

    2 (p_j - p_i) . u <= g^2 (d^2 - contact^2 - c d)

and one for the arena (L = R - r_i): 2 p_i . u <= g (L^2 - |p_i|^2). Then |u| is
capped at the robot's own maximum speed and the robot moves by u dt; a robot
that this leaves beyond L (sliding along the edge at full speed overshoots a
discrete barrier by up to |u|^2 dt^2 / 2L, about 2 cm in ``paper``) is put back
on that circle. The published values: g = 0.5, c = d v_max / 2, aim = 1 (the
published code's linear term aims at 2 u_d).

Rules:

- order ``index``: robots are filtered one at a time in index order, each
  seeing the positions already updated for the robots before it (as the
  published code does); ``simultaneous``: every robot sees the step's start;
- ``OBSTACLE`` robots constrain the others but never move, ``ABSENT`` ones
  take no part; idle robots are filtered too (with u_d = 0): they stand still
  unless a neighbour is already nearer than its barrier allows;
- barrier: h = d^2 - contact^2 - c d is >= 0 beyond d0 (0.81 m in ``paper``).
  With every pair at d >= d0, u = 0 is feasible and each move keeps every pair
  at d >= d0 when g^2 dt <= 1 (``index``) or 2 g^2 dt <= 1 (``simultaneous``);
  robots start 4 r = 1 m apart, so ``paper`` never has an overlap;
- infeasible problems: a robot's problem can be infeasible only when some
  right-hand side is negative (a pair already nearer than d0, e.g. put there
  by the arena's wall). Then every negative right-hand side is raised to 0
  ("get no closer to that neighbour, no farther out"), which u = 0 satisfies:
  a pair the filter cannot separate never gets closer. Such robot-steps are
  counted (:func:`apply` returns how many), unless every right-hand side is
  above -ROUNDING: a jam of robots pressed together at exactly d0 (the
  feasible set shrunk to u = 0, lost to rounding) stands still uncounted;
- skipped neighbours: a constraint can be active only if some u with
  |u| <= |aim u_d| violates it, i.e. g^2 h < 2 d |aim u_d|: when u = 0 is
  feasible the answer lies in that disc (a projection onto a convex set holding
  0 never lengthens a vector). Farther robots (beyond :func:`reach`, 8.5 m at
  full speed in ``paper``, 0.81 m standing still) are left out, found through
  the spatial grid; when the answer is longer than |aim u_d| (u = 0 was
  infeasible) the constraints are gathered again for that length. Both paths
  gather the same constraints in the same order (ascending j, then the arena):
  identical runs;
- the lens (a shorter search, the same answer): every optimum the solver meets on
  its way is the projection u of a onto a prefix of the constraints, which lies in
  the disc with diameter 0 to a (centre a / 2, radius |a| / 2) when u = 0 satisfies
  that prefix (a projection onto a convex set holding 0 has u . (u - a) <= 0). A
  constraint that holds on the slightly larger disc of radius (1 + LENS) |a| / 2
  around a / 2 (n . a / 2 + |n| (1 + LENS) |a| / 2 below its right-hand side by
  more than rounding: robots behind or beside a moving one, and those ahead but
  far) is then never violated when the solver tests it, and on every line the
  solver searches its bound lies beyond the chord of the smaller disc of radius
  (1 + GUARD) |a| / 2, so it never decides t: leaving it out gives the same
  floating-point path. The first try of a moving robot (|a| > SLOWEST) files
  only the other constraints and checks on the way that every optimum lies in the
  smaller disc; if one does not, or that problem is infeasible, the whole problem
  is gathered and solved. In a crowd the lens's robots are found through strips
  of the robots sorted by x, then y, where the step began (an interval of each
  strip: within reach plus the step's margin, and no farther behind than a
  constraint the lens keeps can lie, :func:`_behind`);
- standing robots: a robot with u_d = 0 whose right-hand sides are all above
  -ROUNDING stands still. Through the grid, a standing robot is not solved at
  all when nobody near it can have moved since its last turn: no robot whose
  step-start cell is among its 3 x 3 cells moved in this step before its turn,
  or in the previous step (``restless``), and it was not itself pressed (a
  right-hand side below -ROUNDING). Any robot nearer than d0 would have had to
  move there, so the robot's answer is u = 0 either way: skipping it changes
  the cost, never the run. Idle robots waiting in the nest cost a few lookups.

The 2-D problem is solved exactly by :func:`solve` (incremental: when the
optimum so far violates the next constraint, the new optimum lies on that
constraint's line, a 1-D problem bounded by the earlier constraints).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm.core.motion import spatial
from colony_abm.core.motion.separation import ABSENT, MOVABLE
from colony_abm.mechanisms import hypot

EPS = 1e-12  # relative tolerance of the solver's feasibility tests
ROUNDING = 1e-9  # a right-hand side above -ROUNDING is negative by rounding alone (a pair ~2 nm inside d0)
GUARD = 1e-6  # the lens: every optimum on the solver's way within (1 + GUARD) |a| of a ...
LENS = 2e-6  # ... then a constraint that holds on the disc of (1 + LENS) |a| around a can be left out
SLOWEST = 1e-6  # m/s: the lens only for |a| above this (below it, rounding is no longer small beside LENS |a|)
SOLVED, INFEASIBLE, STRAYED = 0, 1, 2  # how _solve ends
CROWD = 512  # the fewest robots moving in a step for which the strips pay


@njit(cache=True, inline="always")
def _dot(p: complex, q: complex) -> float:
    return p.real * q.real + p.imag * q.imag


@njit(cache=True, inline="always")
def _parallel(s: float, n: complex) -> bool:
    """abs(s) <= EPS * abs(n), the hypotenuse taken only when a bound without it cannot tell.

    |n.real| + |n.imag| >= abs(n), and the factor 1 + 1e-7 covers the rounding
    of both sides: above that bound, abs(s) is surely above EPS * abs(n).
    """
    if abs(s) > EPS * (abs(n.real) + abs(n.imag)) * (1.0 + 1e-7):
        return False
    return abs(s) <= EPS * abs(n)


@njit(cache=True)
def solve(a, normals, rhs, m):
    """Minimise |u - a|^2 subject to normals[k] . u <= rhs[k], k < m; return (u, feasible).

    Exact up to rounding; infeasible problems return (a, False).
    """
    u, status = _solve(a, normals, rhs, m, np.inf)
    return u, status == SOLVED


@njit(cache=True, error_model="numpy")  # its first pass divides by s ~ 0 and then discards the result
def _solve(a, normals, rhs, m, guard2):
    """:func:`solve`, watching its path: (u, SOLVED), (a, INFEASIBLE), or (a, STRAYED).

    STRAYED: some optimum on the way lay farther than sqrt(``guard2``) from ``a`` / 2
    (the lens of :func:`_gather` then does not hold: see the module's rules).
    """
    u = a
    size = -1.0  # abs(a) + 1.0, once a tolerance needs it
    for k in range(m):
        n = normals[k]
        slack = _dot(n, u)
        if slack <= rhs[k]:  # then within rhs[k] + scale too (scale >= 0): the tolerance is not needed
            continue
        if size < 0.0:
            size = hypot.absolute(a) + 1.0
        scale = EPS * (hypot.absolute(n) * size + abs(rhs[k]))
        if slack <= rhs[k] + scale:
            continue
        nn = _dot(n, n)
        if nn == 0.0:
            return a, INFEASIBLE
        # the optimum of constraints 0..k lies on line k: p0 + t w, t in [lo, hi]
        p0 = a - ((_dot(n, a) - rhs[k]) / nn) * n
        w = complex(-n.imag, n.real) / math.sqrt(nn)
        lo, hi, maybe = -np.inf, np.inf, False
        for q in range(k):  # without a branch: the bounds, and whether some constraint may be parallel
            n = normals[q]
            s = _dot(n, w)
            x = (rhs[q] - _dot(n, p0)) / s  # from above when s > 0, from below otherwise
            maybe |= not abs(s) > EPS * (abs(n.real) + abs(n.imag)) * (1.0 + 1e-7)  # _parallel's first test
            hi = min(hi, x if s > 0.0 else np.inf)
            lo = max(lo, -np.inf if s > 0.0 else x)
        if maybe:  # the exact pass (the one above is that pass when no constraint is near parallel)
            lo, hi = -np.inf, np.inf
            for q in range(k):
                s = _dot(normals[q], w)
                r = rhs[q] - _dot(normals[q], p0)
                if _parallel(s, normals[q]):  # parallel to line k
                    if r < -EPS * (hypot.absolute(normals[q]) * size + abs(rhs[q])):
                        return a, INFEASIBLE
                    continue
                x = r / s
                hi = min(hi, x if s > 0.0 else np.inf)
                lo = max(lo, -np.inf if s > 0.0 else x)
        if lo > hi:
            if lo - hi > EPS * (size + abs(lo) + abs(hi)):
                return a, INFEASIBLE
            t = 0.5 * (lo + hi)
        else:
            t = min(max(0.0, lo), hi)
        u = p0 + t * w
        off = u - 0.5 * a
        if off.real * off.real + off.imag * off.imag > guard2:
            return a, STRAYED
    return u, SOLVED


@njit(cache=True, inline="always")
def reach(amag, gain2, contact2, lead):
    """The distance beyond which a pair constraint holds for every |u| <= ``amag``.

    The positive root of gain2 (D^2 - contact2 - lead D) = 2 D amag (infinite when
    gain2 = 0 and amag > 0: then every robot constrains a moving one).
    """
    if gain2 == 0.0:
        return 0.0 if amag == 0.0 else np.inf
    b = gain2 * lead + 2.0 * amag
    return (b + math.sqrt(b * b + 4.0 * gain2 * gain2 * contact2)) / (2.0 * gain2)


@njit(cache=True, inline="always")
def _pair(p, q, amag, within2, gain2, contact2, lead, normals, rhs, m, a, lens):
    """File robot q's constraint on the robot at p if it can bind; return the new count.

    ``lens`` > 0: leave it out too when it holds on the disc of radius ``lens`` / 2
    around ``a`` / 2 (its largest n . u there, (n . a + |n| lens) / 2, below its
    right-hand side by more than rounding).
    """
    dp = q - p
    d2 = dp.real * dp.real + dp.imag * dp.imag
    if d2 > within2:
        return m
    d = math.sqrt(d2)
    b = gain2 * (d2 - contact2 - lead * d)
    if b >= 2.0 * d * amag:
        return m
    if lens > 0.0 and b - (dp.real * a.real + dp.imag * a.imag) > d * lens + 1e-12 * (
            abs(b) + 2.0 * d * amag):
        return m
    normals[m] = 2.0 * dp
    rhs[m] = b
    return m + 1


@njit(cache=True)
def _gather(grid, lay, i, p, amag, seen, role, margin, gain, contact2, lead, limit, normals, rhs, found, marks, a,
            lens):
    """The constraints on robot i (at ``p``) that can bind for |u| <= ``amag``; return their count.

    ``grid`` is the step's grid of the present robots (None: scan them all);
    ``seen`` their positions now, at most ``margin`` from where the grid has them;
    ``found`` room for the robots of a block, ``marks`` a zeroed bitmap of them (spatial.within);
    ``lens`` > 0 leaves out what the lens around ``a`` may (:func:`_pair`), through the strips
    ``lay`` (:func:`_strips`) unless None.
    """
    gain2 = gain * gain
    far = reach(amag, gain2, contact2, lead)
    within2 = far * far * (1.0 + 1e-9) + 1e-12
    m = 0
    n = seen.size
    if grid is None:
        for j in range(n):
            if j != i and role[j] != ABSENT:
                m = _pair(p, seen[j], amag, within2, gain2, contact2, lead, normals, rhs, m, a, lens)
    else:
        cells = (far + margin) * grid[4]  # the block's half-width, in cells
        kept = 0
        if not (2.0 * cells + 3.0) ** 2 <= n:  # more cells than robots (or infinitely many): scan them all
            for j in range(n):
                if j != i and role[j] != ABSENT:
                    found[kept] = j
                    kept += 1
        elif lens > 0.0 and lay is not None:  # the lens's robots through the strips, filed in the scan
            return _arena(p, amag, gain, limit, normals, rhs,
                          _lensed(lay, i, p, a, amag, far, margin, within2, gain2, contact2, lead, lens,
                                  normals, rhs, found, marks))
        else:  # the block's robots near enough, then sorted (fewer: sorting all of them costs more)
            kept = spatial.within(grid, grid[2][i], grid[3][i], math.ceil(cells), p, within2, seen, i, found, marks)
        for x in range(kept):
            m = _pair(p, seen[found[x]], amag, within2, gain2, contact2, lead, normals, rhs, m, a, lens)
    return _arena(p, amag, gain, limit, normals, rhs, m)


@njit(cache=True, inline="always")
def _arena(p, amag, gain, limit, normals, rhs, m):
    """File the arena's constraint after the m pairs' if it can bind; return the new count."""
    p2 = p.real * p.real + p.imag * p.imag
    b = gain * (limit * limit - p2)
    if b > 0.0 and b * b >= 4.0 * amag * amag * p2 * (1.0 + 1e-12):
        return m  # surely b >= 2 |p| amag (the test below), without the square root
    if b < 2.0 * hypot.absolute(p) * amag:
        normals[m] = 2.0 * p
        rhs[m] = b
        m += 1
    return m


@njit(cache=True)
def _behind(amag, wanted, far, gain2, contact2, lead, lens):
    """How far behind robot i (against ``a``) a constraint the lens keeps can lie: a bound.

    Kept means b - dp . a <= d lens + 1e-12 (|b| + 2 d amag), b = gain2 (d^2 - contact2 - lead d):
    with x = -dp . a / |a| >= 0, x |a| <= d lens - b + tiny, at most the parabola's top over d.
    """
    top = gain2 * contact2 + (lens + gain2 * lead) ** 2 / (4.0 * gain2)
    tiny = 1e-12 * (gain2 * (far * far + contact2 + lead * far) + 2.0 * far * amag)
    return (top + tiny) / wanted * (1.0 + 1e-9) + 1e-9


@njit(cache=True)
def _ahead(amag, wanted, far, gain2, contact2, lead, lens):
    """Where a constraint the lens keeps can lie: (how far ahead of robot i, along ``a``, the centre of a disc
    holding them all, its radius).

    Kept means gain2 d^2 - dp . a <= d K + gain2 contact2 + tiny (K = lens + gain2 lead, tiny as in
    :func:`_behind`); with d K <= K (d^2 / 2R + R / 2), R = 1.5 K / gain2: alpha |dp - a / 2 alpha|^2
    <= beta, alpha = 2 gain2 / 3, beta = 0.75 K^2 / gain2 + gain2 contact2 + tiny + |a|^2 / 4 alpha.
    """
    k = lens + gain2 * lead
    alpha = 2.0 * gain2 / 3.0
    tiny = 1e-12 * (gain2 * (far * far + contact2 + lead * far) + 2.0 * far * amag)
    beta = 0.75 * k * k / gain2 + gain2 * contact2 + tiny + wanted * wanted / (4.0 * alpha)
    return wanted / (2.0 * alpha), math.sqrt(beta / alpha) * (1.0 + 1e-9) + 1e-9


@njit(cache=True, inline="always")
def _first(keys, lo, hi, value, inclusive):
    """The first k in [lo, hi) with keys[k] >= value (> value if not ``inclusive``); keys ascending there."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < value or (not inclusive and keys[mid] == value):
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _lensed(lay, i, p, a, amag, far, margin, within2, gain2, contact2, lead, lens, normals, rhs, found, marks):
    """File the pair constraints on robot i that the lens keeps, ascending j, as :func:`_pair` would; their count.

    ``lay`` is :func:`_strips`'s. Visits, strip by strip, the robots that can be kept: where the
    step began, within ``far`` + ``margin`` of ``p``, not more than :func:`_behind` + ``margin``
    behind it and within ``margin`` of :func:`_ahead`'s disc (an interval of each strip's y order);
    each kept constraint is written to ``spare_n[j]``, ``spare_r[j]`` and ``j`` marked, then filed
    in order.
    """
    sz, sj, sy, rows, _, first, inv, spare_n, spare_r = lay
    wanted = abs(a)
    ax, ay = a.real / wanted, a.imag / wanted
    width = 1.0 / inv
    reach_m = (far + margin) * (1.0 + 1e-9) + 1e-9
    back = (_behind(amag, wanted, far, gain2, contact2, lead, lens) + margin) * (1.0 + 1e-9) + 1e-9
    offset, radius = _ahead(amag, wanted, far, gain2, contact2, lead, lens)
    disc_m = (radius + margin) * (1.0 + 1e-9) + 1e-9
    centre = p + complex(ax, ay) * offset
    slack = 1e-9 * (1.0 + reach_m + offset)
    px, cx = p.real * inv, centre.real * inv
    count, low, high = 0, marks.size, -1
    lo_strip = max(first, math.floor(px - reach_m * inv), math.floor(cx - disc_m * inv))
    hi_strip = min(first + rows.size - 2, math.floor(px + reach_m * inv), math.floor(cx + disc_m * inv))
    for strip in range(lo_strip, hi_strip + 1):
        dx = max(0.0, strip - px, px - (strip + 1.0)) * width
        dc = max(0.0, strip - cx, cx - (strip + 1.0)) * width
        if dx > reach_m or dc > disc_m:
            continue
        h = math.sqrt(reach_m * reach_m - dx * dx)
        hc = math.sqrt(disc_m * disc_m - dc * dc)
        ylo, yhi = max(p.imag - h, centre.imag - hc - slack), min(p.imag + h, centre.imag + hc + slack)
        need = -back - max((strip * width - p.real) * ax, ((strip + 1.0) * width - p.real) * ax)
        if ay > 0.0:
            ylo = max(ylo, p.imag + need / ay - slack)
        elif ay < 0.0:
            yhi = min(yhi, p.imag + need / ay + slack)
        elif need > slack:
            continue
        if ylo > yhi:
            continue
        row = strip - first
        k0 = _first(sy, rows[row], rows[row + 1], ylo, True)
        k1 = _first(sy, k0, rows[row + 1], yhi, False)
        for k in range(k0, k1):  # without a branch: which candidates are kept is unpredictable
            j = sj[k]
            dp = sz[k] - p
            d2 = dp.real * dp.real + dp.imag * dp.imag
            d = math.sqrt(d2)
            rhs_j = gain2 * (d2 - contact2 - lead * d)
            keep = ((j != i) & (d2 <= within2) & (rhs_j < 2.0 * d * amag)
                    & (rhs_j - (dp.real * a.real + dp.imag * a.imag)
                       <= d * lens + 1e-12 * (abs(rhs_j) + 2.0 * d * amag)))
            spare_n[j] = 2.0 * dp
            spare_r[j] = rhs_j
            found[count] = j
            count += keep
            word = j >> 6
            marks[word] |= np.uint64(keep) << np.uint64(j & 63)
            low = min(low, word if keep else low)
            high = max(high, word if keep else high)
    spatial.drain_sorted(found, count, marks, low, high)
    for x in range(count):
        normals[x] = spare_n[found[x]]
        rhs[x] = spare_r[found[x]]
    return count


@njit(cache=True)
def _velocity(grid, lay, i, a, seen, role, margin, gain, contact2, lead, limit, normals, rhs, found, marks):
    """Robot i's filtered velocity u and abs(u); False if its problem was infeasible beyond rounding; pressed.

    Pressed: some right-hand side is below -ROUNDING (a neighbour nearer than d0, or beyond the edge).
    The first try leaves out the constraints outside the lens (see the module's rules); if the solver's
    path leaves the lens, or that problem is infeasible, the robot's whole problem is solved instead.
    """
    p = seen[i]
    wanted = hypot.absolute(a)
    amag = wanted
    lens = wanted * (1.0 + LENS) if wanted > SLOWEST else -1.0
    guard2 = (0.5 * wanted * (1.0 + GUARD)) ** 2 if lens > 0.0 else np.inf
    while True:
        m = _gather(grid, lay, i, p, amag, seen, role, margin, gain, contact2, lead, limit, normals, rhs, found, marks,
                    a, lens)
        shallow = _shallow(rhs, m)  # the constraints left out have rhs > 0: the same answer
        if amag == 0.0 and shallow:
            return 0.0j, 0.0, True, False
        u, status = _solve(a, normals, rhs, m, guard2)
        if status != SOLVED and lens > 0.0:
            lens, guard2 = -1.0, np.inf  # the whole problem
            continue
        if status != SOLVED:
            for k in range(m):
                rhs[k] = max(rhs[k], 0.0)
            u, _ = solve(a, normals, rhs, m)
            return u, hypot.absolute(u), shallow, not shallow
        length = wanted if u == a else hypot.absolute(u)  # most robots: no constraint binds, u is a itself
        if length <= amag * (1.0 + 1e-12) + 1e-15:
            return u, length, True, not shallow
        amag = length  # u = 0 was infeasible: constraints farther out may bind
        lens, guard2 = -1.0, np.inf


@njit(cache=True, inline="always")
def _shallow(rhs, m):
    """Whether every right-hand side is above -ROUNDING (a standing robot then stands)."""
    lowest = 0.0
    for k in range(m):
        lowest = min(lowest, rhs[k])
    return lowest > -ROUNDING


@njit(cache=True)
def apply(z, before, want, role, speed, dt, radius, limit, gain, lead, aim, sequential, indexed, restless):
    """Move every movable robot by its filtered velocity; return how many problems were infeasible.

    ``before`` holds the step's start positions (z on entry); ``want`` the
    wanted displacements; ``lead`` the speed term c in metres per metre of
    distance (``speed_term`` x v_max). ``restless`` marks on entry the robots
    that moved or were pressed in the previous step (all, before the first),
    on return those of this step.
    """
    n = z.size
    return apply_with(z, before, want, role, speed, dt, radius, limit, gain, lead, aim, sequential, indexed,
                      restless, np.empty(n + 1, dtype=np.complex128), np.empty(n + 1))


@njit(cache=True)
def apply_with(z, before, want, role, speed, dt, radius, limit, gain, lead, aim, sequential, indexed, restless,
               normals, rhs):
    """:func:`apply`, its robots' constraints written into ``normals``, ``rhs`` (room for n + 1 each).

    The scratch's contents on entry do not matter (each robot's constraints are written before they
    are read): the kernel makes it once per call and lends it to every step.
    """
    n = z.size
    margin = 0.0
    if sequential:
        for i in range(n):
            if role[i] == MOVABLE:
                margin = max(margin, speed[i] * dt)
    contact2 = 4.0 * radius * radius
    if indexed:
        cell = max(reach(0.0, gain * gain, contact2, lead) + margin, radius) * (1.0 + 1e-9)  # k = 1 standing
        grid = spatial.build(z, role != ABSENT, cell)
        return _apply(grid, z, before, want, role, speed, dt, limit, gain, lead, aim, sequential, margin,
                      contact2, restless, normals, rhs)
    return _apply(None, z, before, want, role, speed, dt, limit, gain, lead, aim, sequential, margin, contact2,
                  restless, normals, rhs)


@njit(cache=True, inline="always")
def scan(z, before, want, role, speed, dt, radius, limit, gain, lead, aim, sequential, restless, normals, rhs):
    """:func:`apply_with` when every robot is scanned (``indexed`` False: the paper's 12 robots), in one function.

    The same operations in the same order as :func:`_sweep` with no grid, so the same steps bit for
    bit (tests/test_barrier.py). Fused because at this size a step's filter is a few hundred
    floating-point operations, about what the general path's calls cost (apply_with, _apply, _sweep,
    then _velocity, _gather and reach per moving robot: each passes its arrays as several scalars and
    tests each one's owner on entry and on exit): here the per-robot helpers are compiled into it
    (``inline="always"``) and the solver is called only when some constraint was filed (with none,
    :func:`_solve` returns ``a``, SOLVED); it is itself compiled into its one caller,
    :func:`colony_abm.core.motion.kinematics.scanned_step`.
    """
    n = z.size
    seen = z if sequential else before
    contact2 = 4.0 * radius * radius
    gain2 = gain * gain
    still = reach(0.0, gain2, contact2, lead)
    still2 = still * still * (1.0 + 1e-9) + 1e-12  # _gather's bound for a standing robot
    infeasible = 0
    for i in range(n):
        restless[i] = False
        if role[i] != MOVABLE:
            continue
        a = want[i] * (aim / dt)
        if a == 0.0 and _unconstrained(i, seen, role, still2, gain, gain2, contact2, lead, limit):
            continue  # what _velocity finds: no constraint can bind, u = 0
        u, length, feasible, deep = _scanned_velocity(i, a, seen, role, gain, contact2, lead, limit, normals, rhs)
        if not feasible:
            infeasible += 1
        if length > speed[i]:
            u *= speed[i] / length
        restless[i] = deep  # pressed: solve it next step whatever moves
        if u == 0.0:
            continue
        restless[i] = True
        z[i] = _within(before[i] + u * dt, limit)
    return infeasible


@njit(cache=True, inline="always")
def _scanned_velocity(i, a, seen, role, gain, contact2, lead, limit, normals, rhs):
    """:func:`_velocity` with no grid, for :func:`scan`: the same answer by the same operations."""
    p = seen[i]
    wanted = hypot.absolute(a)
    amag = wanted
    lens = wanted * (1.0 + LENS) if wanted > SLOWEST else -1.0
    guard2 = (0.5 * wanted * (1.0 + GUARD)) ** 2 if lens > 0.0 else np.inf
    while True:
        m = _scanned(i, p, amag, seen, role, gain, contact2, lead, limit, normals, rhs, a, lens)
        shallow = _shallow(rhs, m)
        if amag == 0.0 and shallow:
            return 0.0j, 0.0, True, False
        u, status = _solve(a, normals, rhs, m, guard2) if m else (a, SOLVED)
        if status != SOLVED and lens > 0.0:
            lens, guard2 = -1.0, np.inf  # the whole problem
            continue
        if status != SOLVED:
            for k in range(m):
                rhs[k] = max(rhs[k], 0.0)
            u, _ = solve(a, normals, rhs, m)
            return u, hypot.absolute(u), shallow, not shallow
        length = wanted if u == a else hypot.absolute(u)
        if length <= amag * (1.0 + 1e-12) + 1e-15:
            return u, length, True, not shallow
        amag = length  # u = 0 was infeasible: constraints farther out may bind
        lens, guard2 = -1.0, np.inf


@njit(cache=True, inline="always")
def _scanned(i, p, amag, seen, role, gain, contact2, lead, limit, normals, rhs, a, lens):
    """:func:`_gather` with no grid, for :func:`scan`: every present robot but i, ascending, then the arena."""
    gain2 = gain * gain
    far = reach(amag, gain2, contact2, lead)
    within2 = far * far * (1.0 + 1e-9) + 1e-12
    m = 0
    for j in range(seen.size):
        if j != i and role[j] != ABSENT:
            m = _pair(p, seen[j], amag, within2, gain2, contact2, lead, normals, rhs, m, a, lens)
    return _arena(p, amag, gain, limit, normals, rhs, m)


@njit(cache=True)
def _strips(before, seen, include, width):
    """The included robots (at least one) by strip of ``width`` in x, then by y, where the step began.

    Returns (positions now, robots, y at the start, each strip's first slot (one more at the end), each
    robot's slot, the first strip, 1 / width, then room for :func:`_lensed`'s constraints by robot), in
    slot order.
    """
    inv = 1.0 / width
    robots = np.flatnonzero(include)
    robots = robots[np.argsort(before[robots].imag, kind="mergesort")]
    strip = np.empty(robots.size, dtype=np.int64)
    for k in range(robots.size):
        strip[k] = math.floor(before[robots[k]].real * inv)
    first, last = strip.min(), strip.max()
    rows = np.zeros(last - first + 2, dtype=np.int64)
    for k in range(robots.size):
        rows[strip[k] - first + 1] += 1
    for r in range(rows.size - 1):
        rows[r + 1] += rows[r]
    fill = rows[:-1].copy()
    sj = np.empty(robots.size, dtype=np.int64)
    for k in range(robots.size):  # stable: each strip in y order
        r = strip[k] - first
        sj[fill[r]] = robots[k]
        fill[r] += 1
    slot = np.full(seen.size, -1, dtype=np.int64)
    for k in range(sj.size):
        slot[sj[k]] = k
    spare_n, spare_r = np.empty(seen.size, np.complex128), np.empty(seen.size)
    return seen[sj], sj, before[sj].imag, rows, slot, first, inv, spare_n, spare_r


@njit(cache=True)
def _quiet(grid, hot, i):
    """Whether none of the 3 x 3 cells around robot i's holds a robot that may have moved (see the rules)."""
    mask = hot.size - 1
    for qx in range(grid[2][i] - 1, grid[2][i] + 2):
        for qy in range(grid[3][i] - 1, grid[3][i] + 2):
            if hot[spatial.bucket(qx, qy, mask)]:
                return False
    return True


@njit(cache=True, inline="always")
def _within(q, limit):
    """``q``, put back on the circle of radius ``limit`` if it lies beyond it (a move's end, in the arena)."""
    if q.real * q.real + q.imag * q.imag <= limit * limit * (1.0 - 1e-9):
        return q  # surely abs(q) <= limit (the test below), without the square root
    r = hypot.absolute(q)
    return q * (limit / r) if r > limit else q


@njit(cache=True, inline="always")
def _unconstrained(i, seen, role, still2, gain, gain2, contact2, lead, limit):
    """Whether :func:`_gather` files no constraint on standing robot i (then its answer is u = 0, not pressed).

    The same tests as :func:`_pair` and the arena's in :func:`_gather` with |u| = 0, without filing.
    """
    p = seen[i]
    for j in range(seen.size):
        if j != i and role[j] != ABSENT:
            dp = seen[j] - p
            d2 = dp.real * dp.real + dp.imag * dp.imag
            if d2 <= still2:
                d = math.sqrt(d2)
                if gain2 * (d2 - contact2 - lead * d) < 0.0:
                    return False
    return gain * (limit * limit - (p.real * p.real + p.imag * p.imag)) >= 0.0


@njit(cache=True)
def _apply(grid, z, before, want, role, speed, dt, limit, gain, lead, aim, sequential, margin, contact2,
           restless, normals, rhs):
    """:func:`apply`'s step: the search's scratch arrays, then :func:`_sweep`; ``grid`` is None to scan every robot.

    Only what the step's search uses is made: the scan of every robot needs no bitmap, no buckets and
    no strips (compiled once for each of the three searches: Numba resolves the ``is None`` tests).
    """
    n = z.size
    seen = z if sequential else before
    if grid is None:
        return _sweep(None, None, None, z, before, want, role, speed, dt, limit, gain, lead, aim, sequential,
                      margin, contact2, restless, seen, normals, rhs, None, None)
    found = np.empty(n, dtype=np.int64)
    marks = np.zeros((n + 63) // 64, dtype=np.uint64)  # spatial.within's bitmap
    hot = np.zeros(grid[0].size - 1, dtype=np.bool_)  # buckets holding a robot that may have moved
    movers = 0
    for j in range(n):
        movers += role[j] == MOVABLE and want[j] != 0.0
        if restless[j] and role[j] != ABSENT:
            hot[spatial.bucket(grid[2][j], grid[3][j], hot.size - 1)] = True
    if 8 * movers >= n and movers >= CROWD:  # strips for the lens's searches in a crowd: O(n log n) a step
        return _sweep(grid, _strips(before, seen, role != ABSENT, grid[4] ** -1), hot, z, before, want, role,
                      speed, dt, limit, gain, lead, aim, sequential, margin, contact2, restless, seen, normals,
                      rhs, found, marks)
    return _sweep(grid, None, hot, z, before, want, role, speed, dt, limit, gain, lead, aim, sequential, margin,
                  contact2, restless, seen, normals, rhs, found, marks)


@njit(cache=True)
def _sweep(grid, lay, hot, z, before, want, role, speed, dt, limit, gain, lead, aim, sequential, margin, contact2,
           restless, seen, normals, rhs, found, marks):
    """:func:`apply`'s loop over the robots, in index order; ``lay`` the strips, or None."""
    n = z.size
    gain2 = gain * gain
    still = reach(0.0, gain2, contact2, lead)
    still2 = still * still * (1.0 + 1e-9) + 1e-12  # _gather's bound for a standing robot
    infeasible = 0
    for i in range(n):
        pressed = restless[i]
        restless[i] = False
        if role[i] != MOVABLE:
            continue
        a = want[i] * (aim / dt)
        if a == 0.0:
            if grid is not None and not pressed and _quiet(grid, hot, i):
                continue
            if grid is None and _unconstrained(i, seen, role, still2, gain, gain2, contact2, lead, limit):
                continue  # what _velocity finds: no constraint can bind, u = 0
        u, length, feasible, deep = _velocity(grid, lay, i, a, seen, role, margin, gain, contact2, lead, limit,
                                              normals, rhs, found, marks)
        if not feasible:
            infeasible += 1
        if length > speed[i]:
            u *= speed[i] / length
        restless[i] = deep  # pressed: solve it next step whatever moves
        if u == 0.0:
            continue
        restless[i] = True
        z[i] = _within(before[i] + u * dt, limit)
        if sequential and lay is not None:
            lay[0][lay[4][i]] = z[i]
        if grid is not None:
            hot[spatial.bucket(grid[2][i], grid[3][i], hot.size - 1)] = True
    return infeasible
