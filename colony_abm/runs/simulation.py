"""Running one replicate and what it gives back: two tidy tables and a summary."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd

from colony_abm.config import Scenario, load
from colony_abm.core.model import ColonyModel
from colony_abm.core.recording import EVENT_KINDS, STATE_NAMES, EventColumns, EventLog, Recorder, Snapshot
from colony_abm.core.world.switching import ACTIVE
from colony_abm.fields import check_seed
from colony_abm.mechanisms.contract import Mechanism
from colony_abm.runtime import memo
from colony_abm.runtime.versions import versions
from colony_abm.theory import attribution
from colony_abm.theory import regimes as theory

ACTIVE_NAMES = tuple(s.label for s in ACTIVE)
_DELIVERY, _RECRUIT = EVENT_KINDS.index("delivery"), EVENT_KINDS.index("recruit")

TRANSITION_KINDS = ("draft", "pickup", "deliver_idle", "deliver_forage")
# lookup tables on the categorical codes (np.isin sorts its arguments: ten times slower here)
_IS_TRANSITION = np.isin(np.arange(len(EVENT_KINDS)), [EVENT_KINDS.index(kind) for kind in TRANSITION_KINDS])
_IS_ACTIVE = np.isin(np.arange(len(STATE_NAMES)), [STATE_NAMES.index(name) for name in ACTIVE_NAMES])
CHECK_ROBOT_STEPS = 200_000  # a run longer than this (steps x robots) returns to Python every stride
MAX_STRIDE = 500  # steps between two returns at most


@dataclass(frozen=True)
class RunRecords:
    """What a finished run recorded, from which its two tables are built (``timeseries``: whether it keeps its rows)."""

    recorder: Recorder
    log: EventLog
    timeseries: bool = True


@dataclass(eq=False)
class RunResult:
    """One run: the resolved scenario, its seed, the outcome, and the two tables, each built when first read.

    A batch that keeps only the summaries never builds them (``records``: what they are built from).
    """

    scenario: Scenario
    seed: int
    summary: dict[str, Any]
    snapshots: list[Snapshot] = field(default_factory=list)
    records: RunRecords | None = field(default=None, repr=False)

    @cached_property
    def timeseries(self) -> pd.DataFrame:
        """One row per recorded step (no rows when ``recording.timeseries`` is off)."""
        assert self.records is not None
        frame = self.records.recorder.frame()
        return frame if self.records.timeseries else frame.iloc[0:0]

    @cached_property
    def events(self) -> pd.DataFrame:
        """One row per event, in the order they happened."""
        assert self.records is not None
        return self.records.log.frame()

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
            from colony_abm.runs import figures as fig

            fig.write_run_figures(self, folder)
        return folder


def run(scenario: str | Path | Scenario | dict = "paper", seed: int = 0,
        overrides: Mapping[str, Any] | Iterable[tuple[str, Any]] | None = None,
        mechanism: Mechanism | None = None, progress: Callable[[int], None] | None = None) -> RunResult:
    """Simulate one replicate of ``scenario`` with ``seed``.

    ``scenario`` is a preset name, a TOML path, a mapping or a Scenario;
    ``seed`` a non-negative integer; ``overrides`` dotted keys, as a mapping
    (``{"arena.radius": 40}``) or (key, value) pairs (``[("arena.radius", 40)]``);
    ``progress`` is told the steps done, every few hundred steps (a long run
    returns to Python as often whether or not it is given, so that Ctrl-C and
    SIGTERM stop it within a second or so: :func:`checkpoints`);
    ``mechanism`` an instance to run instead of the scenario's (e.g.
    ``MonotoneUtility(function=my_f)``): the result's scenario describes it.
    """
    return collect(simulated(scenario, seed, overrides, mechanism, progress))


def simulated(scenario: str | Path | Scenario | dict = "paper", seed: int = 0,
              overrides: Mapping[str, Any] | Iterable[tuple[str, Any]] | None = None,
              mechanism: Mechanism | None = None, progress: Callable[[int], None] | None = None) -> ColonyModel:
    """The finished model of :func:`run`'s replicate (its arguments), before anything is collected."""
    seed = check_seed(seed)
    resolved = load(scenario, overrides)
    model = ColonyModel(resolved, seed=seed, mechanism=mechanism)
    stride = checkpoint_stride(resolved.robots.count)
    if progress is not None or resolved.time.steps * resolved.robots.count > CHECK_ROBOT_STEPS:
        model.env.process(checkpoints(model, stride, progress))
    model.run()
    return model


