"""Animations of runs: frames spread over the run, drawn by the snapshot figures' code."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from drawing import drawn
from PIL import Image

from colony_abm.commands.main import main
from colony_abm.core.model import ColonyModel
from colony_abm.viz import animation
from colony_abm.viz.animation import AnimationError, frame_steps, record


def test_an_animation_of_the_paper_run_has_the_frames_and_size_asked_for(tmp_path, capsys):
    out = tmp_path / "paper.gif"
    assert main(["animate", "paper", "--out", str(out), "--frames", "5", "--dpi", "40"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with Image.open(out) as gif:
        assert gif.n_frames == 5
        assert gif.size == (480, 240)  # 12 x 6 inches at 40 dpi
        frames = []
        for i in (0, 4):
            gif.seek(i)
            frames.append(np.asarray(gif.convert("RGB"), dtype=np.int16))
    assert np.abs(frames[0] - frames[1]).sum(axis=2).astype(bool).mean() > 0.01  # the run moved on


def test_progress_is_reported_once_per_frame(tmp_path, short):
    ticks = []
    animation.render(short, tmp_path / "short.gif", frames=3, dpi=30, progress=ticks.append)
    assert ticks == [1, 1, 1]


def test_frames_are_spread_evenly_over_the_run_ends_included():
    np.testing.assert_array_equal(frame_steps(1800, 5), [0, 450, 900, 1349, 1799])
    np.testing.assert_array_equal(frame_steps(3, 10), [0, 1, 2])
    with pytest.raises(AnimationError, match="--frames"):
        frame_steps(1800, 1)


def test_recording_copies_the_arena_at_the_frame_steps(short):
    model = ColonyModel(short, seed=0)
    snaps = record(model, frame_steps(short.time.steps, 4))
    assert [s.t for s in snaps] == [0.0, 100.0, 200.0, 300.0]
    assert not np.array_equal(snaps[0].xy, snaps[1].xy)


def test_a_failing_run_ends_on_the_failing_step(paper):
    doomed = paper.replace({"energy.initial": 1.05, "time.horizon": 100.0, "time.steps": 101,
                            "mechanism.params.cost": 50.0, "human.recruitments": []})
    snaps = record(ColonyModel(doomed, seed=0), frame_steps(101, 5))
    assert [s.t for s in snaps] == [0.0, 11.0]


def test_the_overlay_gives_time_and_energy(short):
    model = ColonyModel(short, seed=0)
    for _ in range(10):
        model.step()
    text = animation.overlay(model.recorder.frame(), short)
    assert text.splitlines()[0] == "t =     10 s of 300 s"
    assert "J =" in text and "system =" in text


def test_a_frame_draws_what_the_snapshot_figures_draw(short):
    from matplotlib.figure import Figure

    from colony_abm.runs import figures

    model = ColonyModel(short, seed=0)
    snaps = record(model, np.array([200]))  # past the recruitment at 150 s: its line is drawn too
    ts = model.recorder.frame()
    recruits = sorted({row.t for row in model.log.rows if row.kind == "recruit"})
    frame = Figure()
    arena, energy, robots = frame.subplots(1, 3)
    animation.draw_frame((arena, energy, robots), snaps[0], ts, recruits, short)
    alone = Figure().subplots(1, 3)
    figures.draw_arena(alone[0], snaps[0], short)
    so_far = ts[ts["t"] <= snaps[0].t + 1e-9]
    figures.draw_energy(alone[1], so_far, recruits)
    figures.draw_robots(alone[2], so_far, recruits)
    for shown, drawn_alone in zip((arena, energy, robots), alone, strict=True):
        assert drawn(shown) == drawn(drawn_alone) and drawn(shown)


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not installed")
def test_mp4_goes_through_ffmpeg(tmp_path, short):
    out = animation.render(short, tmp_path / "short.mp4", frames=4, dpi=40)
    probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                            "-show_entries", "stream=nb_read_frames,width,height", "-of", "csv=p=0",
                            str(out)], capture_output=True, text=True, check=True)
    assert probe.stdout.strip() == "480,240,4"


def test_mp4_without_ffmpeg_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main(["animate", "paper", "--out", str(tmp_path / "a.mp4")]) == 2
    err = capsys.readouterr().err
    assert err == "colony-abm: error: --out: writing .mp4 needs ffmpeg on PATH (write a .gif instead)\n"
    assert not (tmp_path / "a.mp4").exists()


@pytest.mark.parametrize(("args", "field"), [
    (["--out", "x.png"], "--out: must end in .gif or .mp4"),
    (["--out", "x.gif", "--frames", "1"], "--frames"),
    (["--out", "x.gif", "--fps", "0"], "--fps"),
    (["--out", "no/such/folder/x.gif"], "does not exist"),
    (["--out", "x.gif", "--set", "robots.count=0"], "robots.count"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, args, field):
    monkeypatch.chdir(tmp_path)
    assert main(["animate", "paper", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("colony-abm: error: ") and field in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_a_two_task_frame_plots_each_task_and_its_overlay_names_them(paper):
    # issue 16: the energy, then each task's robots against its equilibrium and its signal
    from matplotlib.figure import Figure

    from colony_abm import load
    from colony_abm.runs import figures

    two = load("paper_two_tasks").replace({"time.horizon": 200.0, "time.steps": 201, "human.recruitments": []})
    model = ColonyModel(two, seed=1)
    snaps = record(model, np.array([100, 200]))
    ts = model.recorder.frame()
    frame = Figure()
    axes = animation._layout(frame, 3)
    for snap in snaps:  # a second frame replaces the first one's signal axes, it does not stack them
        animation.draw_frame(axes, snap, ts, [], two)
    assert len(frame.axes) == 4 + 2
    so_far = ts[ts["t"] <= snaps[-1].t + 1e-9]
    alone = Figure().subplots(1, 4)
    figures.draw_arena(alone[0], snaps[-1], two)
    figures.draw_energy(alone[1], so_far, [])
    twins = [figures.draw_task(ax, so_far, task, []) for ax, task in zip(alone[2:], ("forage", "survey"), strict=True)]
    for shown, drawn_alone in zip(frame.axes, [*alone, *twins], strict=True):
        assert drawn(shown) == drawn(drawn_alone) and drawn(shown)
    last = animation.overlay(so_far, two).splitlines()[-1]
    row = so_far.iloc[-1]
    assert last == (f"{int(row['n_present'])} present: forage {int(row['n_task_forage'])} "
                    f"(n* {row['n_star_forage']:.1f}), survey {int(row['n_task_survey'])} "
                    f"(n* {row['n_star_survey']:.1f})")


def test_a_two_task_animation_is_written(tmp_path):
    out = tmp_path / "two.gif"
    assert main(["animate", "paper_two_tasks", "--set", "time.horizon=60", "--set", "time.steps=61",
                 "--out", str(out), "--frames", "3", "--dpi", "30"]) == 0
    with Image.open(out) as gif:
        assert gif.n_frames == 3 and gif.size == (360, 180)
