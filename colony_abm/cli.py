"""The ``colony-abm`` command.

Bad input (an unknown key, a wrong type, a value out of range, an unknown
preset) is reported as one line naming the field, with exit status 2, before
anything is written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from colony_abm.errors import ColonyError, ScenarioError
from colony_abm.viz import commands as viz_commands

EXIT_BAD_INPUT = 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="colony-abm",
        description="Multi-robot task allocation as an ecological agent-based model.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate one replicate and write its tables and figures")
    run.add_argument("scenario", help="a preset name (e.g. paper) or a scenario TOML file")
    run.add_argument("--seed", type=int, default=0, help="root seed of the run (default 0)")
    run.add_argument("--out", type=Path, default=None,
                     help="output folder (default results/run-SCENARIO-seedN)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario value, e.g. --set arena.radius=40 (repeatable)")
    run.add_argument("--no-figures", action="store_true", help="write the tables only")
    sub.add_parser("presets", help="list the scenario presets")
    viz_commands.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if hasattr(args, "execute"):  # subcommands registered by their own modules
            return args.execute(args)
        if args.command == "run":
            return _run(args)
        if args.command == "presets":
            from colony_abm.scenario import presets

            print("\n".join(presets()))
            return 0
    except ColonyError as exc:
        print(f"colony-abm: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0  # pragma: no cover - argparse requires a command


def _run(args: argparse.Namespace) -> int:
    from colony_abm.scenario import load, parse_override

    overrides = dict(parse_override(item) for item in args.overrides)
    scenario = load(args.scenario, overrides)
    if args.seed < 0:
        raise ScenarioError(f"--seed: must be a non-negative integer, got {args.seed}")
    out = args.out or Path("results") / f"run-{scenario.name}-seed{args.seed}"
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out: {out} exists and is not a folder")

    from colony_abm.mechanisms import registry
    from colony_abm.simulation import run

    for note in registry.build(scenario.mechanism.name, scenario.mechanism.params).notes():
        print(f"note: {note}", file=sys.stderr)
    result = run(scenario, seed=args.seed)
    result.write(out, figures=not args.no_figures)
    s = result.summary
    verdict = "survived" if s["survived"] else f"failed at t = {s['failure_time']:.1f} s"
    print(f"{scenario.name}, seed {args.seed}: colony {verdict}; {s['deliveries']} deliveries, "
          f"mean system energy {s['mean_system_energy']:.2f}, mean active robots "
          f"{s['mean_n_active']:.2f} (n* {s['mean_n_star']:.2f})")
    print(f"wrote {out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
