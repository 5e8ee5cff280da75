"""The mechanism contract, and the framework's checks of what a mechanism returns.

Two kinds of mechanism decide which idle robots start foraging:

- a **decentralised** mechanism gives each deciding robot a probability from
  what that robot knows: ``n`` (the other robots in Forage or Return, as it
  observes the broadcast), ``theta`` (the urgency, as it observes it),
  ``n_present`` (robots in the system) and its own attributes (its cost
  ``c_a``, and any attribute the mechanism asks for). The framework draws
  the random numbers;
- a **centralised** mechanism returns the set of idle robots to send.

Both are checked at once: a NaN or a probability outside [0, 1], or a robot
that is not idle, raises :class:`MechanismError` naming the mechanism.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from colony_abm.errors import ColonyError


class MechanismError(ColonyError, ValueError):
    """A mechanism returned something the framework cannot use."""


@dataclass(frozen=True)
class Decision:
    """What the deciding robots know at one decision, one entry per robot.

    ``robots`` are their indices; ``n`` and ``theta`` what each observes;
    ``cost`` each one's own c_a; ``attributes`` per-robot arrays a mechanism
    asked for (see :attr:`Decentralised.robot_attributes`).
    """

    robots: np.ndarray
    n: np.ndarray
    theta: np.ndarray
    n_present: int
    cost: np.ndarray
    attributes: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class ColonyView:
    """What the central authority knows at a decision epoch."""

    idle: np.ndarray        # indices of idle robots
    positions: np.ndarray   # complex positions of those robots
    cost: np.ndarray        # their costs c_a
    sources: np.ndarray     # complex positions of the sources present
    n_active: int
    n_present: int
    theta: float


@dataclass(frozen=True)
class Assignment:
    """The robots sent and, for each, the source it is sent to."""

    robots: np.ndarray
    targets: np.ndarray
    solve_seconds: float = 0.0


@runtime_checkable
class Mechanism(Protocol):
    """What every mechanism provides. A mechanism is a frozen dataclass: its fields are its parameters."""

    __dataclass_fields__: ClassVar[dict[str, Any]]
    name: ClassVar[str]
    kind: ClassVar[str]  # "decentralised" or "centralised"
    feedback: ClassVar[str]  # "negative", "positive", "none", "threshold" or "central"
    uniform: ClassVar[bool]  # one probability serves every robot that observes the same
    robot_attributes: ClassVar[tuple[str, ...]]

    def robot_values(self, robots: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Per-robot arrays named in ``robot_attributes``, drawn once per run."""
        ...

    def equilibrium(self, theta: float, n_present: int) -> float:
        """The number of foragers it aims for at ``theta`` (capped at ``n_present``)."""
        ...

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """``equilibrium`` for a whole timeseries column, equal to it value for value."""
        ...

    def notes(self) -> list[str]:
        """Facts about the parameters a user must be told (a broken assumption...)."""
        ...


