"""The ``colony-abm batch`` subcommand: run, or resume, an experiment file into a store.

Exit status: 0 when every run finished, 1 when some runs raised (the line
says how many; their tracebacks are in OUT/errors/), 2 for bad input (an
unknown factor, an empty grid, a bad sample count, an unreachable scheduler,
an output folder holding another experiment, a corrupt store), always before
any run starts; 3 when the batch broke off in a way a resume completes (a
worker process died, the disk filled up): what finished is stored and
``--resume`` completes it; 130 (SIGINT, Ctrl-C) or 143 (SIGTERM) when it was
asked to stop: the runs finished so far, those of the chunks in flight
included, are stored, and ``--resume`` completes it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from colony_abm.commands import checks as cli_checks
from colony_abm.errors import ColonyError
from colony_abm.runtime import interrupts, safe_io

EXIT_RUNS_FAILED = 1
EXIT_STOPPED = 3


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``batch`` to the command's subparsers."""
    batch = sub.add_parser("batch", help="run an experiment (factors x replicates) into a resumable store")
    batch.add_argument("experiment", help="an experiment TOML file, or a shipped experiment's name (cascade)")
    batch.add_argument("--out", type=Path, required=True, help="the store folder")
    batch.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: all cores; 1 runs in this process)")
    where = batch.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", default=None,
                       help="run on an existing Dask scheduler, e.g. tcp://head-node:8786")
    where.add_argument("--dask-local", metavar="N", type=int, default=None,
                       help="start a Dask LocalCluster of N worker processes for this batch")
    batch.add_argument("--resume", action="store_true", help="complete an interrupted batch in --out")
    batch.add_argument("--part-size", type=int, default=500, metavar="ROWS",
                       help="runs per Parquet part (default 500; a part is also written every 10 s)")
    batch.add_argument("--connect-timeout", type=float, default=5.0, metavar="S",
                       help="seconds to wait for the Dask scheduler (default 5)")
    batch.set_defaults(handler=execute)


def execute(args: argparse.Namespace) -> int:
    """Run the batch the arguments describe; return the exit status."""
    from colony_abm.batch import executors  # light: nothing of the experiment or the simulation

    cli_checks.batch_args(args)
    kind = "dask" if args.scheduler is not None or args.dask_local else ("serial" if args.workers == 1 else "pool")
    if kind == "pool":
        executors.start_forkserver()  # its imports and kernels load while this process reads the experiment
    from colony_abm.batch import load_experiment  # only now: importing it takes a while

    experiment = load_experiment(args.experiment)
    try:
        with executors.backend(kind, args.workers, args.scheduler, args.dask_local,
                               args.connect_timeout) as found:
            from colony_abm.batch import runner  # imported while the pool's processes start

            outcome = runner.execute(experiment, args.out, executor=found.executor, workers=found.workers,
                                     resume=args.resume, part_size=args.part_size)
            name = found.name
    except ColonyError:
        raise
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: the finished runs are stored
        name = interrupts.Interrupted(interrupts.signum_of(exc)).name
        print(f"colony-abm: batch interrupted ({name}); the runs finished so far are in {args.out}/, "
              f"--resume completes it", file=sys.stderr)
        return interrupts.exit_status(exc)
    except Exception as exc:  # the executor broke (a worker died) or the disk filled: what came back is stored
        reason = safe_io.describe_os_error(exc) if isinstance(exc, OSError) else f"{type(exc).__name__}: {exc}"
        print(f"colony-abm: batch stopped ({_one_line(reason)}); the runs finished so far are in "
              f"{args.out}/, --resume completes it", file=sys.stderr)
        return EXIT_STOPPED
    done = outcome.store.done
    print(f"{outcome.store.manifest['experiment']}: {done} of {outcome.total} runs recorded "
          f"({outcome.ran} now, on {name}); wrote {args.out}/")
    if outcome.failed:
        print(f"colony-abm: {outcome.failed} of {outcome.total} runs failed; their keys and tracebacks "
              f"are in {args.out}/errors/", file=sys.stderr)
        return EXIT_RUNS_FAILED
    return 0



def _one_line(text: str) -> str:
    return " ".join(text.split())[:300]
