"""The paper's figures, drawn from a run's tables and snapshots.

Each figure is a function that draws into a given matplotlib ``Axes`` (so a
live view or an animation can reuse it) plus :func:`write_run_figures`,
which saves them all as PNG. Colours of states are fixed here, once.
Figures are plain ``matplotlib.figure.Figure`` objects, never pyplot's: no
backend is chosen here, nothing global is touched, nothing needs closing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import networkx as nx
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle, Wedge

from colony_abm.core.world.switching import GRAPH, State, build_graph

if TYPE_CHECKING:
    from colony_abm.config import Scenario
    from colony_abm.core.recording import Snapshot
    from colony_abm.runs.simulation import RunResult

STATE_COLOURS = {
    State.IDLE: "#3b6fb6",     # blue: at home
    State.FORAGE: "#e07b39",   # orange: searching
    State.RETURN: "#c0392b",   # red: carrying a source home
    State.REMOVED: "#9e9e9e",  # grey: taken by the human
    State.SURVEY: "#8e44ad",   # purple: patrolling the survey's cells
}
TASK_COLOURS = {"forage": STATE_COLOURS[State.FORAGE], "survey": STATE_COLOURS[State.SURVEY]}
SOURCE_COLOUR = "#1e8449"
ANNULUS_COLOUR = "#d5f5e3"
RECRUIT_COLOUR = "#2e86c1"
LINK_COLOUR = "#17a589"  # teal: the communication graph


def draw_arena(ax: Axes, snap: Snapshot, scenario: Scenario, *, title: str | None = None) -> None:
    """The arena at one instant: source annulus, nest, sources, robots, sensing radii, memories.

    With a local information model, the communication graph's edges too (``snap.links``).
    """
    a, r = scenario.arena, scenario.robots
    ax.clear()
    arena = ax.add_patch(Circle((0, 0), a.radius, facecolor="#fbfbf8", edgecolor="black", lw=1.2))
    ax.add_patch(Wedge((0, 0), a.radius, 0, 360, width=a.radius - scenario.source_inner_radius,
                       facecolor=ANNULUS_COLOUR, edgecolor="none", label="source annulus"))
    ax.add_patch(Circle((0, 0), a.nest_radius, facecolor="white", edgecolor="black", lw=1.0,
                        ls="--", label="colony (nest)"))
    if snap.cells is not None and snap.coverage is not None:
        _draw_cells(ax, snap.cells, snap.coverage, scenario.tasks.survey.cell).set_clip_path(arena)
    sources = snap.sources[np.isfinite(snap.sources)]
    ax.scatter(sources.real, sources.imag, marker="D", s=40, color=SOURCE_COLOUR, zorder=3,
               label="energy source")
    present = snap.state != State.REMOVED
    xy = snap.xy[present]
    states = snap.state[present]
    memory = snap.memory[present]
    has_memory = snap.has_memory[present]
    if has_memory.any():
        segs = np.stack([xy[has_memory], np.c_[memory.real, memory.imag][has_memory]], axis=1)
        ax.add_collection(LineCollection(list(segs), colors="#555555", lw=0.8, zorder=2,
                                         label="to remembered point"))
    if snap.links is not None and len(snap.links):
        ends = snap.xy[snap.links]  # (E, 2 ends, 2 coordinates)
        ax.add_collection(LineCollection(list(ends), colors=LINK_COLOUR, lw=1.0, alpha=0.9, zorder=1,
                                         label=f"communication ({len(snap.links)} links)"))
    sensing = [Circle(tuple(p), r.sensing_horizon) for p in xy]
    ax.add_collection(PatchCollection(sensing, facecolor="none", edgecolor="#777777", lw=0.5,
                                      linestyle=(0, (3, 3)), zorder=2))
    bodies = [Circle(tuple(p), max(r.radius, 0.012 * a.radius)) for p in xy]
    ax.add_collection(PatchCollection(bodies, facecolor=[STATE_COLOURS[State(s)] for s in states],
                                      edgecolor="black", lw=0.4, zorder=4))
    shown = (State.IDLE, State.FORAGE, State.RETURN) + ((State.SURVEY,) if "survey" in scenario.tasks.names else ())
    for state in shown:
        count = int(np.count_nonzero(states == state))
        ax.scatter([], [], color=STATE_COLOURS[state], s=30, label=f"{state.label} ({count})")
    pad = 1.04 * a.radius
    ax.set_xlim(-pad, pad)
    ax.set_ylim(-pad, pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"t = {snap.t:.0f} s")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)


def _draw_cells(ax: Axes, centres: np.ndarray, coverage: np.ndarray, side: float) -> PatchCollection:
    """The survey's cells, the less covered the darker (purple); return their collection."""
    squares = [Rectangle((c.real - side / 2, c.imag - side / 2), side, side) for c in centres.tolist()]
    shade = [(*to_rgb(STATE_COLOURS[State.SURVEY]), 0.45 * (1.0 - float(v))) for v in coverage]
    cells = PatchCollection(squares, facecolor=shade, edgecolor="#d7bde2", lw=0.4, zorder=1)
    ax.add_collection(cells)
    ax.fill([], [], color=STATE_COLOURS[State.SURVEY], alpha=0.3,
            label=f"survey cells, darker less covered (mean {float(coverage.mean()):.2f})")
    return cells


