"""The ``colony-abm game`` subcommand: a mechanism's game, its bounds and whether a cascade is possible."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from colony_abm.errors import ScenarioError
from colony_abm.runtime import limits, safe_io

if TYPE_CHECKING:
    from colony_abm.config import Scenario


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``game`` to the command's subparsers."""
    game = sub.add_parser("game", help="analyse a mechanism's game: bounds, n*, p tables, figure, "
                                       "whether a cascade is possible")
    game.add_argument("mechanism", nargs="?", default=None,
                      help="a registered mechanism name (see colony-abm mechanisms); "
                           "with --cascade and no name: every mechanism")
    game.add_argument("--robots", type=int, default=12, help="robots present N (default 12)")
    game.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                      help="a mechanism parameter (--set lambda=2) or, with a dot, a scenario key "
                           "(--set energy.trickle_loss=0.2, --set recruit.count=11) (repeatable)")
    game.add_argument("--cascade", action="store_true",
                      help="only the line per mechanism: cascade possible or excluded in the scenario, and why")
    game.add_argument("--scenario", default="paper",
                      help="the scenario the cascade line is judged in (default paper)")
    game.add_argument("--tasks", type=Path, default=None, metavar="FILE.toml",
                      help="analyse a multi-task negative-feedback game instead: [[task]] tables with name, "
                           "theta, cost, kappa, lambda, active (docs/tasks.md)")
    game.add_argument("--out", type=Path, default=None,
                      help="folder for the figure (default results/game-MECHANISM)")
    game.set_defaults(handler=_game)


def _game(args: argparse.Namespace) -> int:
    from colony_abm.mechanisms import registry
    from colony_abm.theory import regimes as theory

    if args.robots < 1:
        raise ScenarioError(f"--robots: must be a positive integer, got {args.robots}")
    limits.GAME_ROBOTS.check("--robots", args.robots)
    if args.tasks is not None:
        return _tasks_game(args)
    params, scenario = _game_inputs(args)
    if args.mechanism is None and not args.cascade:
        raise ScenarioError("game: give a MECHANISM, or --cascade for every mechanism")
    if args.cascade:  # first line: the measured capacity limits (colony_abm.theory.capacity)
        print(theory.capacity(scenario).line())
    if args.mechanism is None:
        for regime in theory.regimes(scenario, params):
            print(regime.line())
        return 0
    mechanism = registry.build(args.mechanism, params)
    cascade = theory.regimes(scenario, params, [args.mechanism])[0].line()
    if args.cascade:
        print(cascade)
        return 0
    out = args.out or Path("results") / f"game-{args.mechanism}"
    safe_io.check_creatable(out, "--out")
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out: {out} exists and is not a folder")
    from colony_abm.theory import game

    analysis = game.analyse(mechanism, args.robots)
    from matplotlib.figure import Figure

    from colony_abm.runs import figures

    print(analysis.text())
    print(f"in {scenario.name}: {cascade}")
    out.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    game.draw_marginal_utility(ax, mechanism, args.robots)
    safe_io.atomic_write(out / "marginal_utility.png", lambda tmp: figures.save(fig, tmp))
    print(f"wrote {out}/marginal_utility.png")
    return 0


def _tasks_game(args: argparse.Namespace) -> int:
    """``game --tasks FILE``: the support, probabilities, expected counts and bounds of a multi-task game."""
    import tomllib

    from colony_abm.theory import tasks

    for given, flag in ((args.mechanism, "MECHANISM"), (args.cascade, "--cascade"), (args.overrides, "--set")):
        if given:
            raise ScenarioError(f"--tasks: {flag} does not apply to a multi-task game (its tasks are in the file)")
    try:
        data = tomllib.loads(args.tasks.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"--tasks: cannot read {args.tasks} ({' '.join(str(exc).split())})") from None
    analysis = tasks.game_from_table(data, args.robots, f"--tasks {args.tasks}: ")
    print(analysis.text())
    print("")
    print(analysis.table().to_string(index=False, float_format="%.4g"))
    return 0


def _game_inputs(args: argparse.Namespace) -> tuple[dict, Scenario]:
    """Mechanism parameters (bare names) and the scenario (dotted keys, batch shorthands too)."""
    from colony_abm.batch import factors
    from colony_abm.config import load, parse_override

    params, keys = {}, {}
    for item in args.overrides:
        key, value = parse_override(item)
        if "." not in key or key.startswith("mechanism.params."):
            params[key.removeprefix("mechanism.params.")] = value
        else:
            keys[key] = value
    base = load(args.scenario)
    return params, base.replace(factors.overrides(base, keys)) if keys else base
