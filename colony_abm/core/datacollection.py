"""Mesa's DataCollector with the colony: the run's own records read as one, or a user's collected every step.

- :class:`Records` is every model's ``datacollector`` unless one is given: the
  timeseries the recorder writes anyway (typed rows, one per step), read in
  Mesa's shape when asked (``model_vars``, ``get_model_vars_dataframe``). It
  adds nothing to a step, and it is what ``mesa.batch_run`` reads.
- A ``mesa.DataCollector`` given to the model (``ColonyModel(...,
  datacollector=DataCollector(model_reporters=..., agent_reporters=...))``) is
  collected by a SimPy process after the events of every step, t = 0 included,
  whether the model is driven by ``step()`` or ``run()``. Its rows are keyed by
  the step of the clock (Mesa keys them by ``model.steps``, its count of
  ``step()`` calls, which ``run()`` does not advance). It costs what Mesa's
  collection costs (a deep copy of every value at every step), so only a model
  given one pays for it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import pandas as pd

from colony_abm.core.clock.processes import COLLECT, Alarm
from colony_abm.errors import ColonyError

if TYPE_CHECKING:
    from collections.abc import Generator

    import mesa
    from simpy.events import Event

    from colony_abm.core.model import ColonyModel


class Records:
    """A model's timeseries in the shape ``mesa.DataCollector`` gives (model variables only).

    ``model_vars[column][k]`` is the column's value at step k, so it needs every
    row kept (``recording.every = 1``). Per-robot records are the events table
    (``colony_abm.runs.simulation.collect``), not agent variables.
    """

    def __init__(self, model: ColonyModel) -> None:
        self._model = model
        self.agent_reporters: dict[str, Any] = {}  # what mesa.batch_run reads besides model_vars: no agent rows
        self._agent_records: dict[int, list] = {}

    def get_model_vars_dataframe(self) -> pd.DataFrame:
        """The timeseries so far, one row per step (its columns: docs/running.md)."""
        if self._model.recorder.every != 1:
            raise ColonyError("datacollector: its rows are steps, so it needs recording.every = 1 "
                              f"(the run keeps every {self._model.recorder.every}-th); "
                              "read model.recorder.frame() instead")
        return self._model.recorder.frame()

    @property
    def model_vars(self) -> dict[str, list]:
        """Each timeseries column as a list, entry k at step k (as a DataCollector's model reporters)."""
        frame = self.get_model_vars_dataframe()
        return {name: frame[name].tolist() for name in frame.columns}


def collecting(model: ColonyModel, collector: mesa.DataCollector) -> Generator[Event, None, None]:
    """Collect ``collector`` after each step's events, its rows keyed by the step (t = 0 included)."""
    alarm, dt = Alarm(model.env), model.dt
    for k in range(model.n_steps):
        yield alarm.at(k * dt, COLLECT)
        calls, model.steps = model.steps, k  # Mesa keys agent rows by model.steps: give it the step
        try:
            collector.collect(model)
        finally:
            model.steps = calls
