"""The survey task: an area to keep surveyed, its coverage decaying and restored by patrolling robots.

The arena is divided into square cells of side ``cell`` on a grid centred on
the colony; a cell belongs to the survey when its centre lies inside the
arena (minus a robot's radius) and outside the nest. Each cell has a coverage
in [0, 1]. Every step, in this order:

1. every cell loses ``decay * dt`` of coverage (not below 0);
2. every cell holding a surveyor's centre is restored to 1.

The task's signal is theta = 1 - mean coverage; the colony fails the moment
the mean coverage is below ``floor``. A surveyor heads for the least-covered
cell whose centre is within ``search_radius`` of it (its own cell left out;
ties to the nearest, then the lowest index); when it is in that cell, the cell
is restored and it has *patrolled* one cell more.
"""

from __future__ import annotations

import math

import numpy as np


def cell_centres(side: float, radius: float, nest_radius: float) -> np.ndarray:
    """The centres (complex) of the grid's cells inside the arena and outside the nest, row by row."""
    half = math.ceil(radius / side)
    offsets = (np.arange(-half, half) + 0.5) * side  # cell k spans [k side, (k + 1) side): a corner at the origin
    grid = (offsets[None, :] + 1j * offsets[:, None]).ravel()
    keep = (np.abs(grid) < radius) & (np.abs(grid) > nest_radius)
    return grid[keep]


class SurveyField:
    """The cells' coverage, and which cell a point lies in."""

    def __init__(self, side: float, radius: float, nest_radius: float, decay: float, initial: float,
                 floor: float, search_radius: float) -> None:
        self.side = side
        self.centres = cell_centres(side, radius, nest_radius)
        self.coverage = np.full(self.centres.size, initial, dtype=np.float64)
        self.decay = decay
        self.floor = floor
        self.search_radius = search_radius
        self._index = {self._key(c): j for j, c in enumerate(self.centres)}

    def _key(self, z: complex) -> tuple[int, int]:
        return math.floor(z.real / self.side), math.floor(z.imag / self.side)

    def cell_of(self, z: complex) -> int:
        """The cell holding point ``z``, or -1 (the nest, outside the arena, or a cell left out)."""
        return self._index.get(self._key(z), -1)

    def update(self, dt: float, positions: np.ndarray) -> np.ndarray:
        """One step: decay, then restore the cells holding ``positions``; return those cells' indices (-1: none)."""
        np.maximum(self.coverage - self.decay * dt, 0.0, out=self.coverage)
        cells = np.array([self.cell_of(z) for z in positions.tolist()], dtype=np.int64)
        self.coverage[cells[cells >= 0]] = 1.0
        return cells

    @property
    def mean(self) -> float:
        """The mean coverage of the cells."""
        return float(self.coverage.mean())

    @property
    def theta(self) -> float:
        """The task's urgency: 1 - mean coverage."""
        return 1.0 - self.mean

    @property
    def failed(self) -> bool:
        """Whether the mean coverage is below the floor."""
        return self.mean < self.floor

    def target(self, z: complex, leave_out: int = -1) -> int:
        """The least-covered cell whose centre is within the search radius of ``z`` (not ``leave_out``).

        Ties go to the nearest, then to the lowest index; with no cell that near, the nearest cell.
        """
        distance = np.abs(self.centres - z)
        near = distance <= self.search_radius
        if leave_out >= 0:
            near[leave_out] = False
        if not near.any():
            distance = distance.copy()
            if leave_out >= 0 and distance.size > 1:
                distance[leave_out] = np.inf
            return int(np.argmin(distance))
        candidates = np.flatnonzero(near)
        order = np.lexsort((candidates, distance[candidates], self.coverage[candidates]))
        return int(candidates[order[0]])

    def nearby_minimum(self, z: complex) -> float:
        """The least coverage among the cells within the search radius of ``z`` (1 when none is)."""
        near = np.abs(self.centres - z) <= self.search_radius
        return float(self.coverage[near].min()) if near.any() else 1.0
