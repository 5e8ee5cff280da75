"""Energy sources: where they lie, and how a picked-up source is replaced.

Source i lies in the i-th of ``count`` equal angular slices, at a polar
angle uniform in its slice and a radius ``sqrt(U) * (R - r_in) + r_in``
(uniform over the area of the annulus r_in..R). A picked-up source is
replaced at once at the same place (the paper), or at a new place in its
slice, or after a delay. A source that is away sits at complex infinity,
so it is never the nearest to any robot.
"""

from __future__ import annotations

import numpy as np

AWAY = complex(np.inf, np.inf)


class SourceField:
    """The positions of the energy sources (complex, one per slice)."""

    def __init__(self, count: int, inner: float, outer: float, rng: np.random.Generator) -> None:
        self.count = count
        self.inner = inner
        self.outer = outer
        self.z = self._draw(np.arange(count), rng)
        self.home = self.z.copy()

    def _draw(self, slices: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        width = 2.0 * np.pi / self.count
        angle = (slices + rng.random(slices.size)) * width
        radius = np.sqrt(rng.random(slices.size)) * (self.outer - self.inner) + self.inner
        return radius * np.exp(1j * angle)

    def take(self, j: int) -> None:
        """Source j is picked up and is away until :meth:`restore`."""
        self.z[j] = AWAY

    def restore(self, j: int, rng: np.random.Generator | None = None) -> None:
        """Source j reappears: at its old place, or at a new one in its slice if ``rng`` is given."""
        if rng is not None:
            self.home[j] = self._draw(np.array([j]), rng)[0]
        self.z[j] = self.home[j]