def checkpoint_stride(robots: int) -> int:
    """Steps between two returns to Python of a long run: at most :data:`CHECK_ROBOT_STEPS` robot-steps and
    :data:`MAX_STRIDE` steps."""
    return max(1, min(MAX_STRIDE, CHECK_ROBOT_STEPS // max(robots, 1)))


def checkpoints(model: ColonyModel, stride: int, progress: Callable[[int], None] | None):
    """A SimPy process that wakes between steps every ``stride`` steps, and reports the steps done.

    The compiled kernel never starts a step at or after SimPy's next event, so
    it returns to Python there: a SIGINT or SIGTERM is then raised (the stop
    waits at most one stride, not the whole run), and ``progress`` is told. It
    wakes half a step before a step's instant, where nothing of the model is
    scheduled, and changes nothing: the run is the same, bit for bit.
    """
    env, dt = model.env, model.dt
    for k in range(stride, model.n_steps, stride):
        yield env.timeout(max((k - 0.5) * dt - env.now, 0.0))
        if progress is not None:
            progress(k)


def collect(model: ColonyModel) -> RunResult:
    """The result of a finished model run: its summary now, its tables when first read."""
    summary = summarise(model, model.recorder.columns(), model.log.columns())
    return RunResult(model.scenario, int(cast(int, model.seed)), summary, model.snapshots,
                     RunRecords(model.recorder, model.log, model.scenario.recording.timeseries))


@dataclass(frozen=True)
class Essentials:
    """The three summary figures a tuning stage reads (viability, calibration), equal to the summary's."""

    survived: bool
    failure_time: float | None
    mean_n_active: float


def essentials(scenario: Scenario, seed: int) -> Essentials:
    """:func:`run`'s ``survived``, ``failure_time`` and ``mean_n_active`` for ``scenario`` and ``seed``, alone.

    The rule: the same values as the whole summary's (the same run, the same time-mean of the same
    column), without what only the rest of the summary needs (the recorder's derived columns such as
    n*, the events' columns, the theory's columns and attribution, the tables).
    """
    model = simulated(scenario, seed)
    return Essentials(model.failure_time is None, model.failure_time,
                      _mean(np.asarray(model.recorder.active(), dtype=np.float64)))


def summarise(model: ColonyModel, ts: Mapping[str, np.ndarray], events: EventColumns) -> dict[str, Any]:
    """The outcome of a run: survival, energy and allocation figures.

    ``failure_time`` is None for a colony that survived; ``recruited`` counts
    the robots the human took and ``recruited_active`` those of them that were
    foraging or returning. For recruitment i, ``recruitment{i}_time`` is the
    step at which it happened, and the ``before``/``after`` figures split the
    run there (after includes that step). Unless the information model is
    ``broadcast``, ``mean_<column>`` is the time-mean of each belief column
    (``mean_belief_n_error``, ..., ``mean_graph_mean_degree``). ``ts`` and ``events`` are the
    run's records as arrays (:meth:`Recorder.columns`, :meth:`EventLog.columns`): no table is built.
    """
    kinds = events.kind
    amount = events.amount
    is_delivery = kinds == _DELIVERY
    is_recruit = kinds == _RECRUIT
    t = ts["t"]
    columns = {name: np.asarray(ts[name], dtype=np.float64) for name in ("system_energy", "n_active", "n_star")}
    out: dict[str, Any] = {
        "survived": model.failure_time is None,
        "t_end": float(model.t_end),
        "failure_time": model.failure_time,
        "deliveries": int(np.count_nonzero(is_delivery)),
        "energy_delivered": float(amount[is_delivery].sum()),
        "robot_energy_spent": float(model.scenario.robots.cost_per_metre * model.swarm.distance.sum()),
        "switches": int(np.count_nonzero(_IS_TRANSITION[kinds])),
        "min_system_energy": _min(columns["system_energy"]),
        "mean_system_energy": _mean(columns["system_energy"]),
        "mean_n_active": _mean(columns["n_active"]),
        "mean_n_star": _mean(columns["n_star"]),
        "separation_unresolved_steps": int(model.unresolved_steps),
        "recruited": int(np.count_nonzero(is_recruit)),
        "recruited_active": int(np.count_nonzero(_IS_ACTIVE[events.from_state[is_recruit]])),
        "cost_start_correlation": cost_start_correlation(model.swarm.cost, events),
    }
    states = attribution.counts_of(events.t, kinds, events.from_state, model.scenario.robots.count)
    if model.tasks is None:
        out.update(_theory_columns(model, events, is_recruit, is_delivery, states))
    else:
        out.update(_task_columns(model, ts))
    if model.beliefs is not None:  # an information model: its columns' time-means (a broadcast run has none)
        out.update(_belief_columns(ts, model.beliefs.columns))
    out["forage_robot_seconds"] = states.robot_seconds("active", 0.0, model.t_end)
    out["effort_per_energy"] = attribution.effort_per_energy(out["robot_energy_spent"], out["energy_delivered"])
    for i, rec in enumerate(model.recruitments):
        cut = model.time_of(model.step_at(rec.time))
        out[f"recruitment{i}_time"] = float(cut)
        out[f"recruitment{i}_after_forage_robot_seconds"] = states.robot_seconds("active", cut, model.t_end)
        split = int(np.searchsorted(t, cut))  # the rows' times increase: those before cut are the first
        for label, rows in (("before", slice(0, split)), ("after", slice(split, None))):
            energy = columns["system_energy"][rows]
            out[f"recruitment{i}_{label}_mean_system_energy"] = _mean(energy)
            out[f"recruitment{i}_{label}_min_system_energy"] = _min(energy)
            out[f"recruitment{i}_{label}_mean_n_active"] = _mean(columns["n_active"][rows])
            out[f"recruitment{i}_{label}_mean_n_star"] = _mean(columns["n_star"][rows])
    return out


THEORY_ROBOTS = 100  # the largest colony whose summary measures the capacity limit (see _theory_columns)


def _theory_columns(model: ColonyModel, events: EventColumns, is_recruit: np.ndarray, is_delivery: np.ndarray,
                    states: attribution.Counts) -> dict[str, Any]:
    """``failure_kind`` (colony_abm.theory.attribution) and the theory's regime for the run's mechanism.

    The regime needs the capacity limit, measured by simulating teams among the colony's own robots
    (colony_abm.theory.capacity): for a colony of more than ``THEORY_ROBOTS`` robots that would take
    minutes to hours, so its summary leaves the regime's columns out and attributes a failure without
    the capacity limit (no ``capacity`` or ``congestion`` kind; ``game --cascade`` still measures it
    when asked). What does not depend on the seed (the regime, the capacity, the columns of a colony
    that survived) is :func:`_seed_free_theory`'s, once per scenario and mechanism.
    """
    fixed = _seed_free_theory(model.scenario, model.mechanism)
    if model.failure_time is None:  # attribution.SURVIVED, rule 1's verdict: nothing of the run is read
        return fixed.survived
    scenario, regime, cap = model.scenario, fixed.regime, fixed.cap
    times = events.t
    takes = times[is_recruit]
    last = model.step_at(model.t_end)
    verdict = attribution.attribute(
        failure_time=model.failure_time,
        scheduled_removal=any(r.count > 0 for r in model.recruitments),
        first_take=float(takes[0]) if takes.size else None,
        present_at_failure=model.n_present, capacity_limit=regime.capacity_limit if regime else 0,
        energy=np.asarray(model.energy_trace[: last + 1]), dt=model.dt,
        floor=attribution.WINDOW_SHARE * scenario.energy.capacity,
        trip_time=cap.fresh_trip_time if cap else math.nan, states=states,
        enough=cap.needed(fresh=True) if cap else math.inf, deliveries=times[is_delivery],
        source_energy=scenario.sources.energy, loss=scenario.energy.trickle_loss, held=float(model.colony.level),
        capacity=scenario.energy.capacity)
    return _verdict_columns(fixed, verdict)


@dataclass(frozen=True)
class SeedFreeTheory:
    """A scenario's theory for its summary, the same for every seed: the regime, the capacity, the parameters'
    label, and the whole theory columns of a run that survived (``survived``: read only)."""

    params: str
    regime: theory.CascadeRegime | None
    cap: Any
    survived: dict[str, Any]


_SEED_FREE: dict[int, tuple[Scenario, tuple[Any, SeedFreeTheory]]] = {}


def _seed_free_theory(scenario: Scenario, mechanism: Any) -> SeedFreeTheory:
    """:class:`SeedFreeTheory` of ``scenario`` run by ``mechanism``, remembered for this very scenario object and
    mechanism instance (another instance is computed anew, as before)."""
    known, fixed = memo.by_identity(_SEED_FREE, scenario, lambda: (mechanism, _seed_free_of(scenario, mechanism)))
    return fixed if known is mechanism else _seed_free_of(scenario, mechanism)


def _seed_free_of(scenario: Scenario, mechanism: Any) -> SeedFreeTheory:
    measured = scenario.robots.count <= THEORY_ROBOTS
    regime = theory.regime_for(scenario, mechanism) if measured else None
    cap = theory.capacity(scenario) if measured else None
    params = scenario.mechanism.params
    label = ", ".join(f"{k}={v}" for k, v in sorted(params.items())) or "defaults"
    fixed = SeedFreeTheory(label, regime, cap, {})
    fixed.survived.update(_verdict_columns(fixed, attribution.SURVIVED))
    return fixed


def _verdict_columns(fixed: SeedFreeTheory, verdict: attribution.Attribution) -> dict[str, Any]:
    """The theory columns of a run judged ``verdict``, in the summary's order."""
    out = {"mechanism_params": fixed.params, "failure_kind": verdict.kind,
           "descent_mean_idle": verdict.descent_mean_idle, "descent_mean_active": verdict.descent_mean_active,
           **verdict.columns()}
    regime = fixed.regime
    if regime is not None:
        out.update(cascade_possible=bool(regime.possible), dominance_theta=float(regime.dominance_theta),
                   capacity_limit=int(regime.capacity_limit))
    return out


def _belief_columns(ts: Mapping[str, np.ndarray], columns: tuple[str, ...]) -> dict[str, float]:
    """``mean_<column>``: the time-mean over the recorded rows of each belief and graph column.

    The beliefs' mean error and spread about n and theta; for ``local``, the
    graph's components and mean degree (core.information's columns).
    """
    return {f"mean_{name}": _mean(np.asarray(ts[name], dtype=np.float64)) for name in columns}


def _task_columns(model: ColonyModel, ts: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """A colony of several tasks: which task failed (None: none did), survival, mean signal and robots per task.

    ``survived_<task>`` is False for the task whose failure ended the run (the
    run ends at the first failure: every other task survived to ``t_end``).
    The single-task theory's columns (regime, failure kind) are not given.
    """
    out: dict[str, Any] = {"failed_task": model.failed_task}
    for name in model.scenario.tasks.names:
        out[f"survived_{name}"] = model.failed_task != name
        for column in ("theta", "n_task", "n_star"):
            out[f"mean_{column}_{name}"] = _mean(np.asarray(ts[f"{column}_{name}"], dtype=np.float64))
    return out


def cost_start_correlation(cost: np.ndarray, events: EventColumns) -> float:
    """Spearman correlation of each robot's cost with when it first started foraging (Remark 4).

    A robot that never foraged ranks last. NaN when all robots cost the same.
    """
    if cost.max() - cost.min() == 0:  # np.ptp, without its wrapper
        return math.nan
    from scipy.stats import spearmanr  # at first use: a colony of equal costs never loads scipy.stats

    drafts = events.kind == EVENT_KINDS.index("draft")
    start = np.full(cost.size, np.inf)
    np.minimum.at(start, events.robot[drafts], events.t[drafts])  # each robot's first draft
    return float(spearmanr(cost, np.where(np.isinf(start), np.nanmax(np.r_[start[np.isfinite(start)], 0]) + 1,
                                          start))[0])


_ADD, _LEAST = np.add.reduce, np.minimum.reduce  # what ndarray.sum() and .min() call, for a whole 1-D array


def _mean(values: np.ndarray) -> float:
    """The mean of the non-NaN values (NaN if none), as pandas' mean.

    A sum that is not NaN has no NaN in it: then the mean is that sum over the count, as NumPy's mean
    divides its own sum (the same pairwise sum, the same division).
    """
    total = float(_ADD(values))  # values.sum() without its Python wrapper: the same reduction
    if values.size and not math.isnan(total):
        return total / values.size
    values = values[~np.isnan(values)]
    return float(values.mean()) if values.size else math.nan


def _min(values: np.ndarray) -> float:
    """The least of the non-NaN values (NaN if none)."""
    least = float(_LEAST(values)) if values.size else math.nan  # values.min() without its wrapper
    if not math.isnan(least):  # NumPy's min is NaN when any value is
        return least
    values = values[~np.isnan(values)]
    return float(values.min()) if values.size else math.nan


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
