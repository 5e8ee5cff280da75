"""When can a mechanism leave idle robots idle while the colony starves? (docs/theory.md)

The urgency theta = 1 - (J - deficits) / J_max rises toward 1 as the colony
starves, and the colony fails when it reaches 1. Three numbers decide whether a
*coordination* failure (idle robots idle while the energy runs out) can happen,
as against a *capacity* failure (the robots present cannot out-forage the loss):

- :func:`forage_dominance`: the theta from which every idle robot forages
  (probability >= 1 - ``EPSILON_P``) whatever the count n of others active.
  At or above it nobody stays idle, so if it lies below theta_late every
  failure is a capacity failure;
- :func:`capacity_limit`: K, the fewest robots whose foraging out-paces the
  trickle loss and their own movement, measured by simulating teams of
  always-foraging robots (:mod:`colony_abm.theory.capacity`); :func:`capacity`
  also gives K_fresh, for robots that start every trip from scratch (as a
  robot just drafted does), and theta_late;
- :func:`stall_count`: the largest n such that, with at most n others active,
  an idle robot is (almost surely) not drafted before theta reaches a given
  value: its expected number of drafts while theta climbs there at the
  trickle's pace is at most ``EPSILON_DRAFTS``.

:func:`cascade_regime` combines them for a scenario. It asks about
theta_late = 1 - loss * fresh trip time / J_max, the last urgency at which
a robot drafted can still bring energy home before the colony fails: a
coordination failure is possible when the robots present can sustain the
colony at all (N_p >= limit) and at some count n of active robots below
the fresh limit the idle robots are expected to be drafted fewer times
than the robots missing before theta_late.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from functools import lru_cache
from statistics import NormalDist
from typing import Any

import numpy as np

from colony_abm.config import Scenario, build_mechanism
from colony_abm.mechanisms.centralised import CentralisedMILP
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.no_feedback import NoFeedback
from colony_abm.mechanisms.positive_feedback import PositiveFeedback, PositiveFeedbackBestResponse
from colony_abm.mechanisms.response_threshold import ResponseThreshold
from colony_abm.mechanisms.utilities import MonotoneUtility
from colony_abm.runtime import memo
from colony_abm.theory.capacity import NO_TEAM, Capacity, measure

EPSILON_P = 1e-6         # "probability 1" for the noisy games: at least 1 - EPSILON_P per step
EPSILON_DRAFTS = 0.05    # a stall: at most this many expected drafts of one idle robot
PAPER_PACE = 0.1 * (1800.0 / 1799.0) / 100.0  # theta's rise per step from the trickle alone, in paper
_Z = NormalDist().inv_cdf(1.0 - EPSILON_P)


@dataclass(frozen=True)
class CascadeRegime:
    """Whether a coordination failure is possible for a mechanism in a scenario, and why."""

    mechanism: str
    feedback: str
    possible: bool
    reason: str
    dominance_theta: float
    stall_count: float
    capacity_limit: int

    def line(self) -> str:
        """One line: ``name: cascade possible|excluded: reason``."""
        verdict = "cascade possible" if self.possible else "cascade excluded"
        return f"{self.mechanism}: {verdict}: {self.reason}"


# ---------------------------------------------------------------- dominance


def forage_dominance(mechanism: Any, n_present: int) -> float:
    """The theta at or above which every idle robot forages whatever n (math.inf if never).

    "Forages" means probability 1 for the step rules and at least
    1 - EPSILON_P for the noisy games; for a strict threshold (no feedback,
    response thresholds) the value is the threshold itself, the infimum.
    -math.inf means: at every theta.
    """
    cost = getattr(mechanism, "cost", 1.0)
    if isinstance(mechanism, NegativeFeedback) and not mechanism.log_of_negative:
        return mechanism.theta_high
    if isinstance(mechanism, PositiveFeedbackBestResponse):
        return cost - mechanism.kappa + _noise_margin(mechanism.sigma)  # the worst case: n = 0
    if isinstance(mechanism, PositiveFeedback):
        return mechanism.threshold(n_present) + _noise_margin(mechanism.sigma)
    if isinstance(mechanism, NoFeedback):
        return cost - mechanism.kappa
    if isinstance(mechanism, MonotoneUtility):
        return _monotone_dominance(mechanism, n_present)
    if isinstance(mechanism, ResponseThreshold):
        lowest = min(mechanism.thresholds) if mechanism.thresholds else mechanism.low
        return 1.0 - (lowest + mechanism.shift)  # every threshold moves by the shift
    if isinstance(mechanism, CentralisedMILP):
        if mechanism.lam <= 0:
            return -math.inf
        # target ceil(n* - 1e-9) reaches n_present once n* > n_present - 1 + 1e-9
        return cost - mechanism.kappa - mechanism.lam * math.exp(-(n_present + 1e-9))
    return _numeric_dominance(mechanism, n_present)


def _noise_margin(sigma: float) -> float:
    return sigma * _Z if sigma > 0 else 0.0


def _monotone_dominance(mechanism: MonotoneUtility, n_present: int) -> float:
    """p = 1 once pi(N, theta) >= 0 (then for every n <= N), or past c_a - kappa - lambda f(inf)."""
    c = mechanism.cost
    at_n = c - mechanism.kappa - mechanism.lam * mechanism.f(float(n_present))
    return min(at_n, c - mechanism.kappa - mechanism.lam * mechanism._f_inf)


def _numeric_dominance(mechanism: Any, n_present: int) -> float:
    """Bisection on the reachable theta in [0, 1] of min over n of p(n, theta) >= 1 - EPSILON_P.

    For a mechanism without a closed form here; p must not fall as theta
    rises. math.inf if it is not dominant even just below 1, -math.inf if it is at 0.
    """
    def dominant(theta: float) -> bool:
        return min(mechanism.probability(n, theta, n_present) for n in range(n_present)) >= 1.0 - EPSILON_P

    lo, hi = 0.0, 1.0 - 1e-9
    if not dominant(hi):
        return math.inf
    if dominant(lo):
        return -math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if dominant(mid) else (mid, hi)
    return hi


# ---------------------------------------------------------------- stalls


def expected_drafts(mechanism: Any, n: int, n_present: int, theta: float = 1.0,
                    pace: float = PAPER_PACE) -> float:
    """One idle robot's expected drafts, with n others active, while theta climbs from 0 to ``theta``.

    theta rises by ``pace`` a step (the trickle alone: a stalled colony
    delivers nothing); the sum of the per-step probabilities is taken over
    theta_j = theta - 1e-9 - j * pace >= 0, so the value just below
    ``theta`` always counts.
    """
    top = theta - 1e-9
    if top < 0:
        return 0.0
    grid = top - pace * np.arange(int(top / pace) + 1)
    return float(sum(mechanism.probability(n, float(t), n_present) for t in grid))


def stall_count(mechanism: Any, n_present: int, theta: float = 1.0, pace: float = PAPER_PACE) -> float:
    """The largest n such that, with at most n others active, an idle robot stays idle up to ``theta``.

    "Stays idle": for every m in 0..n, ``expected_drafts(m, theta)`` <=
    EPSILON_DRAFTS (for the step rules: p = 0 at every theta < ``theta``).
    -1.0 when even with no robot active an idle robot is drafted;
    n_present - 1 when it never is. The centralised authority sends nobody
    while n >= k(theta), its target, so its initial segment is empty (-1)
    unless k(theta^-) = 0; response thresholds likewise (-1 unless no
    threshold is crossed before ``theta``).
    """
    if isinstance(mechanism, CentralisedMILP):
        return float(n_present - 1) if mechanism.target(theta - 1e-9, n_present) == 0 else -1.0
    if isinstance(mechanism, ResponseThreshold):
        return float(n_present - 1) if forage_dominance(mechanism, n_present) >= theta else -1.0
    count = -1
    for n in range(n_present):
        if expected_drafts(mechanism, n, n_present, theta, pace) > EPSILON_DRAFTS:
            break
        count = n
    return float(count)


def _stalled_counts(mechanism: Any, n_present: int, needed: int, theta: float, pace: float) -> list[int]:
    """The counts n < ``needed`` at which the colony's idle robots are not drafted enough by ``theta``.

    n stalls when the expected drafts of all N_p - n idle robots, each
    ``expected_drafts(n)``, fall short of the ``needed - n`` robots missing.
    """
    counts = range(min(needed, n_present))
    if isinstance(mechanism, CentralisedMILP):
        k = mechanism.target(theta - 1e-9, n_present)
        return [n for n in counts if n >= k]
    if isinstance(mechanism, ResponseThreshold):
        return list(counts) if forage_dominance(mechanism, n_present) >= theta else []
    return [n for n in counts
            if (n_present - n) * expected_drafts(mechanism, n, n_present, theta, pace) < needed - n]


# ---------------------------------------------------------------- capacity


def capacity_limit(scenario: Scenario) -> int:
    """K, the fewest robots that forage on and out-forage the loss (robots + 1 if no team of them does)."""
    return capacity(scenario).needed()


def present_after_recruitments(scenario: Scenario) -> int:
    """Robots left once every recruitment of the scenario has taken its count (at least 1)."""
    return max(1, scenario.robots.count - sum(r.count for r in scenario.human.recruitments))


def capacity(scenario: Scenario) -> Capacity:
    """:func:`colony_abm.theory.capacity.measure` of ``scenario``, remembered for this scenario object."""
    return memo.by_identity(_SEEN_CAPACITY, scenario, lambda: measure(scenario))


_SEEN_CAPACITY: dict[int, tuple[Scenario, Any]] = {}
_SEEN_REGIME: dict[int, tuple[Scenario, Any]] = {}


# ---------------------------------------------------------------- the regime


def cascade_regime(mechanism: Any, scenario: Scenario) -> CascadeRegime:
    """Whether ``mechanism`` can leave idle robots idle while ``scenario``'s colony starves.

    With N_p robots present after the scenario's recruitments and the limits
    K (foraging on), K_fresh (every trip from scratch) and theta_late from
    :func:`capacity`: possible iff N_p >= K (the colony can be sustained at
    all), forage dominance lies at or above theta_late, and some count
    n < K_fresh of active robots stalls up to theta_late: the N_p - n idle
    robots are expected to be drafted fewer than K_fresh - n times by then
    (those active, re-deciding after each delivery, may be too few). Robots of their own cost (Remark 4) are
    judged by the dearest one.
    """
    cap = capacity(scenario)
    present = present_after_recruitments(scenario)
    mechanism = _dearest(mechanism, scenario)
    name, feedback = mechanism.name, getattr(mechanism, "feedback", "?")
    pace = scenario.energy.trickle_loss * scenario.time.dt / scenario.energy.capacity
    try:
        dominance = forage_dominance(mechanism, present)
        stall = stall_count(mechanism, present, cap.theta_late, pace)
        stalled = _stalled_counts(mechanism, present, cap.needed(fresh=True), cap.theta_late, pace)
    except Exception as exc:  # no probability(), or one that rejects a theta: never break a run
        return CascadeRegime(name, feedback, False, "no theory for this mechanism (probing its "
                             f"probability failed: {type(exc).__name__})", math.nan, math.nan, cap.needed())
    late = f"theta_late = {cap.theta_late:.3f}"

    def regime(possible: bool, reason: str) -> CascadeRegime:
        return CascadeRegime(name, feedback, possible, reason, dominance, stall, cap.needed())

    if cap.K is None:
        return regime(False, NO_TEAM.format(n=cap.robots) + ": every failure is a capacity failure")
    if present < cap.K:
        return regime(False, f"{present} robots present, fewer than the capacity limit {cap.K}: "
                             "every failure is a capacity failure")
    if dominance < cap.theta_late:
        return regime(False, f"foraging dominant from theta = {dominance:.3f}, below {late}: "
                             "every idle robot is drafted in time")
    fresh = cap.needed(fresh=True)
    if not stalled:
        return regime(False, f"forage dominance at theta = {_fmt(dominance)} is out of reach ({late}), but "
                             f"at every count below {fresh} (the robots needed when each trip "
                             "starts from scratch) idle robots are drafted")
    where = _counts(stalled)
    return regime(True, f"forage dominance at theta = {_fmt(dominance)} is out of reach ({late}) and with "
                        f"{where} active (fewer than the {fresh} needed when each trip starts "
                        "from scratch) idle robots stay idle")


def _dearest(mechanism: Any, scenario: Scenario) -> Any:
    costs = list(scenario.robots.costs)
    spread = scenario.robots.cost_spread
    cost = getattr(mechanism, "cost", None)
    if cost is None or not (costs or spread) or isinstance(mechanism, type) or not dataclasses.is_dataclass(mechanism):
        return mechanism
    dearest = max(costs) if costs else cost + spread
    return dataclasses.replace(mechanism, cost=float(dearest))


def _fmt(x: float) -> str:
    return f"{x:.3f}" if math.isfinite(x) else ("never" if x > 0 else "always")


def _counts(counts: list[int]) -> str:
    if len(counts) == 1:
        return f"n = {counts[0]}"
    if counts == list(range(counts[0], counts[-1] + 1)):
        return f"n = {counts[0]}..{counts[-1]}"
    return "n in {" + ", ".join(map(str, counts)) + "}"


def regime_for(scenario: Scenario, mechanism: Any = None) -> CascadeRegime:
    """:func:`cascade_regime` of the scenario's own mechanism (or the instance given, which a run used),
    cached per (mechanism, scenario)."""
    own, regime = memo.by_identity(_SEEN_REGIME, scenario, lambda: _own_regime(scenario))
    return regime if mechanism is None or mechanism is own else _regime_for(scenario, mechanism)


def _own_regime(scenario: Scenario) -> tuple[Any, CascadeRegime]:
    mechanism = build_mechanism(scenario)
    return mechanism, _regime_for(scenario, mechanism)


def _regime_for(scenario: Scenario, mechanism: Any) -> CascadeRegime:
    key = json.dumps(scenario.to_dict(), sort_keys=True, default=str)
    try:
        return _regime_cached(mechanism, key)
    except TypeError:  # a mechanism with an unhashable parameter
        return cascade_regime(mechanism, scenario)


@lru_cache(maxsize=256)
def _regime_cached(mechanism: Any, key: str) -> CascadeRegime:
    from colony_abm.config import from_mapping

    return cascade_regime(mechanism, from_mapping(json.loads(key)))


def regimes(scenario: Scenario, params: dict[str, Any] | None = None,
            names: list[str] | None = None) -> list[CascadeRegime]:
    """:func:`cascade_regime` of every registered mechanism (or ``names``) in ``scenario``.

    Each mechanism starts from its own defaults; of ``params`` it takes those
    it has (so ``kappa = 0`` reaches every game and leaves the thresholds alone).
    """
    from colony_abm.mechanisms import registry

    out = []
    for name in names or registry.names():
        cls = registry.get(name)
        aliases = getattr(cls, "aliases", {})
        fields = getattr(cls, "__dataclass_fields__", {})
        own = {k: v for k, v in (params or {}).items() if aliases.get(k, k) in fields}
        if name == scenario.mechanism.name:  # the scenario's own mechanism keeps its parameters
            own = {**scenario.mechanism.params, **own}
        resolved = scenario.replace({"mechanism.name": name, "mechanism.params": own})
        out.append(regime_for(resolved))
    return out
