"""Outputs: the per-run numbers a sensitivity analysis, a failure region or a tuning objective is about.

An output is a numeric column of the summary table (``simulation.summarise``),
or ``failed`` (1 for a colony that failed, 0 for one that survived: its mean
over runs is P(fail)) and ``survived`` (its complement: P(survive)). Columns
named ``recruitment{i}_...`` exist for each recruitment event ``i`` of the
scenario. The list is known before any run, so a misspelt output is refused
with the experiment, not after the batch.
"""

from __future__ import annotations

import pandas as pd

from colony_abm.config import Scenario

FAILED, SURVIVED = "failed", "survived"
RUN_OUTPUTS = ("min_system_energy", "mean_system_energy", "forage_robot_seconds", "mean_n_active",
               "mean_n_star", "deliveries", "energy_delivered", "robot_energy_spent", "effort_per_energy",
               "switches", "t_end")
RECRUITMENT_OUTPUTS = ("after_forage_robot_seconds", "before_mean_system_energy", "after_mean_system_energy",
                       "before_min_system_energy", "after_min_system_energy", "before_mean_n_active",
                       "after_mean_n_active")
LABELS = {FAILED: "P(fail)", SURVIVED: "P(survive)", "forage_robot_seconds": "effort (robot-s foraging)",
          "mean_n_active": "time-mean active robots", "min_system_energy": "minimum system energy"}


def known(base: Scenario, recruitment_events: int | None = None) -> tuple[str, ...]:
    """Every output name a run of ``base`` has (recruitment columns for each of its events)."""
    events = len(base.human.recruitments) if recruitment_events is None else recruitment_events
    per_event = [f"recruitment{i}_{name}" for i in range(events) for name in RECRUITMENT_OUTPUTS]
    return (FAILED, SURVIVED, *RUN_OUTPUTS, *per_event)


def values(summary: pd.DataFrame, name: str) -> pd.Series:
    """The output ``name`` per run, as floats (``failed``/``survived`` as 0 and 1)."""
    if name == FAILED:
        return (~summary[SURVIVED].astype(bool)).astype(float)
    if name == SURVIVED:
        return summary[SURVIVED].astype(bool).astype(float)
    return summary[name].astype(float)


def label(name: str) -> str:
    """A heading for an output: P(fail), minimum system energy, ... (the column name otherwise)."""
    return LABELS.get(name, name.replace("_", " "))