class _Defaults:
    """What a mechanism says when it does not say otherwise: no per-robot arrays, no n*, no notes.

    The timeseries' ``n_star`` column comes from :meth:`equilibria`, once per run.
    """

    robot_attributes: ClassVar[tuple[str, ...]] = ()

    def robot_values(self, robots: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Per-robot arrays named in ``robot_attributes``, drawn once per run."""
        return {}

    def equilibrium(self, theta: float, n_present: int) -> float:
        return math.nan

    def equilibria(self, theta: np.ndarray, n_present: np.ndarray) -> np.ndarray:
        """``equilibrium`` row by row, on Python numbers (a subclass may vectorise it, value for value)."""
        return np.array([self.equilibrium(t, n) for t, n in zip(theta.tolist(), n_present.tolist(), strict=True)],
                        dtype=np.float64)

    def notes(self) -> list[str]:
        return []


class Decentralised(_Defaults):
    """Base of mechanisms where every robot decides for itself.

    A subclass gives ``probability(n, theta, n_present, cost)``: the chance
    that one idle robot with cost ``cost`` starts foraging. It may override
    :meth:`probabilities` with a vectorised version; the default asks
    ``probability`` robot by robot.

    ``uniform`` says that the probability depends on nothing but (n, theta,
    n_present, cost): then, when every robot observes the same and costs
    are equal, the framework asks once per step instead of once per robot.
    ``robot_attributes`` names per-robot arrays the mechanism needs; it fills
    them in :meth:`robot_values` at the start of a run.
    """

    kind: ClassVar[str] = "decentralised"
    uniform: ClassVar[bool] = True
    feedback: ClassVar[str] = "negative"

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        raise NotImplementedError

    def probabilities(self, decision: Decision) -> np.ndarray:
        """One probability per deciding robot (default: ``probability`` robot by robot)."""
        return np.array([
            self.probability(float(n), float(t), decision.n_present, float(c))
            for n, t, c in zip(decision.n, decision.theta, decision.cost, strict=True)
        ], dtype=np.float64)


class Centralised(_Defaults):
    """Base of mechanisms where one authority picks the robots to send."""

    kind: ClassVar[str] = "centralised"
    uniform: ClassVar[bool] = False
    feedback: ClassVar[str] = "central"

    def assign(self, view: ColonyView) -> Assignment:
        """The idle robots to send (robot indices, each from ``view.idle``) and their sources."""
        raise NotImplementedError

    def sends_nobody(self, theta: float, n_present: int, n_active: int, n_idle: int) -> bool:
        """True only if :meth:`assign` surely sends no one now (the model then skips the epoch's view)."""
        return False


def _describe(p: Any) -> str:
    return f"p = {p!r}"


def checked_probability(mechanism: Any, n: float, theta: float, n_present: int,
                        cost: float | None = None) -> float:
    """Ask a decentralised mechanism for one probability; reject NaN or values outside [0, 1]."""
    p = mechanism.probability(n, theta, n_present, cost)
    if not 0.0 <= p <= 1.0:  # also false for NaN
        raise MechanismError(
            f"mechanism {mechanism.name!r} returned {_describe(p)} for n = {n}, theta = {theta!r}, "
            f"n_present = {n_present}; a probability must lie in [0, 1]")
    return float(p)


def checked_probabilities(mechanism: Any, decision: Decision) -> np.ndarray:
    """Ask for one probability per deciding robot; reject a wrong shape, NaN or out-of-range value."""
    p = np.asarray(mechanism.probabilities(decision), dtype=np.float64)
    if p.shape != decision.robots.shape:
        raise MechanismError(
            f"mechanism {mechanism.name!r} returned {p.shape[0] if p.ndim else 'a scalar'} "
            f"probabilities for {decision.robots.size} deciding robots")
    bad = ~((p >= 0.0) & (p <= 1.0))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MechanismError(
            f"mechanism {mechanism.name!r} returned p = {float(p[i])!r} for robot {int(decision.robots[i])} "
            f"(n = {float(decision.n[i])}, theta = {float(decision.theta[i])!r}); "
            "a probability must lie in [0, 1]")
    return p


def checked_assignment(mechanism: Any, chosen: Any, idle: np.ndarray) -> np.ndarray:
    """Validate a centralised assignment: distinct indices of idle robots."""
    out = np.asarray(chosen, dtype=np.int64).ravel()
    if out.size == 0:
        return out  # most epochs send no one: nothing to check
    sent = out.tolist()  # Python sets: a colony's few robots cost less than np.unique and np.setdiff1d
    if len(set(sent)) != len(sent):
        raise MechanismError(f"mechanism {mechanism.name!r} sent the same robot twice: {sent}")
    wrong = set(sent).difference(idle.tolist())
    if wrong:
        raise MechanismError(
            f"mechanism {mechanism.name!r} sent robot {min(wrong)}, which is not idle")
    return np.sort(out)
