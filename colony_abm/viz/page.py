"""The live page: Mesa's SolaraViz around the paper's pictures of the colony.

SolaraViz supplies play / pause / step / reset and the seed's input
(:mod:`colony_abm.viz.controls`); this module adds what it draws, each
with the function that draws the snapshot PNGs (:mod:`colony_abm.runs.figures`),
laid out side by side by the page itself (SolaraViz's own layout adds a
"Page 0" tab), a card with the colony's state now, a card that recruits
robots now, and a card with robots N, the mechanism and only the chosen
mechanism's parameters, each slider showing its value. The time shown is
SimPy's clock; Mesa's "Step:" in its Information card is its count of
``step()`` calls (a Step press makes "render interval" of them).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd
import solara
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from mesa.visualization import SolaraViz
from mesa.visualization.utils import force_update, update_counter

from colony_abm.config import RECRUIT_CHOICES, Scenario
from colony_abm.runs.figures import combined_legend, draw_arena, time_panels
from colony_abm.viz import pacing
from colony_abm.viz.controls import (
    Choices,
    ViewedColony,
    initial_kwargs,
    model_params,
    slider_range,
)

PLAY_INTERVAL_MS = 50  # a pause between steps while playing, so that a slow browser keeps up
RENDER_INTERVAL = 2  # steps per picture while playing (Mesa's slider changes it)
PLOT_EVERY = 10  # the time plots are redrawn every this many steps (1800 s over ~450 px: < 3 px)
ARENA_SIZE = (6.2, 6.2)
PLOTS_SIZE = (7.0, 6.2)
DPI = 80
FAILURE_COLOUR = "#8e44ad"


def arena_figure(model: ViewedColony) -> Figure:
    """The arena now, drawn by :func:`colony_abm.runs.figures.draw_arena`."""
    snap, _, _ = model.view()
    fig = Figure(figsize=ARENA_SIZE, dpi=DPI)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.08, top=0.95)
    draw_arena(fig.subplots(), snap, model.scenario, title=f"t = {snap.t:.1f} s")
    return fig


@dataclass(frozen=True)
class Marks:
    """What a replay knows before it is played: the stored run's recruitments and failure."""

    recruitments: tuple[float, ...] = ()
    failure_time: float | None = None
    failure_kind: str | None = None

    def draw(self, ax: Axes) -> None:
        """The failure instant as a dash-dotted line, labelled with its time and attributed cause."""
        if self.failure_time is not None:
            cause = f" ({self.failure_kind})" if self.failure_kind else ""
            ax.axvline(self.failure_time, color=FAILURE_COLOUR, lw=1.8, ls="-.",
                       label=f"failure at {self.failure_time:.2f} s{cause}")


def plots_figure(model: ViewedColony, marks: Marks | None = None) -> Figure:
    """Energy and robots over time so far (``figures.time_panels``: each task's robots and signal, for several).

    With ``marks`` (a replay) the stored recruitments and failure are drawn from
    the start, and the time axis spans the whole stored run.
    """
    _, ts, recruits = model.view()
    s = model.scenario
    panels = time_panels(s.tasks.names)
    fig = Figure(figsize=(PLOTS_SIZE[0], PLOTS_SIZE[1] * len(panels) / 2), dpi=DPI)
    fig.subplots_adjust(left=0.1, right=0.98 if len(panels) == 2 else 0.9, bottom=0.08, top=0.95, hspace=0.15)
    axes = list(fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0])
    shown = sorted(set(recruits) | set(marks.recruitments)) if marks else recruits
    twins = [panel(ax, ts, shown) for panel, ax in zip(panels, axes, strict=True)]
    for ax in axes[:-1]:
        ax.set_xlabel("")
    energy = axes[0]
    if marks is not None:
        for ax in axes:
            marks.draw(ax)
        end = marks.failure_time if marks.failure_time is not None else s.time.horizon
        energy.set_xlim(0.0, min(s.time.horizon, 1.05 * end))
    else:
        energy.set_xlim(0.0, time_window(float(ts["t"].iloc[-1]) if len(ts) else 0.0, s.time.horizon))
    energy.set_ylim(min(0.0, *ts["system_energy"]) if len(ts) else 0.0, s.energy.capacity)
    for ax, twin in zip(axes, twins, strict=True):
        if ax is not energy:
            ax.set_ylim(0.0, s.robots.count + 0.5)
        combined_legend([ax] if twin is None else [ax, twin], loc="upper right", fontsize=8)
    return fig


