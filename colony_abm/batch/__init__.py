"""Batch experiments: sweeps and replicates, a crash-safe resumable store, local or Dask execution.

    from colony_abm.batch import run_experiment
    table = run_experiment("experiments/cascade.toml", out="results/cascade")

One module per concept: ``experiment`` (the file and its validation),
``design`` (grid and space-filling samples), ``factors`` (factor names and
shorthands), ``seeds`` (run keys and the seed rule), ``worker`` (one chunk of
runs to rows), ``executors`` (serial, local pool, Dask), ``store`` (Parquet
parts and the manifest), ``progress`` (the bar) and ``runner`` (all of it
together).

The names below are imported at first use: importing one light module of the
package (``executors``, ``lifeline``) does not load the simulation, so a pool can
start its processes while the parent is still importing the rest.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from colony_abm.batch.experiment import Experiment, Run, load_experiment
    from colony_abm.batch.runner import BatchWarning, Outcome, execute, run_experiment
    from colony_abm.batch.store import Store, open_store

__all__ = ["BatchWarning", "Experiment", "Outcome", "Run", "Store", "execute", "load_experiment",
           "open_store", "run_experiment"]

_HOMES = {"Experiment": "experiment", "Run": "experiment", "load_experiment": "experiment",
          "BatchWarning": "runner", "Outcome": "runner", "execute": "runner", "run_experiment": "runner",
          "Store": "store", "open_store": "store"}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module 'colony_abm.batch' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"colony_abm.batch.{_HOMES[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_HOMES])
