"""Scaling a colony to N robots at constant density, so that runs across N compare.

With N0 robots in the base scenario and s = N / N0:

- areas scale with s: the arena's and the nest's radii scale with sqrt(s), so
  robots per m^2 of arena and of nest are the base scenario's;
- the source annulus starts as far beyond the nest's edge as in the base
  (5 m in ``paper``) and reaches the arena's edge; sources scale with s, so
  their density over the annulus stays within 10 % of the base's (for
  ``paper``: one per 419 m^2 at N = 12, one per 457 m^2 at N = 10,000);
- counts scale with s: sources, and robots taken by each recruitment
  (rounded to the nearest integer, sources at least 1);
- energies scale with s: capacity, initial energy and trickle loss, so the
  energy per robot and theta (a fraction of capacity) are the base's;
- a remembered location is as noisy at the annulus's inner edge as in the
  base: the noise is a fraction of a source's distance from the centre
  (docs/model.md), so that fraction shrinks by base inner radius / scaled inner
  radius;
- a robot stays the same robot: body, speed, sensing horizon, cost per metre,
  and a source's energy do not change;
- a survey (``tasks.survey``, docs/tasks.md) keeps its cells: the same side, so
  their number grows with the area, i.e. with N, and a cell, the search radius
  (1.5 cells in ``paper_two_tasks``), a patrol and the release mean what they
  meant; the floor, the release and the initial coverage are fractions and
  stay. What the colony must restore is cells x decay coverage per second, so
  the decay is rescaled by the ratio of cells per robot, base over scaled,
  which keeps that demand per robot exactly the base's. The ratio is not 1
  because a cell counts when its centre is inside: the boundary's cells are a
  larger share of a small arena (``paper_two_tasks``: 32 cells for 12 robots,
  2.67 a robot; 236 for 100, 2.36; 2,280 for 1,000, 2.28), so the decay grows
  by 13 to 17 % at N >= 100 (0.0034 at 100, 0.0035 at 1,000) and a survey left
  alone reaches its floor sooner (236 s at N = 100 against the base's 267 s).

Why the annulus keeps its gap instead of scaling with sqrt(s): the nearest
sources must stay one random-walk step from the nest, as in the base. Scaled
geometrically, ``paper`` at N = 1,000 puts its sources 46 m beyond the nest's
edge, no robot delivers before the colony fails at t = 366 s, and nothing
compares across N. The memory noise is rescaled for the same reason: left at
0.35 of the distance from the centre, a robot at N = 1,000 remembers the
nearest sources 19 m off (4 m in ``paper``), and even a colony whose every
robot forages fails at t = 425 s instead of surviving. What still does not
scale: with one nest at the centre, the far part of the annulus lies farther
from the nest as N grows; that is the geometry of a central-place forager.
Nor does a mechanism's equilibrium: the negative-feedback n* does not depend
on N, so at large N it recruits a handful of robots until theta reaches
c_a - kappa, then all of them (see docs/running.md, Large swarms).
Recruitments that name robot ids can not be scaled and are refused.

A scenario name ``BASE@N`` (``paper@1000``, ``my.toml@500``) means
``scaled(load(BASE), N)``, wherever a scenario name is accepted.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from colony_abm.config.schema import Recruitment, Scenario
from colony_abm.errors import ScenarioError


def scaled(base: Scenario, n: int) -> Scenario:
    """``base`` with ``n`` robots at the base's densities (see the module's rules)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ScenarioError(f"robots.count: the scaled count must be a positive integer, got {n!r}")
    s = n / base.robots.count
    length = math.sqrt(s)
    inner = base.arena.nest_radius * length + _gap(base)
    overrides: dict[str, Any] = {
        "name": f"{base.name}@{n}",
        "robots.count": n,
        "arena.radius": base.arena.radius * length,
        "arena.nest_radius": base.arena.nest_radius * length,
        "sources.inner_radius": inner,
        "sources.count": max(1, round(base.sources.count * s)),
        "sources.memory_noise": base.sources.memory_noise * base.source_inner_radius / inner,
        "energy.capacity": base.energy.capacity * s,
        "energy.initial": base.energy.initial * s,
        "energy.trickle_loss": base.energy.trickle_loss * s,
        "human.recruitments": [_scaled_recruitment(i, r, s) for i, r in
                               enumerate(base.human.recruitments)],
    }
    out = base.replace(overrides)
    if "survey" in base.tasks.names:
        out = out.replace({"tasks.survey.decay": survey_decay(base, out)})
    return out


def survey_decay(base: Scenario, grown: Scenario) -> float:
    """The decay that gives ``grown`` the base's survey demand per robot, cells x decay / N (see the module)."""
    per_robot = base.survey_cells / base.robots.count
    return base.tasks.survey.decay * per_robot / (grown.survey_cells / grown.robots.count)


def _gap(base: Scenario) -> float:
    """How far the source annulus starts beyond the nest's edge (may be negative)."""
    return base.source_inner_radius - base.arena.nest_radius


def _scaled_recruitment(i: int, r: Recruitment, s: float) -> Recruitment:
    if r.choice == "ids":
        raise ScenarioError(f"human.recruitments[{i}].choice: recruitments by ids can not be scaled")
    return dataclasses.replace(r, count=round(r.count * s))


def split_name(text: str) -> tuple[str, int] | None:
    """``("paper", 1000)`` for ``"paper@1000"``; None when ``text`` names no scaling."""
    base, sep, count = text.rpartition("@")
    if not sep or not base:
        return None
    try:
        n = int(count)
    except ValueError:
        raise ScenarioError(f"scenario: {text!r}: the robot count after @ must be an integer") from None
    if n < 1:
        raise ScenarioError(f"scenario: {text!r}: the robot count after @ must be >= 1")
    return base, n
