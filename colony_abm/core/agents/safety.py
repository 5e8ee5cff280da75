"""The safety step in plain Python, for the agents engine: one robot's barrier filter, and the overlap projection.

These are the rules of :mod:`colony_abm.core.motion.barrier` and :mod:`colony_abm.core.motion.separation`
(read their docstrings for why), written for one robot at a time on Python
numbers, with the compiled kernels' floating-point operations in their
order: the same constraints gathered in the same order (ascending j, then the
arena), the same exact 2-D solve, the same Gauss-Seidel sweep over pairs. A
complex ``abs`` is the C library's ``hypot`` in Python as in Numba; Python's
``math.hypot`` is not, so it is never used here. These are the scan-all
paths of the kernels; the kernels' grid paths give the same runs (their tests),
so one plain path serves every ``safety.index``.
"""

from __future__ import annotations

import math

from colony_abm.core.motion.barrier import EPS, ROUNDING
from colony_abm.core.motion.separation import ABSENT, MOVABLE, OBSTACLE


def _dot(p: complex, q: complex) -> float:
    return p.real * q.real + p.imag * q.imag


def _parallel(s: float, n: complex) -> bool:
    """abs(s) <= EPS * abs(n), with the kernel's cheap bound first (the same answer)."""
    if abs(s) > EPS * (abs(n.real) + abs(n.imag)) * (1.0 + 1e-7):
        return False
    return abs(s) <= EPS * abs(n)


def solve(a: complex, normals: list[complex], rhs: list[float]) -> tuple[complex, bool]:
    """The u nearest ``a`` with normals[k] . u <= rhs[k] for every k; (a, False) when infeasible.

    Incremental: when the best u so far breaks constraint k, the new best lies on
    k's line, between the bounds the earlier constraints put on it.
    """
    u = a
    size = abs(a) + 1.0
    for k, n in enumerate(normals):
        slack = _dot(n, u)
        if slack <= rhs[k] or slack <= rhs[k] + EPS * (abs(n) * size + abs(rhs[k])):
            continue
        nn = _dot(n, n)
        if nn == 0.0:
            return a, False
        p0 = a - ((_dot(n, a) - rhs[k]) / nn) * n
        w = complex(-n.imag, n.real) / math.sqrt(nn)
        lo, hi = -math.inf, math.inf
        for q in range(k):
            s = _dot(normals[q], w)
            r = rhs[q] - _dot(normals[q], p0)
            if _parallel(s, normals[q]):
                if r < -EPS * (abs(normals[q]) * size + abs(rhs[q])):
                    return a, False
                continue
            if s > 0.0:
                hi = min(hi, r / s)
            else:
                lo = max(lo, r / s)
        if lo > hi:
            if lo - hi > EPS * (size + abs(lo) + abs(hi)):
                return a, False
            t = 0.5 * (lo + hi)
        else:
            t = min(max(0.0, lo), hi)
        u = p0 + t * w
    return u, True


def reach(amag: float, gain2: float, contact2: float, lead: float) -> float:
    """The distance beyond which no pair constraint binds any |u| <= ``amag`` (barrier.reach)."""
    if gain2 == 0.0:
        return 0.0 if amag == 0.0 else math.inf
    b = gain2 * lead + 2.0 * amag
    return (b + math.sqrt(b * b + 4.0 * gain2 * gain2 * contact2)) / (2.0 * gain2)


def constraints(i: int, amag: float, seen: list[complex], role: list[int], gain: float, contact2: float,
                lead: float, limit: float) -> tuple[list[complex], list[float]]:
    """Robot i's barrier constraints that can bind |u| <= ``amag``: one per robot near enough, then the arena's.

    Pair j: 2 (p_j - p_i) . u <= g^2 (d^2 - contact^2 - lead d); arena: 2 p_i . u <= g (limit^2 - |p_i|^2).
    """
    p = seen[i]
    gain2 = gain * gain
    far = reach(amag, gain2, contact2, lead)
    within2 = far * far * (1.0 + 1e-9) + 1e-12
    normals: list[complex] = []
    rhs: list[float] = []
    for j, q in enumerate(seen):
        if j == i or role[j] == ABSENT:
            continue
        dp = q - p
        d2 = dp.real * dp.real + dp.imag * dp.imag
        if d2 > within2:
            continue
        d = math.sqrt(d2)
        b = gain2 * (d2 - contact2 - lead * d)
        if b < 2.0 * d * amag:
            normals.append(2.0 * dp)
            rhs.append(b)
    p2 = p.real * p.real + p.imag * p.imag
    b = gain * (limit * limit - p2)
    if b > 0.0 and b * b >= 4.0 * amag * amag * p2 * (1.0 + 1e-12):
        return normals, rhs
    if b < 2.0 * abs(p) * amag:
        normals.append(2.0 * p)
        rhs.append(b)
    return normals, rhs


