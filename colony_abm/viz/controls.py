"""The page's model parameters, and the model Mesa builds from them.

SolaraViz re-creates the model on Reset as ``type(model)(**parameters)``.
Its own parameters card holds only the seed; the robot count, the mechanism
and the chosen mechanism's numeric parameters live in a :class:`Choices`
object, passed as a fixed parameter, which the page's card edits (so that
the card lists only the chosen mechanism's parameters, with their values)
and which :class:`ViewedColony` reads when it is built. A mechanism
parameter is keyed ``"<mechanism>.<parameter>"`` for a direct call;
only those of the chosen mechanism are used.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from colony_abm.config import Scenario
from colony_abm.core.model import ColonyModel
from colony_abm.core.recording import Snapshot
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms import registry
from colony_abm.viz import pacing


class ViewedColony(ColonyModel):
    """A ColonyModel built from the page's controls, safe to step and read from two threads.

    The page steps the model in a worker thread while a button may recruit
    and the drawing code reads it: :meth:`step`, :meth:`recruit_now` and
    :meth:`view` hold one lock, so a picture never mixes two steps.
    """

    def __init__(self, scenario: Scenario, N: int | None = None, seed: int | str = 0,
                 mechanism: str | None = None, render_lock: pacing.RenderLock | None = None,
                 choices: Choices | None = None, **kwargs: float) -> None:
        # Mesa's parameter check accepts extra keywords only under the name "kwargs".
        self.lock = threading.RLock()
        self.render_lock = render_lock
        if choices is not None:
            N, mechanism, kwargs = choices.N, choices.mechanism, choices.keyed()
        super().__init__(scenario.replace(overrides(scenario, N, mechanism, kwargs)), seed=_seed(seed))

    def step(self) -> None:
        """One step (see :meth:`ColonyModel.step`), under the lock, once no other thread renders the page.

        See :mod:`colony_abm.viz.pacing`: without the wait, a click while playing can stall the page.
        """
        pacing.wait_for_render(self.render_lock)
        with self.lock:
            super().step()

    def recruit_now(self, count: int, choice: str = "random", ids: list[int] | None = None):
        """A live recruitment at the next step (see :meth:`ColonyModel.recruit_now`), under the lock."""
        with self.lock:
            return super().recruit_now(count, choice, ids)

    def view(self) -> tuple[Snapshot, pd.DataFrame, list[float]]:
        """What the page draws: the arena now, the timeseries so far, the recruitment instants."""
        with self.lock:
            recruits = self.log.times("recruit")
            return self.snapshot(), self.recorder.frame(), recruits


def _seed(value: int | str) -> int:
    try:
        seed = int(str(value).strip())
    except ValueError:
        raise ScenarioError(f"seed: must be a non-negative integer, got {value!r}") from None
    if seed < 0:
        raise ScenarioError(f"seed: must be a non-negative integer, got {seed}")
    return seed


def overrides(scenario: Scenario, N: int | None, mechanism: str | None,
              params: dict[str, float]) -> dict[str, Any]:
    """Scenario overrides for robot count ``N`` and ``mechanism`` with the page's ``params``."""
    out: dict[str, Any] = {}
    if N is not None:
        out["robots.count"] = int(N)
    name = mechanism or scenario.mechanism.name
    chosen = dict(scenario.mechanism.params) if name == scenario.mechanism.name else {}
    prefix = f"{name}."
    chosen.update({k.removeprefix(prefix): v for k, v in params.items() if k.startswith(prefix)})
    out["mechanism.name"] = name
    out["mechanism.params"] = nested(chosen, scenario.tasks.names) if len(scenario.tasks.names) > 1 else chosen
    return out


def nested(params: dict[str, Any], tasks: Sequence[str]) -> dict[str, Any]:
    """A multi-task mechanism's parameters with the flat ``"<task>.<key>"`` values folded into its ``tasks`` list.

    The list keeps the colony's task order; a task's given entries are kept
    unless a flat value replaces them. Without either, the mechanism's defaults stand.
    """
    flat = {k: v for k, v in params.items() if "." in k}
    out = {k: v for k, v in params.items() if k not in flat}
    if not flat and "tasks" not in params:
        return out
    given = {entry.get("name"): entry for entry in params.get("tasks", [])}
    entries = []
    for task in tasks:
        entry = {**given.get(task, {}), "name": task}
        entry.update({k.split(".", 1)[1]: v for k, v in flat.items() if k.split(".", 1)[0] == task})
        entries.append(entry)
    out["tasks"] = entries
    return out


