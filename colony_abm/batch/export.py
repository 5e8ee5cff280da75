"""A store's time series as an xarray Dataset (run x time) and as netCDF, for analyses that live there.

The Dataset has two dimensions, ``run`` (the run's position in the design, as
in the summary's ``run`` column) and ``time`` (seconds: every time the runs
kept, pooled over runs; a run that ended early, by failure, or that kept
fewer steps, is NaN where it has no row). Its variables:

- one ``(run, time)`` variable per timeseries column (``colony_energy``,
  ``system_energy``, ``theta``, ``n_active``, ...), as floats (NaN where a run
  has no row);
- coordinates along ``run``: the run's ``key``, ``replicate``, ``seed`` and each
  factor of the experiment (its values as the summary holds them: numbers, or
  text for mechanism levels and tables);
- one ``(run,)`` variable per numeric summary column (``survived``,
  ``min_system_energy``, ``forage_robot_seconds``, ...), named
  ``summary_<column>``, so a selection on outcomes needs no join.

Attributes: the experiment's name, design, root seed and the manifest's
fingerprint. Runs without a kept timeseries (``[output] timeseries = "none"``)
are refused: there is nothing to put along time. netCDF is written with the
netCDF4 library (NETCDF4 format: 64-bit seeds and text coordinates kept as
they are), through a temporary file moved into place.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.batch.store import open_store
from colony_abm.errors import ScenarioError
from colony_abm.runtime import safe_io

IDENTITY = ("run", "key", "t")
INSTALL = "pip install 'colony_abm[export]'"
RUN_COORDS = ("key", "replicate", "seed")


def to_dataset(folder: str | Path):
    """The store's time series as an ``xarray.Dataset`` with dimensions (run, time)."""
    xr = _xarray()

    store = open_store(folder)
    series = store.timeseries()
    if series.empty:
        raise ScenarioError(f"--out: {store.folder} keeps no timeseries (set [output] timeseries = \"all\" "
                            f"or \"decimated\" in the experiment)")
    summary = store.summary().set_index("run")
    runs = np.sort(series["run"].unique())
    times = np.sort(series["t"].unique())
    variables = [c for c in series.columns if c not in IDENTITY]
    data: dict[str, Any] = {name: (("run", "time"), _grid(series, name, runs, times)) for name in variables}
    frame = summary.reindex(runs)
    coords: dict[str, Any] = {"run": runs, "time": ("time", times, {"units": "s"})}
    for name in (*RUN_COORDS, *store.manifest.get("factors", [])):
        if name in frame:
            coords[name] = ("run", _column(frame[name]))
    for name in frame.columns:
        if name not in coords and _numeric(frame[name]):
            data[f"summary_{name}"] = ("run", frame[name].to_numpy(dtype=float))
    attrs = {"experiment": str(store.manifest.get("experiment", "")), "design": str(store.manifest.get("design", "")),
             "root_seed": int(store.manifest.get("seed", 0)), "fingerprint": str(store.manifest.get("fingerprint", ""))}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _grid(series: pd.DataFrame, name: str, runs: np.ndarray, times: np.ndarray) -> np.ndarray:
    """One column as a (run, time) array, NaN where a run has no row at that time."""
    out = np.full((runs.size, times.size), np.nan)
    rows = np.searchsorted(runs, series["run"].to_numpy())
    cols = np.searchsorted(times, series["t"].to_numpy())
    out[rows, cols] = series[name].to_numpy(dtype=float)
    return out


def _numeric(column: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(column) or pd.api.types.is_bool_dtype(column)


def _column(column: pd.Series) -> np.ndarray:
    """A run coordinate: numbers as they are, anything else as text."""
    if pd.api.types.is_bool_dtype(column) or pd.api.types.is_numeric_dtype(column):
        return column.to_numpy()
    return column.astype(str).to_numpy(dtype=object)


def to_netcdf(folder: str | Path, path: str | Path) -> Path:
    """Write the store's Dataset to ``path`` (netCDF4; a folder or a symlink there is refused first)."""
    path = Path(path)
    safe_io.check_out_file(path, "--netcdf")
    dataset = to_dataset(folder)
    path.parent.mkdir(parents=True, exist_ok=True)
    safe_io.atomic_write(path, lambda tmp: dataset.to_netcdf(tmp, engine="netcdf4", format="NETCDF4"), "--netcdf")
    return path


def _xarray() -> Any:
    """xarray, an optional dependency (the ``export`` extra, with netCDF4)."""
    try:
        import xarray
    except ImportError:
        raise ScenarioError(f"export: needs xarray and netCDF4 ({INSTALL})") from None
    return xarray
