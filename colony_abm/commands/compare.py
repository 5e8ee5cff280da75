"""The main job: the feedback comparison (the cascade experiment) and its report.

``colony-abm compare`` runs the shipped experiment ``cascade`` (``experiments/cascade.toml``, docs/experiment.md:
three regimes x six mechanisms x two tunings x seven removal counts x two
choices, on common random numbers) at a default size that finishes within 15
minutes on a 2-core machine: first the calibration (each mechanism tuned to
negative feedback's baseline effort, in each regime; kept in the store's
manifest), then the runs, keeping a decimated copy of the time series for the
energy figure, then the report with the shipped recipe ``cascade`` (``analysis/cascade.toml``).
Both ship with the package, so the command works from any directory.
``--full`` runs the file's own replicate count (200 a cell). An interrupted
job resumes with ``--resume`` (the calibration is not redone).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from colony_abm.commands import checks as cli_checks
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

DEFAULT_REPLICATES = 20  # 504 cells: 10,080 runs, plus 3,000 to 5,112 calibration runs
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
    p.add_argument("--resume", action="store_true", help="complete an interrupted comparison")
    p.set_defaults(handler=run)


def experiment_spec(path: Path, replicates: int | None) -> dict[str, Any]:
    """The experiment of ``path``, resized to ``replicates`` (None: as written), keeping a decimated series."""
    spec = safe_io.read_toml(path, "--experiment")
    if replicates is not None:
        if replicates < 1:
            raise ScenarioError(f"--replicates: must be a positive integer, got {replicates}")
        spec["replicates"] = replicates
        spec["name"] = f"{spec.get('name', path.stem)}-{replicates}"
    spec["output"] = {"timeseries": "decimated", "every": KEEP_EVERY}
    spec.setdefault("scenario", "paper")
    scenario = spec["scenario"]
    if isinstance(scenario, str) and scenario.endswith(".toml") and not Path(scenario).is_absolute():
        spec["scenario"] = str(path.parent / scenario)
    return spec


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the comparison, then write and announce its report."""
    from colony_abm.batch import load_experiment
    from colony_abm.batch.runner import execute
    from colony_abm.commands.report import write_report
    from colony_abm.config import shipped
    from colony_abm.report import load_results
    from colony_abm.report.recipe import load_recipe

    cli_checks.compare_args(args)
    recipe = load_recipe(args.recipe)
    experiment = shipped.resolve("experiments", args.experiment, "--experiment")
    load_experiment(experiment)  # the file valid as written, before it is resized
    replicates = None if args.full else (args.replicates or DEFAULT_REPLICATES)
    spec = experiment_spec(experiment, replicates)
    out = args.out or Path("results") / ("compare-full" if args.full else "compare-quick")
    cli_checks.report_folder(out / "report")
    outcome = execute(spec, out, workers=args.workers, scheduler=args.scheduler,
                      dask_local=args.dask_local, resume=args.resume)
    page = write_report(load_results(out), out / "report", recipe)  # staged, then renamed into place
    print(f"{outcome.total - outcome.failed} of {outcome.total} runs recorded in {out}/"
          + (f" ({outcome.failed} raised: see {out}/errors/)" if outcome.failed else ""))
    print(f"report: {page}")
    return 1 if outcome.failed else 0
