"""The Python API gives what the command gives."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

import colony_abm
from colony_abm.runs.figures import write_run_figures


def test_run_returns_the_two_tables_and_the_summary(short):
    result = colony_abm.run(short, seed=1)
    assert isinstance(result.timeseries, pd.DataFrame) and isinstance(result.events, pd.DataFrame)
    assert len(result.timeseries) == short.time.steps
    s = result.summary
    assert s["survived"] == result.survived and s["t_end"] == 300.0
    assert s["deliveries"] == (result.events["kind"] == "delivery").sum()
    assert {"recruitment0_before_mean_system_energy", "recruitment0_after_mean_n_active"} <= set(s)


def test_a_run_s_tables_are_built_when_first_read_and_its_summary_from_its_records(short, monkeypatch):
    from colony_abm.core.recording import EventLog, Recorder

    built = []
    for cls in (Recorder, EventLog):
        real = cls.frame
        monkeypatch.setattr(cls, "frame", lambda self, *a, real=real, **k: built.append(self) or real(self, *a, **k))
    result = colony_abm.run(short, seed=1)
    assert built == [] and result.summary["deliveries"] > 0  # the summary needed no table
    assert result.timeseries is result.timeseries and len(built) == 1  # built once, then kept
    assert result.summary["deliveries"] == (result.events["kind"] == "delivery").sum() and len(built) == 2


def test_a_preset_name_and_overrides_are_accepted():
    result = colony_abm.run("paper", seed=0, overrides={"time.horizon": 50.0, "time.steps": 51})
    assert result.scenario.time.horizon == 50.0


def test_figures_are_written_as_png(short, tmp_path):
    paths = write_run_figures(colony_abm.run(short, seed=2), tmp_path)
    assert {p.name for p in paths} == {"snapshot_t100.png", "snapshot_t151.png", "energy.png",
                                      "robots.png", "switching_system.png"}
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_the_timeseries_can_be_switched_off(short):
    result = colony_abm.run(short, seed=2, overrides={"recording.timeseries": False})
    assert result.timeseries.empty and result.summary["mean_n_active"] > 0


def test_the_summary_s_mean_and_min_are_those_of_the_values_without_nan_bit_for_bit():
    from colony_abm.runs.simulation import _mean, _min

    rng = np.random.default_rng(5)
    cases = [np.zeros(0), np.array([np.nan]), np.array([np.inf, -np.inf]), np.array([np.inf, 1.0, np.nan])]
    cases += [rng.normal(size=n) * 10.0 ** rng.integers(-3, 4, n) for n in (1, 7, 8, 9, 127, 128, 129, 1800)]
    cases += [np.where(rng.random(300) < 0.1, np.nan, rng.normal(size=300))]
    for values in cases:
        kept = values[~np.isnan(values)]
        with np.errstate(invalid="ignore"):  # inf + -inf: NaN, as both ways give it
            mean = float(kept.mean()) if kept.size else math.nan
            least = float(kept.min()) if kept.size else math.nan
            assert str(_mean(values)) == str(mean) and str(_min(values)) == str(least)
