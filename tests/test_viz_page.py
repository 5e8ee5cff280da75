"""The live page as components (solara's test rendering, no browser).

The page is Mesa's SolaraViz: its Step / Reset buttons and model parameters
drive a :class:`ViewedColony`; our cards show the colony and recruit now.
"""

from __future__ import annotations

import re

import ipyvuetify as v
import ipywidgets
import pytest
import solara
from drawing import drawn
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import registry
from colony_abm.runs import figures
from colony_abm.viz import page
from colony_abm.viz.controls import (
    Choices,
    ViewedColony,
    initial_kwargs,
    model_params,
    numeric_parameters,
    slider_range,
)
from colony_abm.viz.page import ColonyPage


def render_page(scenario):
    """The page for ``scenario`` inside an app layout (where its sidebar lives), rendered."""

    @solara.component
    def App():
        with solara.AppLayout():
            ColonyPage(scenario)

    _, rc = solara.render(App(), handle_error=False)
    return rc


@pytest.fixture
def rendered(short):
    """The page for the short scenario."""
    rc = render_page(short)
    yield rc
    rc.close()


def status(rc) -> list[str]:
    return [w.widget.children[0] for w in rc.find(v.Html, class_="colony-status")]


def line(rc, start: str) -> str:
    return next(s for s in status(rc) if s.startswith(start))


def slider(rc, prefix: str):
    """The one slider whose label (which shows its value) starts with ``prefix``."""
    found = [s for s in rc.find(v.Slider) if s.widget.label.startswith(prefix)]
    assert len(found) == 1, [s.widget.label for s in rc.find(v.Slider)]
    return found[0].widget


def click(rc, label: str) -> None:
    rc.find(v.Btn, children=[label]).assert_single()
    rc.find(v.Btn, children=[label]).widget.click()


def test_the_page_has_the_controls_the_views_and_the_cards(rendered):
    labels = {b.widget.children[0] for b in rendered.find(v.Btn)}
    assert {"Reset", "▶", "Step", "Recruit 6 now"} <= labels
    assert len(rendered.find(ipywidgets.Image)) == 2  # the arena; energy and robots
    sliders = {s.widget.label for s in rendered.find(v.Slider)}
    # each slider says its value; only the chosen mechanism's parameters are listed
    assert {"robots N = 12", "cost = 1", "kappa = 0.25", "lambda = 5.5", "robots to take k = 6"} <= sliders
    assert not [label for label in sliders if label.startswith(("gamma", "sigma", "shift"))]
    assert not rendered.find(v.Tab)  # no "Page 0" tab
    assert line(rendered, "t =") == "t = 0.0 s of 300 s (not started)"
    assert line(rendered, "robots present") == "robots present: 12"


def test_step_advances_the_simpy_clock_by_one_step(rendered):
    first = rendered.find(ipywidgets.Image)[0].widget.value
    click(rendered, "Step")  # render interval 2: two steps
    assert line(rendered, "t =") == "t = 2.0 s of 300 s"
    click(rendered, "Step")
    assert line(rendered, "t =") == "t = 4.0 s of 300 s"
    assert rendered.find(ipywidgets.Image)[0].widget.value != first  # the arena was redrawn


def test_recruit_takes_k_robots_at_the_next_step(rendered):
    slider(rendered, "robots to take k").v_model = 4
    click(rendered, "Step")
    click(rendered, "Recruit 4 now")
    message = rendered.find(v.Html, class_="colony-recruit-message").widget.children[0]
    assert message == "4 robot(s) (random) leave at t = 3.0 s"
    assert line(rendered, "robots present") == "robots present: 12"  # not before the next step
    click(rendered, "Step")
    assert line(rendered, "robots present") == "robots present: 8"


def test_reset_builds_a_new_model_from_the_parameters(rendered):
    click(rendered, "Step")
    slider(rendered, "robots N").v_model = 20
    click(rendered, "Reset")
    assert line(rendered, "t =") == "t = 0.0 s of 300 s (not started)"
    assert line(rendered, "robots present") == "robots present: 20"