WINDOWS = (1 / 30, 1 / 15, 1 / 6, 1 / 3, 1 / 2, 2 / 3, 1.0)  # of the horizon: 60, 120, 300 ... 1800 s


def time_window(t: float, horizon: float) -> float:
    """The time axis' end: the smallest of WINDOWS x horizon past ``t`` (the plots zoom out in steps)."""
    return next((w * horizon for w in WINDOWS if w * horizon >= 1.05 * t), horizon)


@solara.component
def ArenaView(model: ViewedColony):
    """The arena, redrawn after every render interval."""
    update_counter.get()
    with solara.Div(classes=["colony-arena"]) as view:
        solara.FigureMatplotlib(arena_figure(model), format="png", dependencies=[model, update_counter.value])
    return view


@solara.component
def PlotsView(model: ViewedColony, marks: Marks | None = None):
    """Colony and system energy; robots active against n* and robots present.

    Redrawn every PLOT_EVERY steps, and whenever the run ends or robots are
    recruited, so that drawing the history does not slow the arena down.
    """
    update_counter.get()
    key = (model, model.current_step // PLOT_EVERY, model.running, model.n_present, marks)
    figure = solara.use_memo(lambda: plots_figure(model, marks), key)
    with solara.Div(classes=["colony-plots"]) as view:
        solara.FigureMatplotlib(figure, format="png", dependencies=key)
    return view


# The two pictures share the width, each scaled down to its half when the window is narrow.
VIEWS_CSS = """
.colony-views { flex-wrap: nowrap; align-items: flex-start; }
.colony-arena, .colony-plots { flex: 1 1 0; min-width: 0; }
.colony-arena img, .colony-plots img { max-width: 100%; height: auto; }
"""


@solara.component
def Views(model: ViewedColony, marks: Marks | None = None):
    """The arena beside the plots (laid out here: SolaraViz's tabs would say "Page 0")."""
    solara.Style(VIEWS_CSS)
    with solara.Row(classes=["colony-views"]):
        ArenaView(model)
        PlotsView(model, marks)


def status_lines(model: ViewedColony) -> list[str]:
    """The colony now, in words (the clock is SimPy's)."""
    _, ts, _ = model.view()
    m = model.scenario.mechanism
    mechanism = f"mechanism: {m.name} ({parameters_text(m.params)})"
    if not len(ts):
        return [f"t = 0.0 s of {model.scenario.time.horizon:g} s (not started)",
                f"robots present: {model.n_present}", mechanism]
    row = ts.iloc[-1]
    lines = [
        f"t = {row['t']:.1f} s of {model.scenario.time.horizon:g} s",
        f"colony energy J = {row['colony_energy']:.1f}, system energy = {row['system_energy']:.1f}",
        f"robots present: {int(row['n_present'])}",
        *robots_lines(row, model.scenario.tasks.names),
        mechanism,
    ]
    if model.failure_time is not None:
        lines.append(f"the colony failed at t = {model.failure_time:.2f} s")
    elif not model.running:
        lines.append("the colony survived to the horizon")
    return lines


def robots_lines(row: pd.Series, tasks: Sequence[str]) -> list[str]:
    """The robots at work in words: active against n* (one task), or idle and each task's robots, n* and signal."""
    forage = f"Forage {int(row['n_forage'])}, Return {int(row['n_return'])}"
    if len(tasks) <= 1:
        return [f"active: {int(row['n_active'])} ({forage}), n* = {row['n_star']:.2f}"]
    lines = [f"idle: {int(row['n_idle'])}"]
    for task in tasks:
        detail = f" ({forage})" if task == "forage" else ""
        signal = f"θ = {row[f'theta_{task}']:.3f}"
        if task == "survey":
            signal += f" (mean coverage {1.0 - row['theta_survey']:.2f})"
        lines.append(f"task {task}: robots {int(row[f'n_task_{task}'])}{detail}, "
                     f"n* = {row[f'n_star_{task}']:.2f}, {signal}")
    return lines


def parameters_text(params: Mapping[str, Any]) -> str:
    """A mechanism's parameters in words (``cost=1, kappa=0.25``); a task list after them, ``forage: ...; ...``."""
    def value(v: Any) -> str:
        return f"{v:g}" if isinstance(v, int | float) and not isinstance(v, bool) else str(v)

    def pairs(items: Mapping[str, Any]) -> str:
        return ", ".join(f"{k}={value(v)}" for k, v in sorted(items.items()) if k != "name")

    tasks = params.get("tasks")
    if not isinstance(tasks, list | tuple):
        return pairs(params)
    own = {k: v for k, v in params.items() if k != "tasks"}
    return "; ".join([pairs(own)] * bool(own) + [f"{entry.get('name', '?')}: {pairs(entry)}" for entry in tasks])


@solara.component
def StatusCard(model: solara.Reactive[ViewedColony]):
    """The colony's state after the last step."""
    update_counter.get()
    with solara.Card("Colony now"):
        for line in status_lines(model.value):
            solara.Text(line, classes=["colony-status"], style={"display": "block"})


@solara.component
def RecruitCard(model: solara.Reactive[ViewedColony]):
    """The human: take k robots away at the next step, chosen by a policy."""
    update_counter.get()
    count = solara.use_reactive(model.value.scenario.robots.count // 2)
    choice = solara.use_reactive("random")
    message = solara.use_reactive("")

    def recruit() -> None:
        event = model.value.recruit_now(count.value, choice.value)
        message.set(f"{event.count} robot(s) ({event.choice}) leave at t = {event.time:.1f} s")
        force_update()

    with solara.Card("Human: recruit robots now"):
        solara.SliderInt(f"robots to take k = {count.value}", value=count, min=0,
                         max=model.value.scenario.robots.count)
        solara.Select("which robots", value=choice, values=[c for c in RECRUIT_CHOICES if c != "ids"])
        solara.Button(f"Recruit {count.value} now", color="primary", on_click=recruit,
                      disabled=not model.value.running)
        if message.value:
            solara.Text(message.value, classes=["colony-recruit-message"], style={"display": "block"})


@solara.component
def ChoicesCard(choices: Choices):
    """Robots N, the mechanism and the chosen mechanism's parameters, each with its value (Reset applies them)."""
    n = solara.use_reactive(choices.N)
    mechanism = solara.use_reactive(choices.mechanism)
    values = solara.use_reactive(choices.params)

    def set_n(value: int) -> None:
        choices.N = int(value)
        n.set(int(value))

    def set_mechanism(name: str) -> None:
        choices.mechanism = name
        mechanism.set(name)

    def set_param(name: str, value: float) -> None:
        choices.params = {**choices.params, mechanism.value: {**choices.params[mechanism.value], name: value}}
        values.set(choices.params)

    def setter(name: str) -> Callable[[float], None]:
        return lambda value: set_param(name, float(value))

    fewest, most = choices.n_range()
    with solara.Card("Colony and mechanism"):
        solara.Text("Reset starts a run with these", style={"display": "block"})
        solara.SliderInt(f"robots N = {n.value}", value=n.value, on_value=set_n, min=fewest, max=most)
        solara.Select("mechanism", value=mechanism.value, values=choices.mechanisms, on_value=set_mechanism)
        for param, value in values.value[mechanism.value].items():
            low, top, step = slider_range(choices.defaults(mechanism.value)[param] or value)
            solara.SliderFloat(f"{param} = {value:g}", value=value, min=low, max=max(top, value), step=step,
                               on_value=setter(param))


@solara.component
def ColonyPage(scenario: Scenario, seed: int = 0):
    """The whole page for ``scenario``: SolaraViz with the colony's views and cards."""
    lock = pacing.render_lock()
    choices = solara.use_memo(lambda: Choices.of(scenario), [])
    params = solara.use_memo(lambda: model_params(scenario, seed, lock, choices), [])
    first = solara.use_memo(lambda: ViewedColony(**initial_kwargs(params)), [])
    model: solara.Reactive[ViewedColony] = solara.use_reactive(first)
    solara.Title(page_title(scenario))
    with solara.Sidebar():
        StatusCard(model)
        RecruitCard(model)
        ChoicesCard(choices)
    SolaraViz(model, components=[], model_params=params, name=page_title(scenario),
              play_interval=PLAY_INTERVAL_MS, render_interval=RENDER_INTERVAL)
    Views(model.value)


def page_title(scenario: Scenario) -> str:
    """The browser tab's and the app bar's title: the scenario's name."""
    return f"colony_abm: {scenario.name}"
