"""Designs: which factor values an experiment runs.

- ``grid``: every combination of the factors' levels (a full factorial). A
  factor is a list of levels, or an inclusive range ``{from = 0, to = 11}``
  (optional ``step``, default 1).
- ``lhs`` / ``sobol``: ``count`` points of a Latin hypercube or a scrambled
  Sobol sequence (``scipy.stats.qmc``) over the unit cube, one dimension per
  factor, mapped to ``{low = 20.0, high = 40.0}`` (uniform), ``{low = 1,
  high = 24, integer = true}`` (integers, both ends included) or a list of
  levels (each level an equal share of the axis). The scrambling comes from
  the experiment's root seed. Sobol points are a prefix sequence: raising
  ``count`` keeps the earlier points (and so their keys and seeds).
- ``saltelli`` / ``morris``: the sensitivity designs of
  :mod:`colony_abm.batch.sampling` (Sobol' indices, Morris elementary
  effects), mapped to factor values as ``lhs`` and ``sobol`` are; ``count``
  is the number of base points (a power of 2) or of trajectories.

Every factor's values have one kind: numbers (floats if any level is a
float), booleans, or text (strings, and tables and lists, which the summary
stores as JSON text). The ``[design]`` table, a range and a sampled factor are
sections of the validation engine (:mod:`colony_abm.fields`), checked
field by field.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import astuple, dataclass
from typing import Any

import numpy as np

from colony_abm.batch import sampling, seeds
from colony_abm.errors import ScenarioError
from colony_abm.fields import REQUIRED, Number, build_section, spec
from colony_abm.runtime import limits

KINDS = ("grid", "lhs", "sobol", *sampling.KINDS)
Point = dict[str, Any]


@dataclass(frozen=True)
class Design:
    """The ``[design]`` table: which design, and how many points a sampled one draws."""

    kind: str = spec("grid", choices=KINDS, doc="grid (every combination), lhs or sobol (count points), "
                                                "saltelli or morris (sensitivity designs)")
    count: int = spec(0, ge=1, doc="the points of a sampled design (lhs, sobol), the base points (saltelli) "
                                   "or trajectories (morris); not for a grid")
    levels: int = spec(sampling.DEFAULT_LEVELS, doc="morris: the grid's levels (even)")
    outputs: list = spec([], doc="saltelli, morris: the summary outputs analysed")


@dataclass(frozen=True)
class Range:
    """A grid factor's inclusive range of levels: ``{from = A, to = B}``, optionally ``step``."""

    start: Number = spec(REQUIRED, key="from", doc="the first level")
    stop: Number = spec(REQUIRED, key="to", doc="the last level, if the steps reach it")
    step: Number = spec(1, gt=0, doc="the distance between levels")


@dataclass(frozen=True)
class Interval:
    """A sampled factor's interval: ``{low = A, high = B}``, integers (both ends) with ``integer = true``."""

    low: Number = spec(REQUIRED, doc="the lower end")
    high: Number = spec(REQUIRED, doc="the upper end (> low)")
    integer: bool = spec(False, doc="integers from low to high, both included")


def from_table(table: Mapping[str, Any]) -> Design:
    """The ``[design]`` table, checked (a sampled design needs a count, a grid takes none)."""
    out: Design = build_section(Design, table, "design.")
    if out.kind == "grid" and "count" in table:
        raise ScenarioError("design.count: only for a sampled design (lhs, sobol, saltelli or morris), not a grid")
    if out.kind != "grid" and "count" not in table:
        raise ScenarioError(f"design.count: a {out.kind} design needs count, the number of points")
    if out.kind != "grid":
        limits.POINTS.check("design.count", out.count)
    return out


def points(which: Design, factors: Mapping[str, Any], root_seed: int,
           options: Mapping[str, Any] | None = None) -> list[Point]:
    """The design's points, in a fixed order; raise ScenarioError on a bad factor.

    ``options`` are the keys the ``[design]`` table gave beyond kind and count (``levels``).
    """
    if which.kind == "grid":
        return _grid(factors)
    if which.kind in sampling.KINDS:
        return _sensitivity(which.kind, factors, which.count, root_seed, options or {})
    return _sample(which.kind, factors, which.count, root_seed)


# ---------------------------------------------------------------- grid


def _grid(factors: Mapping[str, Any]) -> list[Point]:
    names = list(factors)
    axes = [_levels(name, factors[name]) for name in names]
    limits.check_product("factors (the grid's points)", [len(a) for a in axes], limits.POINTS)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*axes)]


