"""A store's time series as an xarray Dataset (run x time, factors as coordinates) and as netCDF."""

from __future__ import annotations

import numpy as np
import pytest

from colony_abm.batch import run_experiment
from colony_abm.batch.export import to_dataset, to_netcdf
from colony_abm.batch.store import open_store
from colony_abm.errors import ScenarioError

xr = pytest.importorskip("xarray")

EXPERIMENT = {"name": "ts", "seed": 1, "replicates": 2,
              "set": {"time.horizon": 120.0, "time.steps": 121, "recruit.time": 60.0,
                      "energy.trickle_loss": 0.5},  # some colonies fail inside 120 s: shorter series
              "factors": {"recruit.count": [0, 6], "mechanism.params.kappa": [0.0, 0.25]},
              "output": {"timeseries": "decimated", "every": 10}}


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export") / "store"
    run_experiment(EXPERIMENT, folder, executor="serial")
    return folder


def test_the_dataset_is_run_by_time_with_the_factors_along_run(store):
    ds = to_dataset(store)
    s = open_store(store)
    series, summary = s.timeseries(), s.summary()
    assert dict(ds.sizes) == {"run": 8, "time": series["t"].nunique()}
    assert list(ds["recruit.count"].values) == summary["recruit.count"].tolist()
    assert list(ds["seed"].values) == summary["seed"].tolist() and ds["seed"].dtype == np.int64
    row = series[series["run"] == 5].iloc[3]
    assert float(ds["system_energy"].sel(run=5, time=row["t"])) == row["system_energy"]
    assert ds["summary_min_system_energy"].values.tolist() == summary["min_system_energy"].tolist()
    assert ds.attrs["experiment"] == "ts"


def test_a_run_that_ended_early_is_nan_after_its_end(store):
    ds = to_dataset(store)
    summary = open_store(store).summary()
    failed = summary[~summary["survived"]]
    assert len(failed), "the experiment has colonies that fail"
    run = int(failed["run"].iloc[0])
    after = ds["colony_energy"].sel(run=run).where(ds["time"] > failed["t_end"].iloc[0] + 1e-9, drop=True)
    assert after.size and bool(np.isnan(after).all())


def test_netcdf_round_trips_the_dataset(store, tmp_path):
    path = to_netcdf(store, tmp_path / "sub" / "ts.nc")
    with xr.open_dataset(path, engine="netcdf4") as back:
        xr.testing.assert_identical(back.load(), to_dataset(store))


def test_a_store_without_timeseries_is_refused(tmp_path):
    folder = tmp_path / "none"
    run_experiment({**EXPERIMENT, "output": {"timeseries": "none"}}, folder, executor="serial")
    with pytest.raises(ScenarioError, match="keeps no timeseries"):
        to_dataset(folder)
