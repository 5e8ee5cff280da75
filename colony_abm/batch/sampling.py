"""Sensitivity designs: Saltelli's and Morris's samples of the unit cube (SALib).

- ``saltelli``: ``count`` = N base points (a power of 2: the balance of the
  Sobol' sequence the Saltelli scheme is built on) become N (D + 2) points,
  the matrices A, the D cross-samples AB_i, and B, interleaved per base point
  as SALib orders them. First-order and total indices only (no second order).
- ``morris``: ``count`` = r trajectories of D + 1 points each on a grid of
  ``levels`` (even, default 4) levels per factor, a one-at-a-time step of
  levels / (2 (levels - 1)) of the range between consecutive points.

The unit sample is a pure function of (kind, count, levels, D, root seed):
the analysis regenerates it from the store's manifest (:meth:`Spec.to_dict`)
instead of reading the factor values back, which an integer or a list factor
would have rounded. Sampling uses SALib with a seed drawn from the
experiment's root seed (purpose ``design:KIND``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from colony_abm.batch import seeds
from colony_abm.errors import ScenarioError
from colony_abm.stats.sensitivity import problem

KINDS = ("saltelli", "morris")
DEFAULT_LEVELS = 4


@dataclass(frozen=True)
class Spec:
    """What regenerates a sensitivity design's unit sample, and which outputs it is analysed for."""

    kind: str
    count: int
    factors: tuple[str, ...]
    seed: int
    levels: int = DEFAULT_LEVELS
    outputs: tuple[str, ...] = ()

    @property
    def points(self) -> int:
        """Design points: N (D + 2) for Saltelli, r (D + 1) for Morris."""
        d = len(self.factors)
        return self.count * (d + 2 if self.kind == "saltelli" else d + 1)

    def unit(self) -> np.ndarray:
        """The unit-cube sample, one row per design point, in design order."""
        return unit_sample(self.kind, len(self.factors), self.count, self.seed, self.levels)

    def to_dict(self) -> dict[str, Any]:
        """The spec as JSON-ready values (for the store's manifest)."""
        data = asdict(self)
        data["factors"], data["outputs"] = list(self.factors), list(self.outputs)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Spec:
        """The spec a manifest recorded."""
        return cls(str(data["kind"]), int(data["count"]), tuple(data["factors"]), int(data["seed"]),
                   int(data.get("levels", DEFAULT_LEVELS)), tuple(data.get("outputs", ())))


def unit_sample(kind: str, d: int, count: int, root_seed: int, levels: int = DEFAULT_LEVELS) -> np.ndarray:
    """The ``kind`` sample of the unit cube in ``d`` dimensions (see the module's rules)."""
    seed = int(seeds.stream(root_seed, f"design:{kind}").integers(2**32))
    if kind == "saltelli":
        from SALib.sample import sobol

        return sobol.sample(problem(d), count, calc_second_order=False, scramble=True, seed=seed)
    from SALib.sample import morris

    return morris.sample(problem(d), count, num_levels=levels, seed=seed)


def check(kind: str, factors: Mapping[str, Any], count: int, options: Mapping[str, Any]) -> int:
    """Refuse a design the estimators cannot use; return the Morris levels."""
    if len(factors) < 2:
        raise ScenarioError(f"factors: a {kind} design needs at least two factors, got {len(factors)}")
    if kind == "saltelli":
        if count < 2 or count & (count - 1):
            raise ScenarioError(f"design.count: a saltelli design needs a power of 2 (at least 2) base "
                                f"points, for the Sobol' sequence's balance, got {count}")
        if "levels" in options:
            raise ScenarioError("design.levels: only for a morris design")
        return DEFAULT_LEVELS
    if count < 2:
        raise ScenarioError(f"design.count: a morris design needs at least 2 trajectories, got {count}")
    for name, spec in factors.items():
        if not isinstance(spec, Mapping):
            raise ScenarioError(f"factors.{name}: a morris design needs a range {{low, high}} (an elementary "
                                f"effect needs ordered values), got {spec!r}")
    levels = options.get("levels", DEFAULT_LEVELS)
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 2 or levels % 2:
        raise ScenarioError(f"design.levels: must be an even integer >= 2 (the Morris grid), got {levels!r}")
    return levels


def outputs(value: Any, known: Sequence[str]) -> tuple[str, ...]:
    """The outputs a design is analysed for: a list of known output names."""
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ScenarioError(f"design.outputs: must be a non-empty list of output names, got {value!r}")
    for name in value:
        if name not in known:
            raise ScenarioError(f"design.outputs: unknown output {name!r} (known: {', '.join(known)})")
    return tuple(value)
