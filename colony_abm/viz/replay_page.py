"""The page for a batch store: pick a run, watch it again, see when and why it failed.

The chosen run is rebuilt by :mod:`colony_abm.batch.replay` and checked on
load: it is run whole once and its summary row compared with the stored one
(the page says "equals the stored row", or which columns differ). It is
then played live, from its scenario and seed, in the same views as the live
page; the plots carry the stored recruitments and the failure instant with
its attributed cause from the start. The scrubber jumps to any time by
re-simulating from t = 0 (a run of the paper colony takes a few tens of
milliseconds, so a jump is as quick as a redraw).

Playing here is the page's own loop (not Mesa's), so that a jump can restart
it: a thread that steps ``steps per picture`` steps, redraws, and sleeps,
and whose steps wait while another thread renders (:mod:`colony_abm.viz.pacing`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import solara
from mesa.visualization.utils import force_update, update_counter

from colony_abm.batch import open_store, replay
from colony_abm.batch.replay import StoredRun
from colony_abm.viz import pacing
from colony_abm.viz.controls import ViewedColony
from colony_abm.viz.page import Marks, StatusCard, Views
from colony_abm.viz.picker import Picker

PLAY_SLEEP_S = 0.05
STEPS_PER_PICTURE = 10


@dataclass(frozen=True)
class Check:
    """The replay run whole, against the stored row: the differing columns, and how long it took."""

    columns: int
    differences: tuple[str, ...]
    seconds: float

    @classmethod
    def of(cls, stored: StoredRun) -> Check:
        """Replay ``stored`` whole and compare its summary row with the stored one."""
        start = time.perf_counter()
        row = replay.summary_row(stored, stored.replay())
        return cls(len(row), tuple(replay.differences(stored.row, row)), time.perf_counter() - start)

    def line(self) -> str:
        """What the page says about it."""
        if not self.differences:
            return (f"check: the replay's summary equals the stored row ({self.columns} columns; "
                    f"replayed in {1000 * self.seconds:.0f} ms)")
        return f"check: the replay DIFFERS from the stored row in {len(self.differences)} column(s): " + \
            "; ".join(self.differences)


def marks_of(stored: StoredRun) -> Marks:
    """The stored run's recruitments and failure, for the plots."""
    return Marks(tuple(stored.recruitment_times), stored.failure_time, stored.failure_kind)


def model_at(stored: StoredRun, t: float, lock: pacing.RenderLock | None = None) -> tuple[ViewedColony, float]:
    """The replay re-simulated from t = 0 to the first step at or after ``t``, and the seconds it took."""
    start = time.perf_counter()
    model = ViewedColony(stored.scenario, seed=stored.seed)
    k = model.step_at(t)
    while model.running and model.current_step < k:
        model.step()
    model.render_lock = lock
    return model, time.perf_counter() - start


def stored_lines(stored: StoredRun, experiment: str) -> list[str]:
    """The stored run in words: which run, its factors, its stored outcome."""
    factors = ", ".join(f"{k} = {v}" for k, v in stored.factors.items())
    if stored.failure_time is None:
        outcome = f"stored: survived to {stored.row['t_end']:.0f} s"
    else:
        cause = f", failure_kind {stored.failure_kind}" if stored.failure_kind else ""
        outcome = f"stored: failed at t = {stored.failure_time:.2f} s{cause}"
    return [f"run {stored.index} of {experiment}: {factors}, replicate {stored.replicate}, seed {stored.seed}",
            outcome]


@solara.component
def ReplayView(folder: Path, stored: StoredRun, experiment: str):
    """One stored run: what the store says, the check, play / pause / step, the scrubber, the views."""
    lock = pacing.render_lock()
    check = solara.use_memo(lambda: Check.of(stored), [stored.key])
    first = solara.use_memo(lambda: model_at(stored, 0.0, lock)[0], [stored.key])
    model: solara.Reactive[ViewedColony] = solara.use_reactive(first)
    playing = solara.use_reactive(False)
    per_picture = solara.use_reactive(STEPS_PER_PICTURE)
    target = solara.use_reactive(0.0)
    jumped = solara.use_reactive("")
    update_counter.get()

    def play() -> None:
        current = model.value  # a jump replaces the model: this loop then ends, and a new one plays it
        while playing.value and model.value is current and current.running:
            time.sleep(PLAY_SLEEP_S)
            for _ in range(per_picture.value):
                current.step()
            force_update()
        if model.value is current:
            playing.set(False)

    solara.lab.use_task(play, dependencies=[playing.value, model.value], prefer_threaded=True)

    def jump(t: float) -> None:
        playing.set(False)
        target.set(t)
        fresh, seconds = model_at(stored, t, lock)
        model.set(fresh)
        jumped.set(f"jumped to t = {fresh.env.now:.1f} s: re-simulated from 0 in {1000 * seconds:.0f} ms")

    def step() -> None:
        for _ in range(per_picture.value):
            model.value.step()
        force_update()

    end = stored.failure_time if stored.failure_time is not None else stored.scenario.time.horizon
    with solara.Sidebar():
        with solara.Card("Stored run"):
            for text in [*stored_lines(stored, experiment), check.line()]:
                solara.Text(text, classes=["colony-stored"], style={"display": "block"})
            for text in (replay.viz_command(folder, stored.index), replay.run_command(folder, stored.index)):
                solara.Text(text, classes=["colony-command"],
                            style={"display": "block", "font-family": "monospace", "font-size": "0.8em"})
        StatusCard(model)
        with solara.Card("Replay"):
            with solara.Row():
                solara.Button("❚❚" if playing.value else "▶", color="primary",
                              on_click=lambda: playing.set(not playing.value), disabled=not model.value.running)
                solara.Button("Step", color="primary", on_click=step,
                              disabled=playing.value or not model.value.running)
                solara.Button("From the start", on_click=lambda: jump(0.0))
            solara.SliderInt(f"steps per picture = {per_picture.value}", value=per_picture, min=1, max=50)
            solara.SliderFloat(f"jump to t = {target.value:.0f} s", value=target.value, min=0.0, max=end,
                               step=max(stored.scenario.time.dt, end / 200), on_value=jump)
            if jumped.value:
                solara.Text(jumped.value, classes=["colony-jumped"], style={"display": "block"})
    Views(model.value, marks_of(stored))


@solara.component
def ReplayPage(folder: Path, run: str | None = None):
    """The picker over the store's runs, and the chosen run replayed."""
    store = solara.use_memo(lambda: open_store(folder), [str(folder)])
    summary = solara.use_memo(store.summary, [str(folder)])
    experiment = str(store.manifest.get("experiment", folder.name))
    first = solara.use_memo(lambda: replay.find(store, run, summary).index if run is not None else None, [])
    chosen = solara.use_reactive(first)
    stored = solara.use_memo(lambda: replay.find(store, chosen.value, summary) if chosen.value is not None
                             else None, [chosen.value])
    title = f"colony_abm: replay of {experiment}" + (f", run {chosen.value}" if chosen.value is not None else "")
    solara.Title(title)
    with solara.AppBar():
        solara.AppBarTitle(title)
    with solara.Sidebar():
        Picker(summary, list(store.manifest.get("factors", [])), chosen, chosen.set)
    if stored is None:
        solara.Markdown(f"**{len(summary)} runs** of `{experiment}` in `{folder}`. Pick one on the left "
                        f"(filter by outcome and factor levels) to replay it.")
    else:
        ReplayView(folder, stored, experiment).key(stored.key)