def test_mechanism_parameters_reach_the_model(rendered):
    click(rendered, "Step")
    before = line(rendered, "active")
    slider(rendered, "lambda").v_model = 20.0
    assert slider(rendered, "lambda").label == "lambda = 20"
    click(rendered, "Reset")
    click(rendered, "Step")
    assert line(rendered, "active") != before  # a larger lambda, a larger n*


def test_a_run_that_ends_says_so_and_stops_the_buttons(paper):
    doomed = paper.replace({"energy.initial": 1.05, "time.horizon": 100.0, "time.steps": 101,
                            "mechanism.params.cost": 50.0, "human.recruitments": []})

    @solara.component
    def App():
        with solara.AppLayout():
            ColonyPage(doomed)

    _, rc = solara.render(App(), handle_error=False)
    for _ in range(6):
        click(rc, "Step")
    assert line(rc, "the colony") == "the colony failed at t = 11.00 s"
    assert rc.find(v.Btn, children=["Step"]).widget.disabled
    assert rc.find(v.Btn, children=["Recruit 6 now"]).widget.disabled
    rc.close()


def test_the_served_page_takes_its_scenario_from_the_environment(monkeypatch):
    from colony_abm.viz import app

    monkeypatch.setenv(app.ENV_VAR, '{"scenario": "paper", "overrides": {"robots.count": 20}, "seed": 3}')

    @solara.component
    def App():
        with solara.AppLayout():
            app.Page()

    _, rc = solara.render(App(), handle_error=False)
    assert line(rc, "robots present") == "robots present: 20"
    assert line(rc, "t =") == "t = 0.0 s of 1800 s (not started)"
    rc.close()


def test_the_page_draws_what_the_snapshot_figures_draw(short):
    # nothing is drawn twice: the page's figures are the snapshot PNGs' drawings of the model now
    model = ViewedColony(short, seed=2)
    for _ in range(160):  # past the recruitment at 150 s
        model.step()
    snap, ts, recruits = model.view()
    alone = Figure().subplots(1, 3)
    figures.draw_arena(alone[0], snap, model.scenario)
    figures.draw_energy(alone[1], ts, recruits)
    figures.draw_robots(alone[2], ts, recruits)
    shown = [*page.arena_figure(model).axes, *page.plots_figure(model).axes]
    assert len(shown) == 3
    for ax, drawn_alone in zip(shown, alone, strict=True):
        assert drawn(ax) == drawn(drawn_alone) and drawn(ax)


@pytest.mark.parametrize("name", registry.names())
def test_every_registered_mechanism_gets_its_numeric_parameters_as_inputs(paper, name):
    choices = Choices.of(paper)
    assert set(choices.params[name]) == set(numeric_parameters(name))
    for value in choices.params[name].values():
        low, high, _ = slider_range(value)
        assert low <= value <= high
    choices.mechanism = name
    model = ViewedColony(**initial_kwargs(model_params(paper, choices=choices)))
    assert model.scenario.mechanism.name == name


def test_choosing_a_mechanism_lists_its_parameters_only_and_reset_runs_it(rendered):
    rendered.find(v.Select, label="mechanism").widget.v_model = "response_threshold"
    labels = {s.widget.label.split(" = ")[0] for s in rendered.find(v.Slider)}
    assert labels - {"Play Interval (ms)", "Render Interval (steps)", "robots N", "robots to take k"} == {
        "low", "high", "shift"}
    assert line(rendered, "mechanism") == "mechanism: negative_feedback (cost=1, kappa=0.25, lambda=5.5)"
    slider(rendered, "shift").v_model = 0.1
    click(rendered, "Reset")
    click(rendered, "Step")
    assert line(rendered, "t =") == "t = 2.0 s of 300 s"
    assert line(rendered, "mechanism") == "mechanism: response_threshold (high=0.7, low=0.3, shift=0.1)"


def test_the_page_model_takes_the_inputs_and_rejects_a_bad_seed(paper):
    model = ViewedColony(paper, N=20, seed="7", mechanism="negative_feedback",
                         **{"negative_feedback.kappa": 0.3})
    assert model.scenario.robots.count == 20 and model.seed == 7
    assert model.scenario.mechanism.params == {"cost": 1.0, "kappa": 0.3, "lambda": 5.5}
    with pytest.raises(ScenarioError, match="seed"):
        ViewedColony(paper, seed="seven")


