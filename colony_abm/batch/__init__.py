"""Batch experiments: sweeps and replicates, a crash-safe resumable store, local or Dask execution.

    from colony_abm.batch import run_experiment
    table = run_experiment("experiments/cascade.toml", out="results/cascade")

One module per concept: ``experiment`` (the file and its validation),
``design`` (grid and space-filling samples), ``factors`` (factor names and
shorthands), ``seeds`` (run keys and the seed rule), ``worker`` (one chunk of
runs to rows), ``executors`` (serial, local pool, Dask), ``store`` (Parquet
parts and the manifest), ``progress`` (the bar) and ``runner`` (all of it
together).
"""

from colony_abm.batch.experiment import Experiment, Run, load_experiment
from colony_abm.batch.runner import BatchWarning, Outcome, execute, run_experiment
from colony_abm.batch.store import Store, open_store

__all__ = ["BatchWarning", "Experiment", "Outcome", "Run", "Store", "execute", "load_experiment",
           "open_store", "run_experiment"]
