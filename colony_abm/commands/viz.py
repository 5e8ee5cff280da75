"""The ``colony-abm viz`` and ``colony-abm animate`` subcommands.

Both check their input first (scenario, overrides, seed, port, output) and
report a bad one as one line with exit status 2, before any work starts.
Heavy imports (solara, the animation writers) happen only when a command runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

MAX_FPS = 240.0
MAX_DPI = 600.0  # 7200 x 3600 pixels a frame
MAX_FRAMES = 10_000


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``viz`` and ``animate`` with the colony-abm command."""
    viz = sub.add_parser("viz", help="watch a run live in the browser (Mesa's SolaraViz), "
                                     "or replay the runs of a batch folder")
    viz.add_argument("scenario", nargs="?", default="paper",
                     help="a preset name or a scenario TOML file (default paper), "
                          "or a folder written by colony-abm batch (RESULTS_DIR)")
    viz.add_argument("--port", type=int, default=8765, help="port on localhost (default 8765)")
    viz.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    viz.add_argument("--seed", type=int, default=None, help="seed of the first run shown (default 0)")
    viz.add_argument("--run", default=None, metavar="KEY",
                     help="with RESULTS_DIR: the run to replay first (its number or key)")
    _add_overrides(viz)
    viz.set_defaults(handler=run_viz)

    animate = sub.add_parser("animate", help="render a run as an animated GIF or MP4")
    animate.add_argument("scenario", help="a preset name (e.g. paper) or a scenario TOML file")
    animate.add_argument("--out", type=Path, required=True, help="FILE.gif, or FILE.mp4 (needs ffmpeg)")
    animate.add_argument("--seed", type=int, default=0, help="root seed of the run (default 0)")
    animate.add_argument("--frames", type=int, default=120,
                         help="frames, evenly spread over the run (default 120)")
    animate.add_argument("--fps", type=float, default=12.0, help="frames per second (default 12)")
    animate.add_argument("--dpi", type=float, default=80.0, help="pixels per inch (default 80: 960x480)")
    _add_overrides(animate)
    animate.set_defaults(handler=run_animate)


def _add_overrides(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, e.g. --set robots.count=24 (repeatable)")


def _scenario(args: argparse.Namespace):
    from colony_abm.config import load, parse_override

    overrides = dict(parse_override(item) for item in args.overrides)
    scenario = load(args.scenario, overrides)
    args.seed = 0 if args.seed is None else args.seed
    if args.seed < 0:
        raise ScenarioError(f"--seed: must be a non-negative integer, got {args.seed}")
    return scenario, overrides


def _check_range(flag: str, value: float, high: float) -> None:
    if not math.isfinite(value) or not 0 < value <= high:
        raise ScenarioError(f"{flag}: must be a number in (0, {high:g}], got {value}")


def _store_settings(args: argparse.Namespace) -> dict:
    """The page's settings for a batch folder: the store checked readable, the ``--run`` found in it."""
    from colony_abm.batch import open_store, replay

    if args.overrides or args.seed is not None:
        raise ScenarioError("viz RESULTS_DIR: the store gives each run's scenario and seed (no --set or --seed)")
    store = open_store(Path(args.scenario), "RESULTS_DIR")
    note = store.version_note()
    if note:
        print(note, file=sys.stderr)
    summary = store.summary()
    if summary.empty:
        raise ScenarioError(f"RESULTS_DIR: {args.scenario} holds no finished run yet")
    run = replay.find(store, args.run, summary).index if args.run is not None else None
    return {"store": str(args.scenario), "run": run}  # as given: the page's commands are for this terminal


def run_viz(args: argparse.Namespace) -> int:
    """Serve the live page with solara, a child process (Ctrl-C or SIGTERM stops it: 130 / 143, one line)."""
    if Path(args.scenario).is_dir():
        settings = _store_settings(args)
    elif args.run is not None:
        raise ScenarioError("--run: only with a RESULTS_DIR (a folder written by colony-abm batch)")
    else:
        _, overrides = _scenario(args)
        settings = {"scenario": str(args.scenario), "overrides": overrides, "seed": args.seed}
    if not 0 < args.port < 65536:
        raise ScenarioError(f"--port: must be in 1..65535, got {args.port}")
    from colony_abm.viz import serving

    os.environ.update(serving.quiet_env(dict(os.environ)))  # before solara is imported: it reads them then
    try:
        import mesa.visualization  # noqa: F401
        import solara  # noqa: F401
    except ImportError as exc:
        raise ScenarioError(f"viz needs the viz extra (pip install 'colony_abm[viz]'): {exc}") from None
    from colony_abm.viz.app import ENV_VAR

    serving.check_port_free(args.host, args.port)
    if not serving.is_loopback(args.host):
        print(f"colony-abm viz: warning: --host {args.host} serves the page beyond this machine; "
              f"it has no authentication", file=sys.stderr, flush=True)
    os.environ[ENV_VAR] = json.dumps(settings)
    print(f"colony-abm viz: serving http://{args.host}:{args.port}/ (Ctrl-C stops)", flush=True)
    command = [sys.executable, "-m", "solara", "run", "colony_abm.viz.app", "--production",
               "--no-open", "--no-check-version", "--host", args.host, "--port", str(args.port)]
    return serving.serve(command)


def run_animate(args: argparse.Namespace) -> int:
    """Render the run and report where it went."""
    from colony_abm.viz.animation import check_output, frame_steps, render

    scenario, _ = _scenario(args)
    check_output(args.out)
    _check_range("--fps", args.fps, MAX_FPS)
    _check_range("--dpi", args.dpi, MAX_DPI)
    if args.frames > MAX_FRAMES:
        raise ScenarioError(f"--frames: must be at most {MAX_FRAMES}, got {args.frames}")
    steps = frame_steps(scenario.time.steps, args.frames)
    if not args.out.parent.is_dir():
        raise ScenarioError(f"--out: folder {args.out.parent} does not exist")
    safe_io.check_out_file(args.out)

    from tqdm import tqdm

    with tqdm(total=len(steps), desc="rendering", unit="frame", disable=None) as bar:
        safe_io.atomic_write(args.out, lambda tmp: render(scenario, tmp, seed=args.seed, frames=args.frames,
                                                           fps=args.fps, dpi=args.dpi, progress=bar.update))
    print(f"wrote {args.out}")
    return 0
