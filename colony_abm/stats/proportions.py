"""Proportions: Wilson score intervals (scipy's), exact comparisons, multiple-comparison correction."""

from __future__ import annotations

import numpy as np
from scipy import stats


def wilson(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval for a binomial proportion (scipy's ``binomtest``, method ``wilson``).

    (p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = successes/trials; no trials: [0, 1].
    """
    if trials <= 0:
        return (0.0, 1.0)
    interval = stats.binomtest(int(successes), int(trials)).proportion_ci(confidence_level=level, method="wilson")
    return (float(interval.low), float(interval.high))


def fisher_exact(a_successes: int, a_trials: int, b_successes: int, b_trials: int) -> float:
    """Two-sided p-value of Fisher's exact test of equal proportions."""
    table = [[a_successes, a_trials - a_successes], [b_successes, b_trials - b_successes]]
    return float(stats.fisher_exact(table)[1])


def holm(p_values: list[float]) -> list[float]:
    """Holm's step-down adjustment: family-wise error control, uniformly stronger than Bonferroni."""
    p = np.asarray(p_values, dtype=float)
    order = np.argsort(p)
    adjusted = np.empty_like(p)
    running = 0.0
    m = p.size
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adjusted[i] = running
    return adjusted.tolist()


def newcombe_difference(a_successes: int, a_trials: int, b_successes: int, b_trials: int,
                        level: float = 0.95) -> tuple[float, float, float]:
    """(p_a - p_b, lower, upper): Newcombe's hybrid score interval for independent proportions.

    Newcombe (1998, method 10): from the Wilson limits (l, u) of each proportion,
    lower = d - sqrt((p_a - l_a)^2 + (u_b - p_b)^2), upper = d + sqrt((u_a - p_a)^2 + (p_b - l_b)^2).
    It stays inside [-1, 1] and is informative when a group has no successes at all.
    """
    pa, pb = a_successes / a_trials, b_successes / b_trials
    la, ua = wilson(a_successes, a_trials, level)
    lb, ub = wilson(b_successes, b_trials, level)
    d = pa - pb
    return d, d - float(np.hypot(pa - la, ub - pb)), d + float(np.hypot(ua - pa, pb - lb))


def newcombe_paired_difference(both: int, only_a: int, only_b: int, neither: int,
                               level: float = 0.95) -> tuple[float, float, float]:
    """(p_a - p_b, lower, upper) for paired binary outcomes: Newcombe's (1998b) method 10.

    The pairs form the table [[both, only_a], [only_b, neither]]; p_a = (both + only_a) / n,
    p_b = (both + only_b) / n. The limits combine each margin's Wilson limits, corrected by
    the table's phi coefficient with Newcombe's continuity correction (its numerator
    B = both * neither - only_a * only_b becomes B - n/2 when B > n/2, 0 when 0 <= B <= n/2;
    phi = 0 when a margin is empty), so that perfectly concordant pairs do not make the
    interval collapse: lower = d - sqrt(dl_a^2 - 2 phi dl_a du_b + du_b^2),
    upper = d + sqrt(du_a^2 - 2 phi du_a dl_b + dl_b^2).
    """
    n = both + only_a + only_b + neither
    pa, pb = (both + only_a) / n, (both + only_b) / n
    la, ua = wilson(both + only_a, n, level)
    lb, ub = wilson(both + only_b, n, level)
    margins = float(both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    b = float(both * neither - only_a * only_b)
    corrected = b - n / 2 if b > n / 2 else (b if b < 0 else 0.0)
    phi = corrected / np.sqrt(margins) if margins > 0 else 0.0
    d = pa - pb
    low = d - np.sqrt(max(0.0, (pa - la) ** 2 - 2 * phi * (pa - la) * (ub - pb) + (ub - pb) ** 2))
    high = d + np.sqrt(max(0.0, (ua - pa) ** 2 - 2 * phi * (ua - pa) * (pb - lb) + (pb - lb) ** 2))
    return d, float(low), float(high)


def mcnemar(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: the discordant pairs against Binomial(b + c, 1/2)."""
    total = only_a + only_b
    if total == 0:
        return 1.0
    return float(min(1.0, stats.binomtest(only_a, total, 0.5).pvalue))