def numeric_parameters(name: str) -> dict[str, float]:
    """The numeric parameters of mechanism ``name`` under their scenario names, with defaults.

    Parameters whose default is not finite (NaN: "derived unless given") get no slider.
    """
    return _numeric_fields(registry.build(name, {}))


def task_parameters(name: str, params: Mapping[str, Any] | None = None) -> dict[str, float]:
    """The numeric parameters of multi-task mechanism ``name``: its own, then each task's as ``"<task>.<key>"``.

    Read from the mechanism built with ``params`` (its defaults when None).
    """
    mechanism = registry.build_tasks(name, params or {})
    out = _numeric_fields(mechanism)
    for task in mechanism.tasks:
        out.update({f"{task.name}.{k}": v for k, v in _numeric_fields(task).items()})
    return out


def _numeric_fields(section: Any) -> dict[str, float]:
    """A section's finite numeric fields (not booleans) under their scenario keys.

    The key is the class's alias for the field (``aliases``: ``lambda`` for ``lam``), else the
    field's own ``key``, else its name.
    """
    reverse = {v: k for k, v in getattr(type(section), "aliases", {}).items()}
    out = {}
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            out[reverse.get(f.name) or f.metadata.get("key") or f.name] = value
    return out


@dataclass
class Choices:
    """What the page's card has chosen: robots N, the mechanism, and every mechanism's parameter values.

    A mechanism's values start at its defaults (the scenario's, for the
    scenario's mechanism) and are kept when another is chosen and back.
    """

    N: int
    mechanism: str
    params: dict[str, dict[str, float]] = field(default_factory=dict)
    floor: int = 1  # the fewest robots N may be: those the scenario's recruitments take
    tasks: tuple[str, ...] = ("forage",)  # the colony's tasks: several offer the multi-task mechanisms

    @classmethod
    def of(cls, scenario: Scenario) -> Choices:
        """The scenario's own values."""
        tasks = tuple(scenario.tasks.names)
        params = {}
        for name in _mechanisms(tasks):
            own = name == scenario.mechanism.name
            if len(tasks) > 1:
                values = task_parameters(name, scenario.mechanism.params if own else None)
            else:
                values = numeric_parameters(name)
                if own:
                    values.update({k: v for k, v in scenario.mechanism.params.items() if k in values})
            params[name] = {k: float(v) for k, v in values.items()}
        floor = max(1, sum(r.count for r in scenario.human.recruitments))
        return cls(scenario.robots.count, scenario.mechanism.name, params, floor, tasks)

    @property
    def mechanisms(self) -> list[str]:
        """The mechanisms the card offers: the multi-task ones for a colony of several tasks."""
        return _mechanisms(self.tasks)

    def defaults(self, name: str) -> dict[str, float]:
        """Mechanism ``name``'s default numeric parameters, keyed as in ``params``."""
        return task_parameters(name) if len(self.tasks) > 1 else numeric_parameters(name)

    def keyed(self) -> dict[str, float]:
        """The chosen mechanism's values keyed ``"<mechanism>.<parameter>"`` (see :func:`overrides`)."""
        return {f"{self.mechanism}.{k}": v for k, v in self.params.get(self.mechanism, {}).items()}

    def n_range(self) -> tuple[int, int]:
        """The robot count slider's range."""
        return self.floor, max(48, 2 * self.N)


def _mechanisms(tasks: Sequence[str]) -> list[str]:
    return registry.task_names() if len(tasks) > 1 else registry.names()


def slider_range(value: float) -> tuple[float, float, float]:
    """A parameter slider's (min, max, step): 0 to a round number about 4 x the default."""
    top = _nice_ceiling(4.0 * abs(value)) if value else 1.0
    return 0.0, top, top / 100


def model_params(scenario: Scenario, seed: int = 0, render_lock: pacing.RenderLock | None = None,
                 choices: Choices | None = None) -> dict[str, Any]:
    """SolaraViz ``model_params``: the fixed scenario, render lock and choices, then the seed's input."""
    return {
        "scenario": scenario,
        "render_lock": render_lock,
        "choices": choices or Choices.of(scenario),
        "seed": {"type": "InputText", "label": "seed", "value": str(seed)},
    }


def initial_kwargs(params: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments the page's first model is built with (the inputs' start values)."""
    return {k: v["value"] if isinstance(v, dict) and "type" in v else v for k, v in params.items()}


def _nice_ceiling(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 times a power of ten that is >= x."""
    power = 10.0 ** math.floor(math.log10(x))
    return next(m * power for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * power >= x - 1e-12)
