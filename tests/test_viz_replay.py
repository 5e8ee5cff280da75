"""The page for a batch store, as components (solara's test rendering, no browser)."""

from __future__ import annotations

import time

import ipyvuetify as v
import pytest
import solara
from small_store import build

from colony_abm.batch import open_store, replay
from colony_abm.viz import picker
from colony_abm.viz.page import plots_figure
from colony_abm.viz.replay_page import Check, ReplayPage, marks_of, model_at


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    return open_store(build(tmp_path_factory.mktemp("viz-replay") / "store"))


@pytest.fixture
def page(store):
    def render(run=None):
        @solara.component
        def App():
            with solara.AppLayout():
                ReplayPage(store.folder, run)

        _, rc = solara.render(App(), handle_error=False)
        return rc

    opened = []
    yield lambda run=None: opened.append(render(run)) or opened[-1]
    for rc in opened:
        rc.close()


def texts(rc, css: str) -> list[str]:
    return [w.widget.children[0] for w in rc.find(v.Html, class_=css)]


def button(rc, label: str):
    found = rc.find(v.Btn, children=[label])
    found.assert_single()
    return found.widget


def toggle(rc, label: str) -> None:
    """Press the toggle button ``label`` (the browser sets the toggle's index; the test does it here)."""
    for found in rc.find(v.BtnToggle):
        labels = [b.children[0] for b in found.widget.children]
        if label in labels:
            found.widget.v_model = labels.index(label)
            return
    raise AssertionError(f"no toggle button {label!r}")


def slider(rc, prefix: str):
    return next(s.widget for s in rc.find(v.Slider) if s.widget.label.startswith(prefix))


def failed_line(rc) -> str | None:
    return next((s for s in texts(rc, "colony-status") if s.startswith("the colony failed")), None)


def test_the_outcomes_offered_are_failed_survived_and_each_kind_seen(store):
    assert picker.outcomes(store.summary()) == ["any", "failed", "survived", "capacity", "coordination",
                                                "pre_removal"]


def test_filters_by_factor_level_and_by_outcome(store):
    summary = store.summary()
    failed = picker.matching(summary, {"regime": "any"}, "failed")
    assert len(failed) == (~summary["survived"]).sum() and not failed["survived"].any()
    coordination = picker.matching(summary, {"recruit.count": "6", "regime": "unreachable"}, "coordination")
    assert coordination["run"].tolist() == [4]
    assert picker.factor_levels(summary, ["recruit.count", "regime"]) == {
        "recruit.count": ["6", "10"], "regime": ["paper", "unreachable"]}


def test_the_picker_lists_the_matching_runs_and_picking_one_replays_it(page, store):
    rc = page()
    assert texts(rc, "colony-matches") == ["12 of 12 runs match"]
    toggle(rc, "coordination")
    assert texts(rc, "colony-matches") == ["1 of 12 runs match"]
    button(rc, "run 4").click()
    stored = replay.find(store, 4)
    lines = texts(rc, "colony-stored")
    assert lines[1] == f"stored: failed at t = {stored.failure_time:.2f} s, failure_kind coordination"
    assert lines[2].startswith("check: the replay's summary equals the stored row")


def test_a_replay_played_to_its_end_fails_when_the_store_says(page, store):
    rc = page(run='{"recruit.count":6,"regime":"unreachable","replicate":1}')
    slider(rc, "steps per picture").v_model = 50
    button(rc, "▶").click()
    deadline = time.monotonic() + 60
    while failed_line(rc) is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert failed_line(rc) == f"the colony failed at t = {replay.find(store, 4).failure_time:.2f} s"


def test_the_scrubber_jumps_to_a_time_by_re_simulating(page, store):
    rc = page(run=4)
    slider(rc, "jump to t").v_model = 250.0
    assert next(s for s in texts(rc, "colony-status") if s.startswith("t =")).startswith("t = 250.0 s")
    assert texts(rc, "colony-jumped")[0].startswith("jumped to t = 250.0 s: re-simulated from 0 in")
    slider(rc, "jump to t").v_model = 100.0  # back in time too
    assert next(s for s in texts(rc, "colony-status") if s.startswith("t =")).startswith("t = 100.0 s")


def test_a_jump_gives_the_state_that_stepping_gives(store):
    stored = replay.find(store, 4)
    jumped, _ = model_at(stored, 250.0)
    stepped, _ = model_at(stored, 0.0)
    assert stepped.scenario == stored.scenario and stepped.seed == stored.seed  # the page runs the stored run
    while stepped.current_step < 250:
        stepped.step()
    assert jumped.snapshot().xy.tolist() == stepped.snapshot().xy.tolist()
    assert jumped.colony.level == stepped.colony.level


def test_the_check_says_when_a_replay_differs(store):
    stored = replay.find(store, 4)
    assert Check.of(stored).differences == ()
    altered = replay.StoredRun(stored.key, {**stored.row, "deliveries": -1}, stored.factors, stored.replicate,
                               stored.scenario, stored.seed)
    line = Check.of(altered).line()
    assert line.startswith("check: the replay DIFFERS from the stored row in 1 column(s): deliveries: -1 !=")


def test_the_plots_mark_the_recruitment_and_the_failure_with_its_cause(store):
    stored = replay.find(store, 4)
    model, _ = model_at(stored, 100.0)
    energy, robots = plots_figure(model, marks_of(stored)).axes
    for ax in (energy, robots):
        labels = ax.get_legend_handles_labels()[1]
        assert f"failure at {stored.failure_time:.2f} s (coordination)" in labels
        assert "recruitment" in labels  # drawn from the start, before the replay reaches it
    assert energy.get_xlim()[1] == pytest.approx(1.05 * stored.failure_time)


def test_a_stored_two_task_run_replays_with_every_task_plotted(tmp_path):
    # issue 16: a batch of a colony of several tasks replays in the same views, each task's panel marked
    from colony_abm.batch import execute

    spec = {"name": "two-task-replay", "scenario": "paper_two_tasks", "seed": 5, "replicates": 1,
            "set": {"time.horizon": 400.0, "time.steps": 401, "recruit.time": 100.0},
            "factors": {"mechanism": ["tasks_negative_feedback", "tasks_positive_feedback"]},
            "output": {"timeseries": "decimated", "every": 5}}
    two = execute(spec, tmp_path / "two", executor="serial", show_progress=False).store
    for index in two.summary()["run"]:
        stored = replay.find(two, int(index))
        assert Check.of(stored).differences == ()
        model, _ = model_at(stored, 150.0)
        _, forage, survey, *signals = plots_figure(model, marks_of(stored)).axes
        assert len(signals) == 2 and "task survey" in survey.get_title().lower()
        for ax in (forage, survey):
            labels = ax.get_legend().get_texts()
            assert "recruitment" in [t.get_text() for t in labels]