def _mark_recruitments(ax: Axes, times: list[float]) -> None:
    for i, t in enumerate(times):
        ax.axvline(t, color=RECRUIT_COLOUR, lw=1.5, label="recruitment" if i == 0 else None)


def draw_energy(ax: Axes, ts: pd.DataFrame, recruit_times: list[float]) -> None:
    """Colony energy J(t) and system energy J - deficits, recruitments marked."""
    ax.plot(ts["t"], ts["colony_energy"], color="#c0392b", lw=1.4, label="colony energy J")
    ax.plot(ts["t"], ts["system_energy"], color="black", ls="--", lw=1.2,
            label="system energy J - Σ deficits")
    _mark_recruitments(ax, recruit_times)
    ax.axhline(0, color="#999999", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy (units)")
    ax.set_title("Colony and system energy")
    ax.legend(loc="best", fontsize=8)


def draw_robots(ax: Axes, ts: pd.DataFrame, recruit_times: list[float]) -> None:
    """Robots active against the equilibrium n*(theta) (capped at those present)."""
    ax.fill_between(ts["t"], 0, ts["n_star"], color="#aed6f1", alpha=0.8, step="post",
                    label="Nash equilibrium n*(θ)")
    ax.step(ts["t"], ts["n_active"], where="post", color="black", lw=1.0,
            label="active (Forage + Return)")
    ax.step(ts["t"], ts["n_present"], where="post", color="#7f8c8d", ls=":", lw=1.4,
            label="robots present")
    _mark_recruitments(ax, recruit_times)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("robots")
    ax.set_title("Robots foraging: actual, expected and present")
    ax.legend(loc="best", fontsize=8)


def draw_task(ax: Axes, ts: pd.DataFrame, task: str, recruit_times: list[float]) -> Axes:
    """One task of a colony of several: its robots against its equilibrium n*_k, and its signal theta_k.

    Returns the twin axes of the signal.
    """
    colour = TASK_COLOURS.get(task, "black")
    ax.fill_between(ts["t"], 0, ts[f"n_star_{task}"], color=colour, alpha=0.25, step="post",
                    label=f"equilibrium n*_{task}")
    ax.step(ts["t"], ts[f"n_task_{task}"], where="post", color=colour, lw=1.1, label=f"robots on {task}")
    _mark_recruitments(ax, recruit_times)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("robots")
    signal = ax.twinx()
    signal.plot(ts["t"], ts[f"theta_{task}"], color="black", lw=0.9, ls="--", label=f"θ_{task}")
    signal.set_ylabel(f"θ_{task}")
    ax.set_title(f"Task {task}: robots against the equilibrium, and its signal")
    combined_legend((ax, signal), loc="upper left", fontsize=8)
    return signal


def combined_legend(axes: Sequence[Axes], *, loc: Literal["upper left", "upper right"], fontsize: float) -> None:
    """One legend on ``axes[0]`` for the lines of all of ``axes`` (a plot and its twin)."""
    handles: list = []
    labels: list[str] = []
    for ax in axes:
        more, extra = ax.get_legend_handles_labels()
        handles += more
        labels += extra
    axes[0].legend(handles, labels, loc=loc, fontsize=fontsize)


TimePanel = Callable[[Axes, pd.DataFrame, list[float]], Axes | None]


def time_panels(tasks: Sequence[str]) -> list[TimePanel]:
    """A view's plots over time: energy, then the robots (one task) or each task (several; each returns its twin).

    A colony of one task gets today's pair (``draw_energy``, ``draw_robots``);
    one of several gets ``draw_energy`` and ``draw_task`` for every task, in order.
    """
    if len(tasks) <= 1:
        return [draw_energy, draw_robots]
    return [draw_energy, *(_task_panel(task) for task in tasks)]


def _task_panel(task: str) -> TimePanel:
    def panel(ax: Axes, ts: pd.DataFrame, recruit_times: list[float]) -> Axes:
        return draw_task(ax, ts, task, recruit_times)
    return panel


_DIAGRAM_POS = {State.IDLE: (-1.5, -0.1), State.FORAGE: (1.5, 0.6), State.RETURN: (1.5, -1.3),
                State.REMOVED: (-1.5, -1.9), State.SURVEY: (-1.5, 1.9)}
_NODE_RADIUS = 0.38


def draw_switching(ax: Axes, graph: nx.DiGraph = GRAPH) -> None:
    """The switching system: one node per state, one labelled arrow per edge of ``graph``."""
    pos = {n: np.array(p) for n, p in _DIAGRAM_POS.items()}
    for node in graph.nodes:
        ax.add_patch(Circle((float(pos[node][0]), float(pos[node][1])), _NODE_RADIUS, facecolor=STATE_COLOURS[node],
                            edgecolor="black", lw=1.2, zorder=3))
        ax.text(float(pos[node][0]), float(pos[node][1]), node.label, ha="center", va="center", color="white",
                fontweight="bold", zorder=4)
    for u, v, data in graph.edges(data=True):
        human = v == State.REMOVED
        if human and u != State.IDLE:
            continue  # one arrow stands for "from any state"
        a, b = pos[u], pos[v]
        unit = (b - a) / np.linalg.norm(b - a)
        normal = np.array([-unit[1], unit[0]])
        shift = 0.12 * normal if graph.has_edge(v, u) else 0.0 * normal
        start, end = a + _NODE_RADIUS * unit + shift, b - _NODE_RADIUS * unit + shift
        ax.annotate("", xy=end, xytext=start, zorder=2, arrowprops={
            "arrowstyle": "-|>", "lw": 0.9 if human else 1.6, "ls": "--" if human else "-",
            "color": "#777777" if human else "black", "mutation_scale": 16,
            "shrinkA": 0, "shrinkB": 0})
        label = "from any state:\nrecruited by the human" if human else data["guard"]
        side = 0.1 if graph.has_edge(v, u) else 0.14
        align = "left" if normal[0] > 0.5 else "right" if normal[0] < -0.5 else "center"
        mid = (start + end) / 2 + side * normal
        ax.text(float(mid[0]), float(mid[1]), label, ha=align, va="center",
                fontsize=7, zorder=5,
                bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none"})
    ax.set_title("Switching system with hysteresis (no Forage → Idle edge)")
    ax.set_xlim(-2.6, 2.6)
    ax.set_ylim(-2.5, 2.5 if State.SURVEY in graph else 1.2)
    ax.set_aspect("equal")
    ax.axis("off")


def write_run_figures(result: RunResult, folder: Path) -> list[Path]:
    """Save every figure of a run as PNG in ``folder``; return the paths."""
    scenario = result.scenario
    recruit_times = sorted(
        result.events.loc[result.events["kind"] == "recruit", "t"].unique().tolist())
    paths = []
    for snap in result.snapshots:
        fig, ax = _figure((6.4, 6.4))
        draw_arena(ax, snap, scenario)
        paths.append(save(fig, folder / f"snapshot_t{snap.requested:g}.png"))
    if len(result.timeseries):
        for name, draw in (("energy", draw_energy), ("robots", draw_robots)):
            fig, ax = _figure((7.5, 3.8))
            draw(ax, result.timeseries, recruit_times)
            paths.append(save(fig, folder / f"{name}.png"))
        tasks = scenario.tasks.names if len(scenario.tasks.names) > 1 else []
        for task in tasks:
            fig, ax = _figure((7.5, 3.8))
            draw_task(ax, result.timeseries, task, recruit_times)
            paths.append(save(fig, folder / f"task_{task}.png"))
    graph = build_graph(tuple(scenario.tasks.names))
    fig, ax = _figure((7, 5.8 if State.SURVEY in graph else 4.6))
    draw_switching(ax, graph)
    paths.append(save(fig, folder / "switching_system.png"))
    return paths


def _figure(size: tuple[float, float]) -> tuple[Figure, Axes]:
    fig = Figure(figsize=size)
    return fig, fig.subplots()


def save(fig: Figure, path: Path) -> Path:
    """Save ``fig`` as PNG at ``path`` (no pyplot state: safe in any thread)."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
