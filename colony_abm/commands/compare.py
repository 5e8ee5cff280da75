"""The main job: the resilience comparison (the cascade experiment) and its report.

``colony-abm compare`` runs the shipped experiment ``cascade`` (``experiments/cascade.toml``,
docs/comparison.md): first viability tuning (each mechanism, per regime, tuned to
the least effort whose intact colony survives, then confirmed on fresh seeds;
kept in the store's manifest), then the runs (0, N/4, N/2 and 3N/4 of the robots
removed, at random or foragers first, on common random numbers), keeping a
decimated copy of the time series, then the report with the shipped recipe
``cascade`` (``analysis/cascade.toml``), whose folder holds ``viability.csv``
and ``tolerance.csv``. Both ship with the package, so the command works from
any directory. ``--regime NAME:KEY=VALUE,...`` (repeatable) replaces the
experiment's regimes, ``--mechanisms A,B`` restricts its mechanisms (negative
feedback is always kept, as the reference); ``--replicates`` scales every stage
(the viability seeds with it). ``--full`` runs the file's own replicate count.
An interrupted job resumes with ``--resume`` (the tuning is not redone).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from colony_abm.commands import checks as cli_checks
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

DEFAULT_REPLICATES = 40  # 288 cells: 11,520 runs, after the viability and calibration runs (their seeds are for 40)
REFERENCE = "negative_feedback"
KEEP_EVERY = 30  # time-series steps kept for the energy figure (every 30 s)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the ``compare`` subcommand."""
    p = sub.add_parser("compare", help="the main job: run the feedback comparison and write its report")
    p.add_argument("--experiment", default="cascade",
                   help="the experiment file, or a shipped experiment's name (default cascade)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--replicates", type=int, default=None,
                      help=f"replicates per cell (default {DEFAULT_REPLICATES})")
    size.add_argument("--full", action="store_true", help="the full size: the file's replicates (200 a cell)")
    p.add_argument("--out", type=Path, default=None,
                   help="result folder (default results/compare-quick, or results/compare-full)")
    p.add_argument("--recipe", default="cascade",
                   help="report recipe file, or a shipped recipe's name (default cascade)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    where.add_argument("--dask-local", type=int, default=None, metavar="N",
                       help="start a local Dask cluster of N workers")
    p.add_argument("--regime", action="append", default=None, metavar="NAME:KEY=VALUE[,KEY=VALUE...]",
                   help="a regime of your own (repeatable): replaces the experiment's regimes")
    p.add_argument("--mechanisms", default=None, metavar="A,B,...",
                   help="only these mechanisms (negative_feedback is always kept, as the reference)")
    p.add_argument("--resume", action="store_true", help="complete an interrupted comparison")
    p.set_defaults(handler=run)


def experiment_spec(path: Path, replicates: int | None, regimes: list[str] | None = None,
                    mechanisms: str | None = None) -> dict[str, Any]:
    """The experiment of ``path``, resized to ``replicates`` (None: as written), keeping a decimated series.

    The ``[viability]`` seed counts are written for :data:`DEFAULT_REPLICATES` and scale with the
    replicates. ``regimes`` (``--regime`` values) replace the file's regimes, ``mechanisms``
    (``--mechanisms``) its mechanism levels.
    """
    spec = safe_io.read_toml(path, "--experiment")
    if replicates is not None:
        if replicates < 1:
            raise ScenarioError(f"--replicates: must be a positive integer, got {replicates}")
        spec["replicates"] = replicates
        spec["name"] = f"{spec.get('name', path.stem)}-{replicates}"
    scale = spec.get("replicates", DEFAULT_REPLICATES) / DEFAULT_REPLICATES
    if isinstance(spec.get("viability"), dict):
        _scale_viability(spec["viability"], scale)
    if isinstance(spec.get("calibration"), dict) and isinstance(spec["calibration"].get("seeds"), int):
        spec["calibration"]["seeds"] = max(2, round(spec["calibration"]["seeds"] * scale))
    if regimes:
        parsed = dict(parse_regime(text) for text in regimes)
        spec["regimes"] = parsed
        spec.setdefault("factors", {})["regime"] = list(parsed)
    if mechanisms is not None:
        spec.setdefault("factors", {})["mechanism"] = parse_mechanisms(mechanisms)
    spec["output"] = {"timeseries": "decimated", "every": KEEP_EVERY}
    spec.setdefault("scenario", "paper")
    scenario = spec["scenario"]
    if isinstance(scenario, str) and scenario.endswith(".toml") and not Path(scenario).is_absolute():
        spec["scenario"] = str(path.parent / scenario)
    return spec


