"""General monotone utilities (the paper's Remark 1), solved numerically.

    pi(n, theta) = -c_a + kappa + theta + lambda * f(n),   f strictly decreasing

with ``form`` one of

- ``exponential``: f(n) = exp(-(n + 1)), the paper's utility;
- ``log``: f(n) = -ln(n + 1);
- ``linear``: f(n) = -n;

or, from Python, any strictly decreasing ``function``. The mixed-equilibrium
probability follows the paper's derivation: with n others foraging and
N - n idle robots each starting with probability p, the expected number of
foragers is n + (N - n) p, and p solves pi(n + (N - n) p, theta) = 0. It is
found by Brent's method to 1e-14; it is 0 where pi(n, theta) <= 0 and 1 where
pi(N, theta) >= 0 or foraging is strictly dominant. On the exponential form
it agrees with the closed form of :mod:`negative_feedback`.

The built-in forms are solved in compiled code (:func:`monotone_probability`,
:func:`monotone_expected`), by SciPy's own Brent iteration step for step
(:mod:`.roots`): the same roots, bit for bit, so that the kernel decides
without Python. A ``function`` from Python is solved by ``scipy.optimize.brentq``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.contract import Decentralised
from colony_abm.mechanisms.roots import FORM_CODES, RTOL, utility, utility_root

FORMS: dict[str, tuple[Callable[[float], float], float]] = {
    # form: (f, f at infinity)
    "exponential": (lambda n: math.exp(-(n + 1.0)), 0.0),
    "log": (lambda n: -math.log(n + 1.0), -math.inf),
    "linear": (lambda n: -n, -math.inf),
}


@dataclass(frozen=True)
class MonotoneUtility(Decentralised):
    """Negative feedback through any utility decreasing in n (mixed equilibrium found numerically)."""

    form: str = "exponential"
    cost: float = 1.0
    kappa: float = 0.25
    lam: float = 5.5
    function: Callable[[float], float] | None = None
    f_infinity: float = math.nan

    name: ClassVar[str] = "monotone_utility"
    aliases: ClassVar[dict[str, str]] = {"lambda": "lam"}
    feedback: ClassVar[str] = "negative"

    def __post_init__(self) -> None:
        if self.function is None and self.form not in FORMS:
            raise ScenarioError(
                f"mechanism.params.form: must be one of {', '.join(FORMS)}, got {self.form!r}")

    def f(self, n: float) -> float:
        """The decreasing feedback term."""
        return self.function(n) if self.function is not None else FORMS[self.form][0](n)

    @property
    def _f_inf(self) -> float:
        """f at infinity: the form's, or ``f_infinity`` (-inf unless given) for a ``function``."""
        if self.function is not None:
            return self.f_infinity if not math.isnan(self.f_infinity) else -math.inf
        return FORMS[self.form][1]

    def _compiled(self) -> tuple[int, float, float, float, float] | None:
        """(form code, c_a, kappa, lambda, f at infinity) of a built-in form, None for a ``function``."""
        if self.function is not None:
            return None
        return FORM_CODES[self.form], self.cost, self.kappa, self.lam, FORMS[self.form][1]

    def marginal_utility(self, n: float, theta: float, cost: float | None = None) -> float:
        """pi(n, theta) = -c_a + kappa + theta + lambda f(n)."""
        c = self.cost if cost is None else cost
        return -c + self.kappa + theta + self.lam * self.f(n)

    def bounds(self, n_present: float = math.inf, cost: float | None = None) -> tuple[float, float]:
        """Lemma 1 for this utility: (idle dominant at or below, forage dominant at or above)."""
        c = self.cost if cost is None else cost
        low_end = self._f_inf if math.isinf(n_present) else self.f(n_present - 1.0)
        return c - self.kappa - self.lam * self.f(0.0), c - self.kappa - self.lam * low_end

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        """The p with pi(n + (N - n) p, theta) = 0 (0 and 1 at the dominant ends)."""
        c = self.cost if cost is None else cost
        rule = self._compiled()
        if rule is not None:
            p = monotone_probability(rule[0], c, rule[2], rule[3], rule[4], float(n), float(theta), n_present)
            if not math.isnan(p):
                return p  # else SciPy's brentq below, which raises as it did
        if self.marginal_utility(n, theta, c) <= 0.0:
            return 0.0
        if theta >= c - self.kappa - self.lam * self._f_inf:
            return 1.0
        idle = n_present - n
        if idle <= 0 or self.marginal_utility(n_present, theta, c) >= 0.0:
            return 1.0
        from scipy.optimize import brentq  # at first use: a compiled rule never needs it

        return brentq(lambda p: self.marginal_utility(n + idle * p, theta, c), 0.0, 1.0,
                      xtol=1e-14, rtol=1e-15)

    def expected_foragers(self, theta: float, cost: float | None = None) -> float:
        """n* >= 0 with pi(n*, theta) = 0 (0 if idling dominates, inf if foraging does)."""
        c = self.cost if cost is None else cost
        rule = self._compiled()
        if rule is not None:
            x = monotone_expected(rule[0], c, rule[2], rule[3], rule[4], float(theta))
            if not math.isnan(x):
                return x
        if self.marginal_utility(0.0, theta, c) <= 0.0:
            return 0.0
        if theta >= c - self.kappa - self.lam * self._f_inf:
            return math.inf
        from scipy.optimize import brentq

        hi = 1.0
        while self.marginal_utility(hi, theta, c) > 0.0:
            hi *= 2.0
        return brentq(lambda x: self.marginal_utility(x, theta, c), 0.0, hi, xtol=1e-13)

    def equilibrium(self, theta: float, n_present: int) -> float:
        """n*(theta) clipped to [0, n_present]."""
        return min(float(n_present), self.expected_foragers(theta))

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """:meth:`equilibrium` for a whole column, value for value (compiled for a built-in form)."""
        rule = self._compiled()
        theta = np.asarray(theta, dtype=np.float64)
        present = np.asarray(n_present, dtype=np.float64)
        if rule is None:
            return super().equilibria(theta, present)
        out = _equilibria(*rule, theta, present)
        missed = np.isnan(out)  # where SciPy would raise: ask it, so that it does
        if missed.any():
            out[missed] = [self.equilibrium(t, int(n)) for t, n in zip(theta[missed], present[missed], strict=True)]
        return out

    def notes(self) -> list[str]:
        low, high = self.bounds()
        out = []
        if math.isinf(high):
            out.append(f"with the {self.form} form foraging is never strictly dominant: "
                       "pi falls without bound in n")
        if low < 0:
            out.append(f"idling is never strictly dominant for theta >= 0 (lower Lemma 1 bound {low:.4g})")
        return out