def test_the_time_plots_zoom_out_in_steps_to_the_horizon():
    assert [page.time_window(t, 1800.0) for t in (0.0, 57.0, 58.0, 500.0, 1799.0, 1800.0)] == [
        60.0, 60.0, 120.0, 600.0, 1800.0, 1800.0]


def test_n_cannot_go_below_the_robots_the_scenario_recruits(paper):
    assert Choices.of(paper).n_range()[0] == 6


def test_clicks_while_playing_return_at_once_and_time_keeps_moving(paper):
    # Issue 18's stall: a click rendered in its own thread while the play thread marked a new pass
    # during each of them, until reacton gave up ("Too many renders"), 17 s later (colony_abm.viz.pacing)
    import time

    endless = paper.replace({"human.recruitments": []})

    @solara.component
    def App():
        with solara.AppLayout():
            ColonyPage(endless)

    _, rc = solara.render(App(), handle_error=False)
    slider(rc, "robots to take k").v_model = 0
    click(rc, "▶")
    try:
        slowest = 0.0
        for delay in [0.05, 0.11, 0.17, 0.23, 0.29] * 4:  # into the play thread's sleep and its renders
            time.sleep(delay)
            start = time.perf_counter()
            click(rc, "Recruit 0 now")
            slowest = max(slowest, time.perf_counter() - start)
        before = float(line(rc, "t =").split()[2])
        time.sleep(1.5)
        assert float(line(rc, "t =").split()[2]) > before
        assert slowest < 5.0
    finally:
        click(rc, "❚❚")
        time.sleep(0.3)
        rc.close()


def test_the_arena_draws_the_communication_graph_of_a_local_model(paper):
    # docs/information.md: the viewer draws who hears whom; a broadcast run has no graph to draw
    local = ViewedColony(paper.replace({"information.model": "local", "information.radius": 8.0}), seed=1)
    for _ in range(60):
        local.step()
    snap, _, _ = local.view()
    assert snap.links is not None and len(snap.links) > 0
    graph = local.beliefs.graph(local.swarm.z, local.swarm.state)
    assert sorted(map(tuple, snap.links.tolist())) == sorted(graph.edges)
    links = [c for c in page.arena_figure(local).axes[0].collections
             if str(c.get_label()).startswith("communication")]
    assert len(links) == 1 and len(links[0].get_segments()) == len(snap.links)
    broadcast = ViewedColony(paper, seed=1)
    assert broadcast.view()[0].links is None
    assert not [c for c in page.arena_figure(broadcast).axes[0].collections
                if str(c.get_label()).startswith("communication")]


# ---------------------------------------------------------------- a colony of several tasks (issue 16)


@pytest.fixture(scope="module")
def two_tasks():
    """The paper colony with a survey over 300 s, dt = 1 s, nobody recruited."""
    from colony_abm import load

    return load("paper_two_tasks").replace({"time.horizon": 300.0, "time.steps": 301, "human.recruitments": []})


@pytest.fixture
def rendered_two(two_tasks):
    rc = render_page(two_tasks)
    yield rc
    rc.close()


def test_a_two_task_page_shows_every_task_s_robots_equilibrium_and_signal(rendered_two):
    assert line(rendered_two, "mechanism") == ("mechanism: tasks_negative_feedback (forage: cost=1, kappa=0.25, "
                                               "lambda=5.5; survey: cost=1, kappa=0.25, lambda=3)")
    for _ in range(10):
        click(rendered_two, "Step")
    assert line(rendered_two, "t =") == "t = 20.0 s of 300 s"
    forage, survey = line(rendered_two, "task forage"), line(rendered_two, "task survey")
    assert re.fullmatch(r"task forage: robots \d+ \(Forage \d+, Return \d+\), n\* = \d+\.\d\d, θ = 0\.\d{3}", forage)
    assert re.fullmatch(r"task survey: robots \d+, n\* = \d+\.\d\d, θ = 0\.\d{3} \(mean coverage 0\.\d\d\)", survey)
    assert line(rendered_two, "idle").startswith("idle: ")
    assert not [s for s in status(rendered_two) if s.startswith("active")]
    assert len(rendered_two.find(ipywidgets.Image)) == 2  # the arena; energy and the tasks' plots


