"""``colony-abm tune FILE --out STORE``: search a mechanism's parameters for the file's objective.

Exit status: 0 when the search (and confirmation) ran to its budget; 2 for
bad input, before any run (an unknown parameter or output, a bad range, a
store holding something else); 130 or 143 when stopped by SIGINT or SIGTERM:
the trials finished are recorded and ``--resume`` continues the search
exactly as if it had not stopped. The bar on stderr (when it is a terminal)
shows the runs done and the best value so far. See docs/sensitivity.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from colony_abm.errors import ScenarioError
from colony_abm.runtime import interrupts


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``tune`` to the command's subparsers."""
    p = sub.add_parser("tune", help="search a mechanism's parameters for an objective (a tuning TOML file)")
    p.add_argument("tuning", type=Path, help="a tuning TOML file (see experiments/tune_negative_feedback.toml)")
    p.add_argument("--out", type=Path, required=True, help="the store folder: the record of every trial")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 1 runs in this process)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted search in --out")
    p.set_defaults(handler=execute)


def execute(args: argparse.Namespace) -> int:
    """Run the tuning the arguments describe; return the exit status."""
    from colony_abm.tune.run import summary_line, tune
    from colony_abm.tune.spec import load_tuning

    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers: must be a positive integer, got {args.workers}")
    tuning = load_tuning(args.tuning)
    try:
        with interrupts.trapped():
            trials = tune(tuning, args.out, workers=args.workers, resume=args.resume)
    except KeyboardInterrupt as exc:
        name = interrupts.Interrupted(interrupts.signum_of(exc)).name
        print(f"colony-abm: tune interrupted ({name}); the trials finished are in {args.out}/, "
              f"--resume continues the search", file=sys.stderr)
        return interrupts.exit_status(exc)
    print(summary_line(tuning, trials))
    print(f"wrote {args.out}/ (colony-abm report {args.out} draws its section)")
    return 0