@njit(cache=True)
def monotone_probability(form: int, c: float, kappa: float, lam: float, f_inf: float, n: float, theta: float,
                         n_present: int) -> float:
    """MonotoneUtility.probability for a built-in form, operation for operation (NaN where brentq raises)."""
    if utility(form, c, kappa, lam, n, theta) <= 0.0:
        return 0.0
    if theta >= c - kappa - lam * f_inf:
        return 1.0
    idle = n_present - n
    if idle <= 0 or utility(form, c, kappa, lam, float(n_present), theta) >= 0.0:
        return 1.0
    return utility_root(form, c, kappa, lam, theta, n, idle, 0.0, 1.0, 1e-14, 1e-15)


@njit(cache=True)
def monotone_expected(form: int, c: float, kappa: float, lam: float, f_inf: float, theta: float) -> float:
    """MonotoneUtility.expected_foragers for a built-in form, operation for operation (NaN where brentq raises)."""
    if utility(form, c, kappa, lam, 0.0, theta) <= 0.0:
        return 0.0
    if theta >= c - kappa - lam * f_inf:
        return math.inf
    hi = 1.0
    while utility(form, c, kappa, lam, hi, theta) > 0.0:
        hi *= 2.0
    return utility_root(form, c, kappa, lam, theta, 0.0, 1.0, 0.0, hi, 1e-13, RTOL)


@njit(cache=True)
def _equilibria(form: int, c: float, kappa: float, lam: float, f_inf: float, theta: np.ndarray,
                n_present: np.ndarray) -> np.ndarray:
    """min(N, n*(theta)) row by row (NaN where brentq raises)."""
    out = np.empty(theta.size)
    for k in range(theta.size):
        x = monotone_expected(form, c, kappa, lam, f_inf, theta[k])
        out[k] = x if math.isnan(x) else min(n_present[k], x)
    return out
