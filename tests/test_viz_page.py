"""The live page as components (solara's test rendering, no browser).

The page is Mesa's SolaraViz: its Step / Reset buttons and model parameters
drive a :class:`ViewedColony`; our cards show the colony and recruit now.
"""

from __future__ import annotations

import ipyvuetify as v
import ipywidgets
import pytest
import solara
from drawing import drawn
from matplotlib.figure import Figure

from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import registry
from colony_abm.runs import figures
from colony_abm.viz import page
from colony_abm.viz.controls import ViewedColony, initial_kwargs, model_params, numeric_parameters
from colony_abm.viz.page import ColonyPage


@pytest.fixture
def rendered(short):
    """The page for the short scenario inside an app layout (where its sidebar lives)."""

    @solara.component
    def App():
        with solara.AppLayout():
            ColonyPage(short)

    _, rc = solara.render(App(), handle_error=False)
    yield rc
    rc.close()


def status(rc) -> list[str]:
    return [w.widget.children[0] for w in rc.find(v.Html, class_="colony-status")]


def line(rc, start: str) -> str:
    return next(s for s in status(rc) if s.startswith(start))


def click(rc, label: str) -> None:
    rc.find(v.Btn, children=[label]).assert_single()
    rc.find(v.Btn, children=[label]).widget.click()


def test_the_page_has_the_controls_the_views_and_the_cards(rendered):
    labels = {b.widget.children[0] for b in rendered.find(v.Btn)}
    assert {"Reset", "▶", "Step", "Recruit 6 now"} <= labels
    assert len(rendered.find(ipywidgets.Image)) == 2  # the arena; energy and robots
    sliders = {s.widget.label for s in rendered.find(v.Slider)}
    assert {"robots N", "cost (negative_feedback)", "kappa (negative_feedback)",
            "lambda (negative_feedback)", "robots to take (k)"} <= sliders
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
    rendered.find(v.Slider, label="robots to take (k)").widget.v_model = 4
    click(rendered, "Step")
    click(rendered, "Recruit 4 now")
    message = rendered.find(v.Html, class_="colony-recruit-message").widget.children[0]
    assert message == "4 robot(s) (random) leave at t = 3.0 s"
    assert line(rendered, "robots present") == "robots present: 12"  # not before the next step
    click(rendered, "Step")
    assert line(rendered, "robots present") == "robots present: 8"


def test_reset_builds_a_new_model_from_the_parameters(rendered):
    click(rendered, "Step")
    rendered.find(v.Slider, label="robots N").widget.v_model = 20
    click(rendered, "Reset")
    assert line(rendered, "t =") == "t = 0.0 s of 300 s (not started)"
    assert line(rendered, "robots present") == "robots present: 20"


def test_mechanism_parameters_reach_the_model(rendered):
    click(rendered, "Step")
    before = line(rendered, "active")
    rendered.find(v.Slider, label="lambda (negative_feedback)").widget.v_model = 20.0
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
    assert line(rc, "the colony") == "the colony failed at t = 11.0 s"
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
    params = model_params(paper)
    assert name in params["mechanism"]["values"]
    for param, value in numeric_parameters(name).items():
        spec = params[f"{name}.{param}"]
        assert spec["min"] <= value <= spec["max"]
    model = ViewedColony(**{**initial_kwargs(params), "mechanism": name})
    assert model.scenario.mechanism.name == name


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
    assert model_params(paper)["N"]["min"] == 6
