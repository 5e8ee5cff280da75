"""What a picture of the live page and of an animation costs (medians over repeats).

    python experiments/bench_viz.py [--repeats 15]

Measures a whole `paper` run by ``run()`` and by ``step()`` to the end; then,
on the `paper` run stepped to t = 900 s: one ``ColonyModel.step()``;
the page's arena and its energy / robots figure, each drawn and encoded as
PNG (what SolaraViz sends to the browser); one animation frame drawn and
grabbed by the GIF writer.
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

from matplotlib.animation import PillowWriter
from matplotlib.figure import Figure

from colony_abm import load
from colony_abm.core.model import ColonyModel
from colony_abm.viz import animation
from colony_abm.viz.controls import ViewedColony
from colony_abm.viz.page import arena_figure, plots_figure


def median_seconds(action, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def png(make):
    return lambda: make().savefig(io.BytesIO(), format="png")


def whole_run(scenario, stepped: bool):
    def go():
        model = ColonyModel(scenario, seed=0)
        if not stepped:
            model.run()
        while model.running:
            model.step()

    return go


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    repeats = parser.parse_args().repeats
    scenario = load("paper")
    whole_run(scenario, True)()  # compile the kernels first
    by_run = median_seconds(whole_run(scenario, False), repeats)
    by_step = median_seconds(whole_run(scenario, True), repeats)
    model = ViewedColony(scenario)
    while model.current_step < 900:
        model.step()
    snap, ts, recruits = model.view()
    probe = ViewedColony(scenario)
    step = median_seconds(probe.step, 200)
    arena = median_seconds(png(lambda: arena_figure(model)), repeats)
    plots = median_seconds(png(lambda: plots_figure(model)), repeats)
    fig = Figure(figsize=animation.FIGSIZE, dpi=80)
    axes = animation._layout(fig)
    writer = PillowWriter(fps=12)
    with tempfile.TemporaryDirectory() as folder, writer.saving(fig, str(Path(folder) / "b.gif"), 80):
        def frame():
            animation.draw_frame(axes, snap, ts, recruits, scenario)
            writer.grab_frame()

        gif_frame = median_seconds(frame, repeats)
    print(f"median over {repeats} repeats: a whole paper run by run() {by_run * 1e3:.1f} ms, "
          f"by step() {by_step * 1e3:.1f} ms")
    print(f"median over {repeats} repeats (step: 200), paper run at t = 900 s:")
    print(f"  ColonyModel.step()                   {step * 1e6:8.1f} us")
    print(f"  page arena, drawn + PNG              {arena * 1e3:8.1f} ms")
    print(f"  page energy + robots, drawn + PNG    {plots * 1e3:8.1f} ms")
    print(f"  animation frame (960 x 480), GIF     {gif_frame * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
