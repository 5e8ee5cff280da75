"""Running one replicate and what it gives back: two tidy tables and a summary."""

from __future__ import annotations

import json
import math
import platform
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from colony_abm.model import ColonyModel
from colony_abm.recording import Snapshot
from colony_abm.scenario import Scenario, load
from colony_abm.switching import ACTIVE

ACTIVE_NAMES = tuple(s.label for s in ACTIVE)

TRANSITION_KINDS = ("draft", "pickup", "deliver_idle", "deliver_forage")
VERSIONED = ("colony_abm", "mesa", "simpy", "numpy", "numba", "networkx", "pandas", "pyarrow",
             "matplotlib", "seaborn")


@dataclass
class RunResult:
    """One run: the resolved scenario, its seed, the tables and the outcome."""

    scenario: Scenario
    seed: int
    timeseries: pd.DataFrame
    events: pd.DataFrame
    summary: dict[str, Any]
    snapshots: list[Snapshot] = field(default_factory=list)

    @property
    def survived(self) -> bool:
        """Whether the colony lasted to the horizon."""
        return bool(self.summary["survived"])

    def write(self, out: str | Path, figures: bool = True) -> Path:
        """Write the tables, ``run.json`` and (optionally) the figures into ``out``."""
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        self.timeseries.to_parquet(folder / "timeseries.parquet", index=False)
        self.events.to_parquet(folder / "events.parquet", index=False)
        manifest = {
            "scenario": self.scenario.to_dict(),
            "seed": self.seed,
            "versions": versions(),
            "outcome": self.summary,
        }
        (folder / "run.json").write_text(json.dumps(_plain(manifest), indent=2) + "\n")
        if figures:
            from colony_abm import figures as fig

            fig.write_run_figures(self, folder)
        return folder


def run(scenario: str | Path | Scenario | dict = "paper", seed: int = 0,
        overrides: dict[str, Any] | None = None) -> RunResult:
    """Simulate one replicate of ``scenario`` with ``seed``.

    ``scenario`` is a preset name, a TOML path, a mapping or a Scenario;
    ``overrides`` are dotted keys such as ``{"arena.radius": 40}``.
    """
    resolved = load(scenario, overrides)
    model = ColonyModel(resolved, seed=seed)
    model.run()
    return collect(model)


def collect(model: ColonyModel) -> RunResult:
    """The result of a finished model run."""
    timeseries = model.recorder.frame()
    events = model.log.frame()
    summary = summarise(model, timeseries, events)
    if not model.scenario.recording.timeseries:
        timeseries = timeseries.iloc[0:0]
    return RunResult(model.scenario, int(model.seed), timeseries, events, summary,
                     model.snapshots)


def summarise(model: ColonyModel, ts: pd.DataFrame, events: pd.DataFrame) -> dict[str, Any]:
    """The outcome of a run: survival, energy and allocation figures.

    ``failure_time`` is None for a colony that survived; ``recruited`` counts
    the robots the human took and ``recruited_active`` those of them that were
    foraging or returning. For recruitment i, ``recruitment{i}_time`` is the
    step at which it happened, and the ``before``/``after`` figures split the
    run there (after includes that step).
    """
    kinds = events["kind"]
    deliveries = events[kinds == "delivery"]
    recruited = events[kinds == "recruit"]
    out: dict[str, Any] = {
        "survived": model.failure_time is None,
        "t_end": float(model.t_end),
        "failure_time": model.failure_time,
        "deliveries": len(deliveries),
        "energy_delivered": float(deliveries["amount"].sum()),
        "robot_energy_spent": float(model.scenario.robots.cost_per_metre * model.swarm.distance.sum()),
        "switches": int(kinds.isin(TRANSITION_KINDS).sum()),
        "min_system_energy": float(ts["system_energy"].min()),
        "mean_system_energy": float(ts["system_energy"].mean()),
        "mean_n_active": float(ts["n_active"].mean()),
        "mean_n_star": float(ts["n_star"].mean()),
        "separation_unresolved_steps": int(model.unresolved_steps),
        "recruited": int(len(recruited)),
        "recruited_active": int(recruited["from_state"].isin(ACTIVE_NAMES).sum()),
    }
    for i, rec in enumerate(model.recruitments):
        cut = model.time_of(model.step_at(rec.time))
        before, after = ts[ts["t"] < cut], ts[ts["t"] >= cut]
        out[f"recruitment{i}_time"] = float(cut)
        for label, part in (("before", before), ("after", after)):
            out[f"recruitment{i}_{label}_mean_system_energy"] = _mean(part["system_energy"])
            out[f"recruitment{i}_{label}_min_system_energy"] = _min(part["system_energy"])
            out[f"recruitment{i}_{label}_mean_n_active"] = _mean(part["n_active"])
            out[f"recruitment{i}_{label}_mean_n_star"] = _mean(part["n_star"])
    return out


def _mean(values: pd.Series) -> float:
    return float(values.mean()) if len(values) else math.nan


def _min(values: pd.Series) -> float:
    return float(values.min()) if len(values) else math.nan


def versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on."""
    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _plain(value: Any) -> Any:
    """``value`` as strict JSON data: NumPy scalars unwrapped, NaN and infinities as null."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
