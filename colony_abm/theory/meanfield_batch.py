"""Many trajectories of the mean-field map at once, lane for lane equal to :func:`meanfield.simulate`.

A lane is one run of the map: its own start, robots present and (for a
phase map) mechanism parameters. Each step is the scalar map's arithmetic
on columns, the same IEEE operations in the same order, with the
mechanism's ``probability_columns`` (its column method, the C library's exp and
log) in place of ``probability``: a lane's survival and last state equal
the scalar run's bit for bit (tested). Only mechanisms with a column method
and no per-robot thresholds run here (:func:`supports`); the others keep
the scalar loop. A phase map of 49 cells costs one column step per step
instead of 49 scalar ones.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from colony_abm.theory.meanfield import MeanField, Rates, Rule

Columns = tuple[np.ndarray, ...]


def supports(rule: Rule) -> bool:
    """Whether ``rule`` runs in columns: a column method, and not a quenched population."""
    return not rule.quenched and hasattr(rule.mechanism, "probability_columns")


@dataclass(frozen=True)
class Lanes:
    """What the runs of a batch ended with: the step each failed at (-1: survived) and the last states."""

    failed_step: np.ndarray   # int, per lane
    final: np.ndarray         # (7, lanes), as meanfield.STATE
    present: np.ndarray       # robots present at the end, per lane

    @property
    def survived(self) -> np.ndarray:
        return self.failed_step < 0


@functools.lru_cache(maxsize=16)
def _table(rates: Rates) -> tuple[np.ndarray, np.ndarray]:
    """(team sizes, the five legs' series as rows), as arrays."""
    return np.asarray(rates.teams), np.array([rates.search_fresh, rates.search_memory, rates.return_time,
                                              rates.cost_rate, rates.cost_fresh])


def legs(rates: Rates, n: np.ndarray, dt: float) -> Columns:
    """:meth:`MeanField.legs` for a column of n (the same interpolation, term for term)."""
    teams, series = _table(rates)
    if teams.size == 1:
        k, f, j = np.zeros(n.shape, dtype=np.intp), np.zeros(n.shape), np.zeros(n.shape, dtype=np.intp)
    else:
        k = np.clip(np.searchsorted(teams, n, side="right") - 1, 0, teams.size - 2)
        f = (n - teams[k]) / (teams[k + 1] - teams[k])
        low, high = n <= teams[0], n >= teams[-1]
        k = np.where(low, 0, np.where(high, teams.size - 2, k))
        f = np.where(low, 0.0, np.where(high, 1.0, f))
        j = k + 1
    at_k = series[:, k]
    values = at_k + f * (series[:, j] - at_k)
    chances = np.minimum(1.0, dt / values[:3])
    return chances[0], chances[1], chances[2], values[3] * dt, values[4] * dt


def decisions(rule: Rule, n: np.ndarray, theta: np.ndarray, present: np.ndarray,
              redecide: bool) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Rule.decisions` for columns (the two-point closure or the plain rule): the mechanism
    is asked once a step, for the four counts of every lane at once."""
    probability = rule.mechanism.probability_columns
    whole = np.maximum(1.0, np.round(present))
    idle = present - n
    others = np.maximum(n - 1.0, 0.0)
    if not rule.two_point:
        p = probability(np.stack([n, others]), theta, whole)
        return np.where(idle <= 1e-12, 0.0, p[0]), (p[1] if redecide else np.zeros(n.shape))
    low, low_o = np.floor(n), np.floor(others)
    f, f_o = n - low, others - low_o
    p = probability(np.stack([low, low + 1, low_o, low_o + 1]), theta, whole)
    drafts = (1 - f) * (present - low) * p[0]
    drafts = np.where(f > 0, drafts + f * np.maximum(0.0, present - low - 1) * p[1], drafts)
    draft = np.where(idle <= 1e-12, 0.0, np.minimum(1.0, drafts / np.where(idle <= 1e-12, 1.0, idle)))
    if not redecide:
        return draft, np.zeros(n.shape)
    stay = (1 - f_o) * p[2]
    return draft, np.where(f_o > 0, stay + f_o * p[3], stay)


def advance(mf: MeanField, x: Columns, present: np.ndarray) -> Columns:
    """:meth:`MeanField.advance` for columns."""
    sf, sm, r, j, df, dm, dr = x
    jmax, loss, source = mf._world
    n = sf + sm + r
    theta = 1.0 - (j - df - dm - dr) / jmax
    draft, stay = decisions(mf.rule, n, theta, present, mf.redecide)
    drafts = (present - n) * draft
    qf, qm, qr, cost, cost_f = legs(mf.rates, n, mf.dt)
    home = qr * r
    df_, dm_, dr_ = df + cost_f * sf, dm + cost * sm, dr + cost * r
    energy = np.minimum(jmax, j - loss + home * source - qr * dr_)
    return (sf - qf * sf + drafts, sm - qm * sm + home * stay, r + qf * sf + qm * sm - home,
            energy, df_ * (1 - qf), dm_ * (1 - qm), dr_ * (1 - qr) + qf * df_ + qm * dm_)


def idle_balance(mf: MeanField, n: np.ndarray, theta: np.ndarray, present: float) -> np.ndarray:
    """:func:`meanfield._idle_balance` at each (n, theta) of the columns: drafts less the robots going idle."""
    qf, qm, qr, _, _ = legs(mf.rates, n, mf.dt)
    draft, pr = decisions(mf.rule, n, theta, np.full(n.shape, present), mf.redecide)  # pr: 0 without redecide
    deliveries = n / ((1 - pr) / qf + pr / qm + 1 / qr)
    return (present - n) * draft - deliveries * (1 - pr)


def illinois(f: Callable[[np.ndarray, np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
             xtol: float = 1e-9, maxiter: int = 100) -> np.ndarray:
    """:func:`meanfield._illinois` on every bracket [lo, hi] at once, lane for lane the same iterates:
    ``f(x, lanes)`` is the function of the lanes named (indices) at x. A lane stops as the scalar
    method stops; the others go on."""
    lo, hi = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)
    every = np.arange(lo.size)
    flo, fhi = f(lo, every), f(hi, every)
    x = np.where(flo == 0.0, lo, hi)
    going = (flo != 0.0) & (fhi != 0.0)
    x[going] = lo[going]
    kept = np.zeros(lo.size, dtype=np.int8)
    for _ in range(maxiter):
        lanes = np.flatnonzero(going)
        if lanes.size == 0:
            break
        a, b, fa, fb = lo[lanes], hi[lanes], flo[lanes], fhi[lanes]
        previous, new = x[lanes], (a * fb - b * fa) / (fb - fa)
        x[lanes] = new
        fx = f(new, lanes)
        done = (fx == 0.0) | (np.abs(new - previous) < xtol)
        going[lanes[done]] = False
        on = ~done
        upper = on & ((fx > 0.0) == (fb > 0.0))
        lower = on & ~upper
        k = kept[lanes]
        up, low = lanes[upper], lanes[lower]
        hi[up], fhi[up] = new[upper], fx[upper]
        flo[up] = np.where(k[upper] == -1, fa[upper] / 2.0, fa[upper])
        kept[up] = -1
        lo[low], flo[low] = new[lower], fx[lower]
        fhi[low] = np.where(k[lower] == 1, fb[lower] / 2.0, fb[lower])
        kept[low] = 1
    return x


def remove(x: Columns, present: np.ndarray, count: float, choice: str) -> tuple[Columns, np.ndarray]:
    """:func:`meanfield.remove` for columns: ``count`` robots leave every lane."""
    taken = np.minimum(float(count), present)
    n = x[0] + x[1] + x[2]
    idle = present - n
    if choice == "foragers_first":
        from_active = np.minimum(taken, n)
    elif choice == "idle_first":
        from_active = np.maximum(0.0, taken - idle)
    else:
        from_active = taken * n / present
    with np.errstate(divide="ignore", invalid="ignore"):
        keep = np.where(n > 0, 1.0 - from_active / n, 1.0)
    keep = np.where(taken <= 0, 1.0, keep)
    out = tuple(v * keep if k in (0, 1, 2, 4, 5, 6) else v for k, v in enumerate(x))
    return out, np.where(taken <= 0, present, present - taken)


def simulate(mf: MeanField, start: np.ndarray, present: np.ndarray, first: int,
             removals: Mapping[int, Sequence[tuple[float, str]]]) -> Lanes:
    """Every lane of ``start`` (7 x lanes) run from step ``first`` to the horizon, as :func:`meanfield.simulate`
    with ``record=False``: a lane stops where J - D <= 0 (its state there is its last). ``removals``:
    (count, choice) by step index, as the scalar run schedules them."""
    steps = removals
    x: Columns = tuple(np.array(v, dtype=np.float64) for v in start)
    present = np.array(present, dtype=np.float64)
    failed = np.full(present.shape, -1, dtype=np.int64)
    final, final_present = np.empty((7, present.size)), np.empty(present.size)
    last = mf.scenario.time.steps - 1
    with np.errstate(all="ignore"):
        for k in range(first, mf.scenario.time.steps):
            for count, choice in steps.get(k, []):
                x, present = remove(x, present, count, choice)
            w = x[3] - x[4] - x[5] - x[6]
            ends = (w <= 0) & (failed < 0)
            if ends.any():
                failed[ends] = k
                final[:, ends], final_present[ends] = np.array(x)[:, ends], present[ends]
                if (failed >= 0).all():
                    break
            if k < last:
                x = advance(mf, x, present)
    alive = failed < 0
    final[:, alive], final_present[alive] = np.array(x)[:, alive], present[alive]
    return Lanes(failed, final, final_present)


def stacked(mechanism: Any, values: dict[str, np.ndarray]) -> Any:
    """``mechanism`` with the named fields replaced by columns: one mechanism per lane."""
    import dataclasses

    return dataclasses.replace(mechanism, **values)
