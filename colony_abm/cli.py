"""The ``colony-abm`` command.

Bad input (an unknown key, a wrong type, a value out of range, an unknown
preset) is reported as one line naming the field, with exit status 2, before
anything is written. Ctrl-C (SIGINT) and SIGTERM end any command with one
line and status 130 or 143, never a traceback. See docs/reliability.md.
"""

from __future__ import annotations

import argparse
import sys
import typing
from collections.abc import Sequence
from pathlib import Path

from colony_abm import batch_command, compare, interrupts, limits, report_command, safe_io
from colony_abm.errors import ColonyError, ScenarioError
from colony_abm.viz import commands as viz_commands

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error contract: one line naming the command, exit status 2."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(EXIT_BAD_INPUT, f"colony-abm: error: {self.prog}: {' '.join(message.split())} "
                                  f"(see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="colony-abm",
        description="Multi-robot task allocation as an ecological agent-based model.")
    sub = parser.add_subparsers(dest="command", required=True)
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
    sub.add_parser("presets", help="list the scenario presets")
    sub.add_parser("mechanisms", help="list the allocation mechanisms")
    batch_command.add_parser(sub)
    report_command.add_parser(sub)
    compare.add_parser(sub)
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
    game.add_argument("--out", type=Path, default=None,
                      help="folder for the figure (default results/game-MECHANISM)")
    viz_commands.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    try:
        with interrupts.trapped():
            try:
                args = _parser().parse_args(argv)
            except SystemExit as exc:  # --help, or a flag argparse refused (one line, exit 2)
                return exc.code if isinstance(exc.code, int) else 0
            return _dispatch(args)
    except KeyboardInterrupt as exc:
        print(f"colony-abm: interrupted ({interrupts.Interrupted(interrupts.signum_of(exc)).name})",
              file=sys.stderr)
        return interrupts.exit_status(exc)


def _dispatch(args: argparse.Namespace) -> int:
    try:
        if hasattr(args, "handler"):
            return args.handler(args)
        if args.command == "run":
            return _run(args)
        if args.command == "presets":
            from colony_abm.scenario import presets

            print("\n".join(presets()))
            return 0
        if args.command == "mechanisms":
            return _mechanisms()
        if args.command == "game":
            return _game(args)
    except ColonyError as exc:
        print(f"colony-abm: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:  # a full disk, a folder that vanished: nothing half-written is left
        print(f"colony-abm: error: {_one_line(safe_io.describe_os_error(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0  # pragma: no cover - argparse requires a command


def _run(args: argparse.Namespace) -> int:
    from colony_abm.scenario import load, parse_override

    if args.from_store is not None or args.run is not None:
        from colony_abm import replay_command

        if args.from_store is None:
            raise ScenarioError("--run: only with --from-store RESULTS")
        return replay_command.run_from_store(args)
    if args.scenario is None:
        raise ScenarioError("run: give a SCENARIO (a preset or a TOML file), or --from-store RESULTS --run KEY")
    args.seed = 0 if args.seed is None else args.seed
    overrides = dict(parse_override(item) for item in args.overrides)
    scenario = load(args.scenario, overrides)
    if args.seed < 0:
        raise ScenarioError(f"--seed: must be a non-negative integer, got {args.seed}")
    out = args.out or Path("results") / f"run-{scenario.name}-seed{args.seed}"
    safe_io.check_out_folder(out, "--out", force=args.force)

    from colony_abm.mechanisms import registry
    from colony_abm.simulation import run

    for note in registry.build(scenario.mechanism.name, scenario.mechanism.params).notes():
        print(f"note: {note}", file=sys.stderr)
    result = run(scenario, seed=args.seed)
    with safe_io.staged_folder(out, force=args.force) as staging:
        result.write(staging, figures=not args.no_figures)
    s = result.summary
    verdict = "survived" if s["survived"] else f"failed at t = {s['failure_time']:.1f} s"
    print(f"{scenario.name}, seed {args.seed}: colony {verdict}; {s['deliveries']} deliveries, "
          f"mean system energy {s['mean_system_energy']:.2f}, mean active robots "
          f"{s['mean_n_active']:.2f} (n* {s['mean_n_star']:.2f})")
    print(f"wrote {out}/")
    return 0


def _mechanisms() -> int:
    from colony_abm.mechanisms import registry

    rows = registry.describe()
    width = max(len(name) for name, _, _ in rows)
    for name, feedback, doc in rows:
        print(f"{name:<{width}}  {feedback:<10}  {doc}")
    return 0


def _game(args: argparse.Namespace) -> int:
    from colony_abm import theory
    from colony_abm.mechanisms import registry

    if args.robots < 1:
        raise ScenarioError(f"--robots: must be a positive integer, got {args.robots}")
    limits.GAME_ROBOTS.check("--robots", args.robots)
    params, scenario = _game_inputs(args)
    if args.mechanism is None:
        if not args.cascade:
            raise ScenarioError("game: give a MECHANISM, or --cascade for every mechanism")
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
    from colony_abm import game

    analysis = game.analyse(mechanism, args.robots)
    from matplotlib.figure import Figure

    from colony_abm import figures

    print(analysis.text())
    print(f"in {scenario.name}: {cascade}")
    out.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    game.draw_marginal_utility(ax, mechanism, args.robots)
    safe_io.atomic_write(out / "marginal_utility.png", lambda tmp: figures.save(fig, tmp))
    print(f"wrote {out}/marginal_utility.png")
    return 0


def _game_inputs(args: argparse.Namespace) -> tuple[dict, object]:
    """Mechanism parameters (bare names) and the scenario (dotted keys, batch shorthands too)."""
    from colony_abm.batch import factors
    from colony_abm.scenario import load, parse_override

    params, keys = {}, {}
    for item in args.overrides:
        key, value = parse_override(item)
        if "." not in key or key.startswith("mechanism.params."):
            params[key.removeprefix("mechanism.params.")] = value
        else:
            keys[key] = value
    base = load(args.scenario)
    return params, base.replace(factors.overrides(base, keys)) if keys else base


def _one_line(text: str) -> str:
    return " ".join(text.split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