def test_a_two_task_page_offers_the_multi_task_mechanisms_and_each_task_s_parameters(rendered_two):
    select = rendered_two.find(v.Select, label="mechanism").widget
    assert select.items == registry.task_names() and select.v_model == "tasks_negative_feedback"
    sliders = {s.widget.label for s in rendered_two.find(v.Slider)}
    assert {"forage.lambda = 5.5", "survey.lambda = 3", "survey.cost = 1", "forage.kappa = 0.25"} <= sliders
    slider(rendered_two, "survey.lambda").v_model = 6.0
    click(rendered_two, "Reset")
    click(rendered_two, "Step")
    assert "survey: cost=1, kappa=0.25, lambda=6)" in line(rendered_two, "mechanism")
    select.v_model = "tasks_centralised"
    assert {"epoch = 5", "survey.lambda = 3"} <= {s.widget.label for s in rendered_two.find(v.Slider)}
    click(rendered_two, "Reset")
    click(rendered_two, "Step")
    assert line(rendered_two, "mechanism") == ("mechanism: tasks_centralised (epoch=5, time_limit=10; forage: cost=1, "
                                               "kappa=0.25, lambda=5.5; survey: cost=1, kappa=0.25, lambda=3)")


def test_a_two_task_page_draws_what_the_task_figures_draw(two_tasks):
    model = ViewedColony(two_tasks, seed=2)
    for _ in range(120):
        model.step()
    snap, ts, recruits = model.view()
    alone = Figure().subplots(1, 4)
    figures.draw_arena(alone[0], snap, model.scenario)
    figures.draw_energy(alone[1], ts, recruits)
    twins = [figures.draw_task(ax, ts, task, recruits)
             for ax, task in zip(alone[2:], ("forage", "survey"), strict=True)]
    arena, = page.arena_figure(model).axes
    shown = page.plots_figure(model).axes  # energy, forage, survey, then the two signals' twins
    assert len(shown) == 5
    for ax, drawn_alone in zip([arena, *shown], [*alone, *twins], strict=True):
        assert drawn(ax) == drawn(drawn_alone) and drawn(ax)
    purple = to_rgb(figures.STATE_COLOURS[figures.State.SURVEY])
    faces = [tuple(face[:3]) for c in arena.collections for face in c.get_facecolor()]
    assert faces.count(purple) >= 1 + int(ts["n_survey"].iloc[-1])  # the cells, shaded, and each surveyor
    labels = [shown[k].get_legend().get_texts() for k in (1, 2)]
    assert [t.get_text() for t in labels[1]] == ["equilibrium n*_survey", "robots on survey", "θ_survey"]
    assert [t.get_text() for t in labels[0]] == ["equilibrium n*_forage", "robots on forage", "θ_forage"]


def test_a_one_task_colony_s_controls_are_the_single_task_mechanisms(paper):
    choices = Choices.of(paper)
    assert choices.mechanisms == registry.names() and choices.tasks == ("forage",)
    assert figures.time_panels(["forage"]) == [figures.draw_energy, figures.draw_robots]


def test_task_values_fold_into_the_mechanism_s_task_list(two_tasks):
    from colony_abm.viz.controls import nested, task_parameters

    given = {"tasks": [{"name": "forage", "lambda": 5.5}, {"name": "survey", "lambda": 3.0, "cost": 0.9}]}
    assert nested({**given, "survey.lambda": 4.0, "epoch": 2.0}, ["forage", "survey"]) == {
        "epoch": 2.0, "tasks": [{"name": "forage", "lambda": 5.5},
                                {"name": "survey", "lambda": 4.0, "cost": 0.9}]}
    assert nested({}, ["forage", "survey"]) == {}  # the mechanism's defaults stand
    assert task_parameters("tasks_response_threshold") == {
        "forage.low": 0.3, "forage.high": 0.7, "forage.shift": 0.0,
        "survey.low": 0.2, "survey.high": 0.6, "survey.shift": 0.0}
    model = ViewedColony(two_tasks, mechanism="tasks_negative_feedback",
                         **{"tasks_negative_feedback.survey.lambda": 4.0})
    assert model.scenario.mechanism.params["tasks"][1] == {"name": "survey", "cost": 1.0, "kappa": 0.25,
                                                          "lambda": 4.0}
