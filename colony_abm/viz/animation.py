"""A run rendered as an animation: the arena beside the energy and robots plots.

The model is stepped with :meth:`ColonyModel.step` (SimPy's clock) and the
arena is copied at evenly spaced steps; each frame is then drawn by the
functions that draw the snapshot PNGs (``draw_arena``, ``draw_energy``,
``draw_robots``), with the time and the energy written over the arena. GIF
goes through Pillow (it comes with matplotlib), MP4 through ffmpeg.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.animation import AbstractMovieWriter, FFMpegWriter, PillowWriter
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from colony_abm.config import Scenario
from colony_abm.core.model import ColonyModel
from colony_abm.core.recording import Snapshot
from colony_abm.errors import ColonyError
from colony_abm.runs.figures import combined_legend, draw_arena, time_panels

FORMATS = (".gif", ".mp4")
FIGSIZE = (12.0, 6.0)

Progress = Callable[[int], None]


class AnimationError(ColonyError, ValueError):
    """An animation that cannot be written (format, ffmpeg, frame count)."""


def check_output(out: Path) -> None:
    """Raise AnimationError unless ``out`` is a .gif, or an .mp4 with ffmpeg on PATH."""
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise AnimationError(f"--out: must end in .gif or .mp4, got {out.name!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise AnimationError("--out: writing .mp4 needs ffmpeg on PATH (write a .gif instead)")
    if out.exists() and out.is_dir():
        raise AnimationError(f"--out: {out} is a folder")


def frame_steps(n_steps: int, frames: int) -> np.ndarray:
    """``frames`` step indices evenly spread over 0 .. n_steps - 1, first and last included."""
    if frames < 2:
        raise AnimationError(f"--frames: must be >= 2, got {frames}")
    return np.unique(np.rint(np.linspace(0, n_steps - 1, min(frames, n_steps))).astype(np.int64))


def record(model: ColonyModel, steps: np.ndarray) -> list[Snapshot]:
    """Step ``model`` to its end, copying the arena at ``steps`` (and at a failure)."""
    wanted = set(steps.tolist())
    snaps = [model.snapshot()] if 0 in wanted else []
    while model.running:
        model.step()
        if model.current_step in wanted or (not model.running and model.failure_time is not None):
            snaps.append(model.snapshot())
    return snaps


def render(scenario: Scenario, out: str | Path, *, seed: int = 0, frames: int = 120, fps: float = 12.0,
           dpi: float = 80.0, progress: Progress | None = None) -> Path:
    """Simulate ``scenario`` with ``seed`` and write ``frames`` frames to ``out`` (.gif or .mp4)."""
    out = Path(out)
    check_output(out)
    if fps <= 0 or dpi <= 0:
        raise AnimationError(f"--fps and --dpi: must be > 0, got {fps} and {dpi}")
    model = ColonyModel(scenario, seed=seed)
    snaps = record(model, frame_steps(scenario.time.steps, frames))
    ts = model.recorder.frame()
    recruits = model.log.times("recruit")
    fig = Figure(figsize=FIGSIZE, dpi=dpi)
    axes = _layout(fig, len(time_panels(scenario.tasks.names)))
    writer = _writer(out, fps)
    with writer.saving(fig, str(out), dpi):
        for snap in snaps:
            draw_frame(axes, snap, ts, recruits, scenario)
            writer.grab_frame()
            if progress is not None:
                progress(1)
    return out


def _layout(fig: Figure, panels: int = 2) -> tuple[Axes, ...]:
    """The arena on the left, the ``panels`` time plots stacked on the right."""
    grid = fig.add_gridspec(panels, 2, width_ratios=(1.0, 1.15), left=0.06, right=0.98 if panels == 2 else 0.94,
                            bottom=0.09, top=0.94, wspace=0.18, hspace=0.32 if panels == 2 else 0.45)
    return (fig.add_subplot(grid[:, 0]), *(fig.add_subplot(grid[i, 1]) for i in range(panels)))


def draw_frame(axes: Sequence[Axes], snap: Snapshot, ts: pd.DataFrame, recruits: list[float],
               scenario: Scenario) -> None:
    """One frame: the arena at ``snap`` with the overlay, and the plots (``figures.time_panels``) up to its time."""
    arena, energy, *rest = axes
    draw_arena(arena, snap, scenario, title=f"{scenario.name}: t = {snap.t:.0f} s")
    so_far = ts[ts["t"] <= snap.t + 1e-9]
    arena.text(0.02, 0.98, overlay(so_far, scenario), transform=arena.transAxes, va="top", ha="left",
               fontsize=9, family="monospace", zorder=6,
               bbox={"boxstyle": "round,pad=0.35", "facecolor": "white", "alpha": 0.9,
                     "edgecolor": "#999999"})
    past = [t for t in recruits if t <= snap.t + 1e-9]
    for ax, panel in zip(axes[1:], time_panels(scenario.tasks.names), strict=True):
        for old in _twins(ax):
            old.remove()
        ax.clear()
        signal = panel(ax, so_far, past)
        ax.set_xlim(0.0, scenario.time.horizon)
        combined_legend([ax] if signal is None else [ax, signal], loc="upper right", fontsize=7)
    low = float(ts["system_energy"].min()) if len(ts) else 0.0
    energy.set_ylim(min(0.0, low), scenario.energy.capacity)
    for ax in rest:
        ax.set_ylim(0.0, scenario.robots.count + 0.5)


def _twins(ax: Axes) -> list[Axes]:
    """The axes sharing ``ax``'s x axis: its twin, a task's signal drawn by the last frame (the panels share none)."""
    return [other for other in ax.get_shared_x_axes().get_siblings(ax) if other is not ax]


def overlay(ts: pd.DataFrame, scenario: Scenario) -> str:
    """The text written over the arena: time, colony and system energy, robots (per task, for several)."""
    if not len(ts):
        return f"t = 0 s of {scenario.time.horizon:g} s"
    row = ts.iloc[-1]
    head = (f"t = {row['t']:6.0f} s of {scenario.time.horizon:g} s\n"
            f"J = {row['colony_energy']:5.1f}   system = {row['system_energy']:5.1f}\n")
    tasks = scenario.tasks.names
    if len(tasks) <= 1:
        return head + f"active {int(row['n_active'])} of {int(row['n_present'])} present, n* = {row['n_star']:.1f}"
    per_task = ", ".join(f"{task} {int(row[f'n_task_{task}'])} (n* {row[f'n_star_{task}']:.1f})" for task in tasks)
    return head + f"{int(row['n_present'])} present: {per_task}"


def _writer(out: Path, fps: float) -> AbstractMovieWriter:
    if out.suffix.lower() == ".mp4":
        # matplotlib's stubs say int; both writers take a float rate (--fps 12.5) as they are
        return FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])  # type: ignore[arg-type]
    return PillowWriter(fps=fps)  # type: ignore[arg-type]
