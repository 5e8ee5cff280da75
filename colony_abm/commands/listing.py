"""The ``colony-abm presets`` and ``colony-abm mechanisms`` subcommands: what there is to run."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``presets`` and ``mechanisms`` to the command's subparsers."""
    sub.add_parser("presets", help="list the scenario presets").set_defaults(handler=_presets)
    sub.add_parser("mechanisms", help="list the allocation mechanisms").set_defaults(handler=_mechanisms)


def _presets(args: argparse.Namespace) -> int:
    from colony_abm.config import loading

    print("\n".join(loading.presets()))
    return 0


def _mechanisms(args: argparse.Namespace) -> int:
    from colony_abm.mechanisms import registry

    rows = registry.describe()
    width = max(len(name) for name, _, _ in rows)
    for name, feedback, doc in rows:
        print(f"{name:<{width}}  {feedback:<10}  {doc}")
    return 0