def _scale_viability(table: dict[str, Any], scale: float) -> None:
    """The viability seed counts times ``scale``; the confirmation never below the fewest seeds whose
    Wilson lower bound, all surviving, reaches ``viable_low`` (below that nothing could be viable)."""
    from colony_abm.batch import viability

    for key in ("seeds", "confirm"):
        if isinstance(table.get(key), int):
            table[key] = max(2, round(table[key] * scale))
    low = table.get("viable_low", viability.Settings.viable_low)
    if isinstance(table.get("confirm"), int) and isinstance(low, float) and 0 < low < 1:
        table["confirm"] = max(table["confirm"], viability.fewest_to_pass(low))


def parse_regime(text: str) -> tuple[str, dict[str, Any]]:
    """``NAME:KEY=VALUE[,KEY=VALUE...]`` as (name, {key: value}); a value is read as TOML (1.5, true,
    "text"), else kept as text. Raise ScenarioError naming what is wrong."""
    import tomllib

    name, sep, rest = text.partition(":")
    if not sep or not name.strip() or not rest.strip():
        raise ScenarioError(f"--regime: expected NAME:KEY=VALUE[,KEY=VALUE...], got {text!r}")
    overrides: dict[str, Any] = {}
    for item in rest.split(","):
        key, eq, value = item.partition("=")
        if not eq or not key.strip() or not value.strip():
            raise ScenarioError(f"--regime {name}: expected KEY=VALUE, got {item!r}")
        try:
            overrides[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            overrides[key.strip()] = value.strip()
    return name.strip(), overrides


def parse_mechanisms(text: str) -> list[str]:
    """``A,B,...`` as the mechanism levels, negative feedback first; raise ScenarioError on a bad name."""
    from colony_abm.mechanisms import registry

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ScenarioError(f"--mechanisms: expected A,B,..., got {text!r}")
    for name in names:
        try:
            registry.get(name)
        except ScenarioError as exc:
            raise ScenarioError(f"--mechanisms: {exc}") from None
    return list(dict.fromkeys([REFERENCE, *names]))


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the comparison, then write and announce its report."""
    from colony_abm.batch import executors

    cli_checks.compare_args(args)
    if args.scheduler is None and args.dask_local is None:
        executors.start_forkserver()  # its imports and kernels load while this process checks the job
    from colony_abm.batch import load_experiment
    from colony_abm.batch.runner import execute
    from colony_abm.commands.report import write_report
    from colony_abm.config import shipped
    from colony_abm.report import load_results
    from colony_abm.report.recipe import load_recipe

    recipe = load_recipe(args.recipe)
    experiment = shipped.resolve("experiments", args.experiment, "--experiment")
    load_experiment(experiment)  # the file valid as written, before it is resized
    replicates = None if args.full else (args.replicates or DEFAULT_REPLICATES)
    spec = experiment_spec(experiment, replicates, args.regime, args.mechanisms)
    load_experiment(spec, base_dir=experiment.parent)  # the regimes and mechanisms given, checked before any run
    out = args.out or Path("results") / ("compare-full" if args.full else "compare-quick")
    cli_checks.report_folder(out / "report")
    outcome = execute(spec, out, workers=args.workers, scheduler=args.scheduler,
                      dask_local=args.dask_local, resume=args.resume)
    page = write_report(load_results(out), out / "report", recipe)  # staged, then renamed into place
    print(f"{outcome.total - outcome.failed} of {outcome.total} runs recorded in {out}/"
          + (f" ({outcome.failed} raised: see {out}/errors/)" if outcome.failed else ""))
    print(f"report: {page}")
    return 1 if outcome.failed else 0
