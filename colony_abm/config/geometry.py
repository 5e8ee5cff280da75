"""The arena's geometry a scenario is checked against: the nest's start rings, the survey's cells.

- :func:`rings`: the published simulation puts all N robots on one circle of
  radius (nest radius - 2 r); when they do not fit on it at a pitch of 4 r
  (one body width of free space between neighbours), more concentric circles
  follow inward, 4 r apart (:mod:`colony_abm.core.world.layout` places the robots).
- :func:`cell_centres`: the survey's grid of square cells of side ``side``, a
  cell corner at the colony's centre; a cell belongs to the survey when its
  centre lies inside ``radius`` and outside the nest (:mod:`colony_abm.core.tasks.survey`).
"""

from __future__ import annotations

import math

import numpy as np


def rings(nest_radius: float, robot_radius: float) -> list[tuple[float, int]]:
    """The circles (radius, capacity) available inside the nest, outermost first."""
    pitch = 4.0 * robot_radius
    out = []
    rho = nest_radius - 2.0 * robot_radius
    while rho > 0.0:
        capacity = max(1, math.floor(2.0 * math.pi * rho / pitch)) if rho >= pitch else 1
        out.append((rho, capacity))
        rho -= pitch
    return out


def capacity(nest_radius: float, robot_radius: float) -> int:
    """How many robots can start in the nest."""
    return sum(c for _, c in rings(nest_radius, robot_radius))


def cell_centres(side: float, radius: float, nest_radius: float) -> np.ndarray:
    """The centres (complex) of the grid's cells inside the arena and outside the nest, row by row."""
    half = math.ceil(radius / side)
    offsets = (np.arange(-half, half) + 0.5) * side  # cell k spans [k side, (k + 1) side)
    grid = (offsets[None, :] + 1j * offsets[:, None]).ravel()
    keep = (np.abs(grid) < radius) & (np.abs(grid) > nest_radius)
    return grid[keep]