def filtered_velocity(i: int, a: complex, seen: list[complex], role: list[int], gain: float, contact2: float,
                      lead: float, limit: float) -> tuple[complex, float, bool]:
    """Robot i's velocity nearest ``a`` that keeps every barrier (barrier._velocity); (u, |u|, feasible).

    An infeasible problem (a pair already nearer than the barrier allows) is
    solved with every negative right-hand side raised to 0: "get no closer". A
    robot standing with every right-hand side negative by rounding alone stands.
    """
    wanted = abs(a)
    amag = wanted
    while True:
        normals, rhs = constraints(i, amag, seen, role, gain, contact2, lead, limit)
        shallow = min([0.0, *rhs]) > -ROUNDING
        if amag == 0.0 and shallow:
            return 0.0j, 0.0, True
        u, feasible = solve(a, normals, rhs)
        if not feasible:
            u, _ = solve(a, normals, [max(r, 0.0) for r in rhs])
            return u, abs(u), shallow
        length = wanted if u == a else abs(u)
        if length <= amag * (1.0 + 1e-12) + 1e-15:
            return u, length, True
        amag = length  # u = 0 was infeasible: constraints farther out may bind


def into_circle(p: complex, limit: float) -> complex:
    """``p`` put back on the circle of radius ``limit`` if it lies beyond it."""
    if p.real * p.real + p.imag * p.imag <= limit * limit * (1.0 - 1e-9):
        return p
    r = abs(p)
    return p * (limit / r) if r > limit else p


def _unit(i: int, j: int, delta: complex, d: float) -> complex:
    """The unit vector from j to i; coincident centres get a fixed direction per pair (separation._unit)."""
    if d > 1e-12:
        return delta / d
    angle = 2.399963229728653 * (i * 7919 + j)
    return complex(math.cos(angle), math.sin(angle))


def _push_apart(z: list[complex], role: list[int], i: int, j: int, contact: float, slack: float) -> float:
    """Push the pair (i, j) apart along its centre line if it overlaps by more than ``slack``; the overlap."""
    delta = z[i] - z[j]
    if delta.real * delta.real + delta.imag * delta.imag > contact * contact * (1.0 + 1e-9):
        return -1.0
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


def project(z: list[complex], role: list[int], radius: float, limit: float, tolerance: float,
            max_iterations: int) -> int:
    """The overlap projection on ``z`` in place (separation.project's scan of all pairs); the sweeps used.

    Back into the arena, then sweeps over pairs i < j (i, then j ascending) pushing
    overlaps apart, each followed by the arena, until a sweep meets no overlap above
    half the tolerance; ``max_iterations + 1`` when the sweeps run out.
    """
    slack = 0.5 * tolerance
    contact = 2.0 * radius
    _into_arena(z, role, limit)
    for sweep in range(max_iterations):
        worst = 0.0
        for i in range(len(z)):
            if role[i] == ABSENT:
                continue
            for j in range(i + 1, len(z)):
                if role[j] == ABSENT or (role[i] == OBSTACLE and role[j] == OBSTACLE):
                    continue
                worst = max(worst, _push_apart(z, role, i, j, contact, slack))
        if worst <= slack:
            return sweep + 1
        _into_arena(z, role, limit)
    return max_iterations + 1


def _into_arena(z: list[complex], role: list[int], limit: float) -> None:
    for i, p in enumerate(z):
        if role[i] == MOVABLE:
            z[i] = into_circle(p, limit)
