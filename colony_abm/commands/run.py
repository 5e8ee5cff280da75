"""The ``colony-abm run`` subcommand: one replicate, its tables and figures in a folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from colony_abm.commands.progress import with_progress
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``run`` to the command's subparsers."""
    run = sub.add_parser("run", help="simulate one replicate and write its tables and figures")
    run.add_argument("scenario", nargs="?", default=None,
                     help="a preset name (e.g. paper) or a scenario TOML file")
    run.add_argument("--seed", type=int, default=None, help="root seed of the run (default 0)")
    run.add_argument("--out", type=Path, default=None,
                     help="output folder (default results/run-SCENARIO-seedN)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario value, e.g. --set arena.radius=40 (repeatable)")
    run.add_argument("--no-figures", action="store_true", help="write the tables only")
    run.add_argument("--force", action="store_true", help="replace a non-empty --out folder whole")
    run.add_argument("--from-store", type=Path, default=None, metavar="RESULTS",
                     help="replay a run of a batch folder instead (with --run; see docs/viewer.md)")
    run.add_argument("--run", default=None, metavar="KEY", help="with --from-store: a run number or key")
    run.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    from colony_abm.config import build_mechanism, load, parse_override

    if args.from_store is not None or args.run is not None:
        from colony_abm.commands import from_store

        if args.from_store is None:
            raise ScenarioError("--run: only with --from-store RESULTS")
        return from_store.run_from_store(args)
    if args.scenario is None:
        raise ScenarioError("run: give a SCENARIO (a preset or a TOML file), or --from-store RESULTS --run KEY")
    args.seed = 0 if args.seed is None else args.seed
    overrides = dict(parse_override(item) for item in args.overrides)
    scenario = load(args.scenario, overrides)
    if args.seed < 0:
        raise ScenarioError(f"--seed: must be a non-negative integer, got {args.seed}")
    out = args.out or Path("results") / f"run-{scenario.name}-seed{args.seed}"
    safe_io.check_out_folder(out, "--out", force=args.force)

    from colony_abm.runs.simulation import run

    for note in build_mechanism(scenario).notes():
        print(f"note: {note}", file=sys.stderr)
    result = with_progress(lambda progress: run(scenario, seed=args.seed, progress=progress), scenario)
    with safe_io.staged_folder(out, force=args.force) as staging:
        result.write(staging, figures=not args.no_figures)
    s = result.summary
    verdict = "survived" if s["survived"] else f"failed at t = {s['failure_time']:.1f} s"
    print(f"{scenario.name}, seed {args.seed}: colony {verdict}; {s['deliveries']} deliveries, "
          f"mean system energy {s['mean_system_energy']:.2f}, mean active robots "
          f"{s['mean_n_active']:.2f} (n* {s['mean_n_star']:.2f})")
    print(f"wrote {out}/")
    return 0

