"""The survey task: an area to keep surveyed, its coverage decaying and restored by patrolling robots.

The arena is divided into square cells of side ``cell`` on a grid with a cell
corner at the colony's centre; a cell belongs to the survey when its centre
lies inside the arena (minus a robot's radius) and outside the nest. Each cell
has a coverage in [0, 1]. At the start of every step (:func:`start_of_step`):

1. every cell loses ``decay * dt`` of coverage (not below 0);
2. every cell holding a surveyor's centre is restored to 1;
3. the task's signal is theta = 1 - mean coverage; the colony fails when the
   mean coverage is below ``floor`` (then nothing more happens in the step);
4. each surveyor in its target cell has *patrolled* one cell more; once it has
   patrolled ``patrol`` cells and every cell within ``search_radius`` of it has
   coverage >= ``release``, it is marked to stop (Survey -> Idle, made by
   Python: :mod:`colony_abm.core.tasks.allocation`); otherwise it heads for the
   least-covered cell whose centre is within ``search_radius`` of it, its
   own left out (ties to the nearest, then to the lowest index; with none
   that near, the nearest other cell).

The whole state lives in one float64 array (:class:`SurveyField`'s ``buf``,
laid out by the index names below) so that the compiled kernel
(:mod:`colony_abm.core.clock.advance`) takes it as the mode's parameters; Python and
the kernel run the same compiled functions, so a run is the same however its
steps are taken.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm.config.geometry import cell_centres
from colony_abm.core.world.switching import State

SURVEY = int(State.SURVEY)

# the header of the state array: sizes, settings, the offsets of its blocks, the step's outcome
(CELLS, ROBOTS, HALF, SIDE, DECAY, FLOOR, SEARCH, PATROL, RELEASE, MEAN, RULE, COVERAGE, CX, CY, LOOKUP,
 TARGET, PATROLLED, STOP, CHOSEN, TRACE, HEADER) = range(21)
# what start_of_step found: nothing for Python, surveyors to stop, the survey failed
QUIET, STOPS, FAILED = 0, 1, 2


class SurveyField:
    """The survey's state: the cells' coverage, the surveyors' targets and patrols, in one array ``buf``.

    ``rule`` is the compiled decision rule's parameters (appended, for the
    kernel); ``steps`` the length of the theta trace (theta at each step's start).
    """

    def __init__(self, side: float, radius: float, nest_radius: float, decay: float, initial: float,
                 floor: float, search_radius: float, patrol: int = 1, release: float = 1.0, robots: int = 0,
                 steps: int = 1, rule: np.ndarray | None = None) -> None:
        centres = cell_centres(side, radius, nest_radius)
        half = math.ceil(radius / side)
        rule = np.zeros(0) if rule is None else rule
        sizes = [(RULE, rule.size), (COVERAGE, centres.size), (CX, centres.size), (CY, centres.size),
                 (LOOKUP, 4 * half * half), (TARGET, robots), (PATROLLED, robots), (STOP, robots),
                 (CHOSEN, robots), (TRACE, steps)]
        buf = np.zeros(HEADER + sum(size for _, size in sizes))
        at = HEADER
        for name, size in sizes:
            buf[name] = at
            at += size
        buf[[CELLS, ROBOTS, HALF, SIDE, DECAY, FLOOR, SEARCH, PATROL, RELEASE]] = [
            centres.size, robots, half, side, decay, floor, search_radius, patrol, release]
        self.buf = buf
        self.centres = centres
        self.coverage = self._block(COVERAGE, centres.size)
        self.coverage[:] = initial
        self._block(CX, centres.size)[:] = centres.real
        self._block(CY, centres.size)[:] = centres.imag
        self._block(RULE, rule.size)[:] = rule
        lookup = self._block(LOOKUP, 4 * half * half)
        lookup[:] = -1.0
        for j, c in enumerate(centres.tolist()):
            ix, iy = math.floor(c.real / side) + half, math.floor(c.imag / side) + half
            lookup[iy * 2 * half + ix] = j
        self.target, self.patrolled = self._block(TARGET, robots), self._block(PATROLLED, robots)
        self.stop, self.chosen = self._block(STOP, robots), self._block(CHOSEN, robots)
        self.trace = self._block(TRACE, steps)
        self.target[:] = -1.0
        buf[MEAN] = _mean(buf)
        self.trace[:] = math.nan
        self.trace[0] = 1.0 - buf[MEAN]

    def _block(self, name: int, size: int) -> np.ndarray:
        at = int(self.buf[name])
        return self.buf[at:at + size]

    @property
    def mean(self) -> float:
        """The mean coverage of the cells (as of the last step's start)."""
        return float(self.buf[MEAN])

    @property
    def theta(self) -> float:
        """The task's urgency: 1 - mean coverage."""
        return 1.0 - self.mean

    @property
    def failed(self) -> bool:
        """Whether the mean coverage is below the floor."""
        return self.mean < self.buf[FLOOR]

    def cell_of(self, z: complex) -> int:
        """The cell holding point ``z``, or -1 (outside every cell of the survey)."""
        return cell_at(self.buf, z)

    def target_of(self, z: complex, leave_out: int = -1) -> int:
        """The cell a surveyor at ``z`` heads for (``leave_out``: its own)."""
        return target_cell(self.buf, z, leave_out)

    def nearby_minimum(self, z: complex) -> float:
        """The least coverage among the cells within the search radius of ``z`` (1 when none is)."""
        return nearby_minimum(self.buf, z)

    def update(self, dt: float, positions: np.ndarray) -> None:
        """Steps 1 and 2 alone: decay, then restore the cells holding ``positions``."""
        decay_and_restore(self.buf, dt, positions, np.full(positions.size, SURVEY, dtype=np.int8))


@njit(cache=True)
def _mean(buf: np.ndarray) -> float:
    """The mean coverage, summed cell by cell."""
    at, cells = int(buf[COVERAGE]), int(buf[CELLS])
    total = 0.0
    for j in range(cells):
        total += buf[at + j]
    return total / cells


@njit(cache=True)
def cell_at(buf: np.ndarray, z: complex) -> int:
    """The survey's cell holding ``z``, or -1."""
    half, side = int(buf[HALF]), buf[SIDE]
    ix, iy = math.floor(z.real / side) + half, math.floor(z.imag / side) + half
    if ix < 0 or iy < 0 or ix >= 2 * half or iy >= 2 * half:
        return -1
    return int(buf[int(buf[LOOKUP]) + iy * 2 * half + ix])


@njit(cache=True)
def _distance(buf: np.ndarray, j: int, z: complex) -> float:
    return math.hypot(buf[int(buf[CX]) + j] - z.real, buf[int(buf[CY]) + j] - z.imag)


@njit(cache=True)
def _window(buf: np.ndarray, z: complex) -> tuple[int, int, int, int]:
    """The grid's columns and rows (first, last) that can hold a cell centre within the search radius of ``z``.

    Centres lie half a cell inside their square, so rounding at the window's
    edges can not leave one out. The lookup is row by row, as the cells are
    numbered: a window visited row by row meets its cells in ascending index.
    """
    half, side, search = int(buf[HALF]), buf[SIDE], buf[SEARCH]
    x0 = max(0, math.floor((z.real - search) / side) + half)
    x1 = min(2 * half - 1, math.floor((z.real + search) / side) + half)
    y0 = max(0, math.floor((z.imag - search) / side) + half)
    y1 = min(2 * half - 1, math.floor((z.imag + search) / side) + half)
    return x0, x1, y0, y1


@njit(cache=True)
def target_cell(buf: np.ndarray, z: complex, leave_out: int) -> int:
    """The least-covered cell within the search radius of ``z`` (not ``leave_out``); see the module docstring.

    Only the cells of the radius's window are visited (in ascending index, so
    ties go as in a scan of every cell); every cell is scanned only when none
    is that near, for the nearest.
    """
    cov, search, lookup, width = int(buf[COVERAGE]), buf[SEARCH], int(buf[LOOKUP]), 2 * int(buf[HALF])
    best, best_cov, best_d = -1, math.inf, math.inf
    x0, x1, y0, y1 = _window(buf, z)
    for iy in range(y0, y1 + 1):
        for ix in range(x0, x1 + 1):
            j = int(buf[lookup + iy * width + ix])
            if j < 0 or j == leave_out:
                continue
            d = _distance(buf, j, z)
            if d <= search and (buf[cov + j] < best_cov or (buf[cov + j] == best_cov and d < best_d)):
                best, best_cov, best_d = j, buf[cov + j], d
    if best >= 0:
        return best
    nearest, nearest_d = -1, math.inf
    for j in range(int(buf[CELLS])):
        d = _distance(buf, j, z) if j != leave_out else math.inf
        if d < nearest_d:
            nearest, nearest_d = j, d
    return nearest if nearest >= 0 else leave_out


@njit(cache=True)
def nearby_minimum(buf: np.ndarray, z: complex) -> float:
    """The least coverage within the search radius of ``z`` (1 when no cell is that near); the window's cells only."""
    cov, search, lookup, width = int(buf[COVERAGE]), buf[SEARCH], int(buf[LOOKUP]), 2 * int(buf[HALF])
    low = 1.0
    x0, x1, y0, y1 = _window(buf, z)
    for iy in range(y0, y1 + 1):
        for ix in range(x0, x1 + 1):
            j = int(buf[lookup + iy * width + ix])
            if j >= 0 and _distance(buf, j, z) <= search:
                low = min(low, buf[cov + j])
    return low


@njit(cache=True)
def decay_and_restore(buf: np.ndarray, dt: float, z: np.ndarray, state: np.ndarray) -> None:
    """Steps 1 and 2: every cell decays, the cells holding a surveyor are restored; the mean follows."""
    cov = int(buf[COVERAGE])
    loss = buf[DECAY] * dt
    for j in range(int(buf[CELLS])):
        buf[cov + j] = max(buf[cov + j] - loss, 0.0)
    for i in range(z.size):
        if state[i] == SURVEY:
            cell = cell_at(buf, z[i])
            if cell >= 0:
                buf[cov + cell] = 1.0
    buf[MEAN] = _mean(buf)


@njit(cache=True)
def head_for(buf: np.ndarray, i: int, cell: int, memory: np.ndarray, has_memory: np.ndarray) -> None:
    """Surveyor i's target becomes ``cell``: its memory holds the cell's centre."""
    buf[int(buf[TARGET]) + i] = cell
    memory[i] = complex(buf[int(buf[CX]) + cell], buf[int(buf[CY]) + cell])
    has_memory[i] = True


@njit(cache=True)
def start_of_step(buf: np.ndarray, s: int, dt: float, z: np.ndarray, state: np.ndarray, memory: np.ndarray,
                  has_memory: np.ndarray) -> int:
    """Steps 1 to 4 of the module docstring at step ``s``; return QUIET, STOPS or FAILED."""
    decay_and_restore(buf, dt, z, state)
    buf[int(buf[TRACE]) + s] = 1.0 - buf[MEAN]
    if buf[MEAN] < buf[FLOOR]:
        return FAILED
    target, patrolled, stop = int(buf[TARGET]), int(buf[PATROLLED]), int(buf[STOP])
    found = QUIET
    for i in range(z.size):
        if state[i] != SURVEY:
            continue
        cell = cell_at(buf, z[i])
        if cell < 0 or cell != int(buf[target + i]):
            continue
        buf[patrolled + i] += 1.0
        if buf[patrolled + i] >= buf[PATROL] and nearby_minimum(buf, z[i]) >= buf[RELEASE]:
            buf[stop + i] = 1.0
            found = STOPS
        else:
            head_for(buf, i, target_cell(buf, z[i], cell), memory, has_memory)
    return found