def _levels(name: str, spec: Any) -> list[Any]:
    where = f"factors.{name}"
    if isinstance(spec, Mapping):
        levels = _range(where, spec)
    elif isinstance(spec, list):
        levels = list(spec)
        limits.LEVELS.check(where, len(levels))
    else:
        raise ScenarioError(f"{where}: must be a list of levels or a range {{from, to}}, got {spec!r}")
    if not levels:
        raise ScenarioError(f"{where}: has no levels, so the grid is empty")
    return _one_kind(where, levels)


def _range(where: str, table: Mapping[str, Any]) -> list[Any]:
    r: Range = build_section(Range, table, where + ".")
    start, stop, step = r.start, r.stop, r.step
    for label, value in (("from", start), ("to", stop), ("step", step)):
        limits.check_number(f"{where}.{label}", float(value))  # an integer too: its levels are counted
    n = math.floor((stop - start) / step + 1e-9) + 1
    limits.LEVELS.check(where, n)
    values = [start + i * step for i in range(max(n, 0))]
    return [int(v) for v in values] if all(isinstance(v, int) for v in (start, step)) else values


def _one_kind(where: str, levels: list[Any]) -> list[Any]:
    kinds = {_kind(v) for v in levels}
    if len(kinds) > 1 and kinds != {"string", "table or list"}:  # both are stored as text
        raise ScenarioError(f"{where}: levels must be of one kind, got {', '.join(sorted(kinds))}")
    if kinds == {"number"} and any(isinstance(v, float) for v in levels):
        levels = [float(v) for v in levels]
    return levels


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    return "table or list"


# ---------------------------------------------------------------- samples


def _sample(kind: str, factors: Mapping[str, Any], count: int, root_seed: int) -> list[Point]:
    if not factors:
        raise ScenarioError(f"factors: a {kind} design needs at least one factor")
    names = list(factors)
    maps = [_axis(name, factors[name]) for name in names]
    return _mapped(names, maps, _unit_cube(kind, len(names), count, root_seed))


def _sensitivity(kind: str, factors: Mapping[str, Any], count: int, root_seed: int,
                 options: Mapping[str, Any]) -> list[Point]:
    levels = sampling.check(kind, factors, count, options)
    names = list(factors)
    maps = [_axis(name, factors[name]) for name in names]
    spec = sampling.Spec(kind, count, tuple(names), root_seed, levels)
    limits.POINTS.check("design points (a sensitivity design's)", spec.points)
    return _mapped(names, maps, spec.unit())


def _mapped(names: list[str], maps: list, unit: np.ndarray) -> list[Point]:
    return [{name: f(u) for name, f, u in zip(names, maps, row, strict=True)} for row in unit]


def _unit_cube(kind: str, d: int, count: int, root_seed: int) -> np.ndarray:
    from scipy.stats import qmc

    rng = seeds.stream(root_seed, f"design:{kind}")
    if kind == "lhs":
        return qmc.LatinHypercube(d, rng=rng).random(count)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*balance properties.*")  # counts need not be 2^m
        return qmc.Sobol(d, scramble=True, rng=rng).random(count)


def interval(where: str, table: Mapping[str, Any]) -> Interval:
    """``{low = A, high = B}`` built and checked (see :func:`checked_interval`)."""
    return checked_interval(where, build_section(Interval, table, where + "."))


def checked_interval(where: str, out: Interval) -> Interval:
    """An interval's rules: finite numbers, high > low, integer ends if ``integer = true``."""
    for label, value in (("low", out.low), ("high", out.high)):
        limits.check_number(f"{where}.{label}", float(value))
    if not out.high > out.low:
        raise ScenarioError(f"{where}: high must be > low, got low = {out.low}, high = {out.high}")
    if out.integer and not (isinstance(out.low, int) and isinstance(out.high, int)):
        raise ScenarioError(f"{where}: an integer range needs integer low and high")
    return out


def _axis(name: str, spec: Any) -> Callable[[float], Any]:
    where = f"factors.{name}"
    if isinstance(spec, list):
        levels = _one_kind(where, list(spec))
        if not levels:
            raise ScenarioError(f"{where}: has no levels")
        return lambda u: levels[min(int(u * len(levels)), len(levels) - 1)]
    if not isinstance(spec, Mapping):
        raise ScenarioError(f"{where}: a sampled factor is {{low = A, high = B}} "
                            f"(optional integer = true) or a list, got {spec!r}")
    low, high, integer = astuple(interval(where, spec))
    if integer:
        span = high - low + 1
        return lambda u: int(low + min(int(u * span), span - 1))
    return lambda u: float(low + u * (high - low))


def column_value(value: Any) -> Any:
    """A factor value as a flat summary cell: tables and lists become JSON text."""
    import json

    return value if isinstance(value, str | int | float | bool) else json.dumps(value, sort_keys=True)


def count_runs(design: Sequence[Point], replicates: int) -> int:
    """The number of runs of a design."""
    return len(design) * replicates
