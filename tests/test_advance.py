"""Event-driven time: the compiled stretches between events are the same run as one step at a time."""

from __future__ import annotations

import ast
import ctypes
import inspect
import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from colony_abm.core.clock import advance
from colony_abm.core.clock.processes import SAMPLE, At
from colony_abm.core.model import ColonyModel
from colony_abm.core.world import draws
from colony_abm.mechanisms import compiled, registry
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.mechanisms.no_feedback import NoFeedback
from colony_abm.mechanisms.utilities import MonotoneUtility
from colony_abm.runs.simulation import collect


def test_compiled_draws_are_the_generator_s_own_in_its_order():
    ours, numpy = np.random.default_rng(11), np.random.default_rng(11)
    block = np.empty((2, 7))
    draws.fill(draws.source(ours), block)
    assert np.array_equal(block, numpy.random((2, 7)))
    # Python's draws and the kernel's share one stream: they interleave as if all were Python's
    assert ours.standard_normal(3).tolist() == numpy.standard_normal(3).tolist()
    assert draws.uniform(draws.source(ours)) == numpy.random()


def test_the_draws_addresses_are_the_generator_s_ctypes_interface_s():
    rng = np.random.default_rng(5)
    bits = draws.source(rng).tolist()
    interface = rng.bit_generator.ctypes
    assert bits[0] == ctypes.cast(interface.next_double, ctypes.c_void_p).value
    assert bits[1] == interface.state_address
    assert bits[3] == interface.bit_generator.value
    assert bits != draws.source(np.random.default_rng(5)).tolist()  # another generator: its own state


def test_compiled_normals_are_the_generator_s_standard_normals_between_its_uniforms():
    ours, numpy = np.random.default_rng(3), np.random.default_rng(3)
    bits = draws.source(ours)
    assert draws.has_normal(bits)
    mixed = [draws.normal(bits) if i % 3 else draws.uniform(bits) for i in range(3000)]
    assert mixed == [numpy.standard_normal() if i % 3 else numpy.random() for i in range(3000)]
    assert ours.standard_normal(2).tolist() == numpy.standard_normal(2).tolist()


def test_a_pcg64_generator_s_uniforms_are_computed_in_line_other_bit_generators_call_numpy():
    assert draws.inline_matches()
    assert draws.source(np.random.default_rng(2))[4] == 1
    for kind in (np.random.Philox, np.random.MT19937, np.random.PCG64DXSM):
        ours, numpy = np.random.Generator(kind(9)), np.random.Generator(kind(9))
        bits = draws.source(ours)
        assert bits[4] == 0
        assert [draws.uniform(bits) for _ in range(50)] == numpy.random(50).tolist()


@pytest.mark.parametrize("seed", [0, 1, 2**64 - 1, 12345678901234567890])
def test_the_in_line_pcg64_uniform_is_numpy_s_value_and_leaves_numpy_s_state(seed):
    ours, numpy = np.random.default_rng(seed), np.random.default_rng(seed)
    block = np.empty((3, 4001))  # enough draws for every rotation of the output
    draws.fill(draws.source(ours), block)
    assert block.tobytes() == numpy.random((3, 4001)).tobytes()
    assert ours.bit_generator.state == numpy.bit_generator.state
    assert ours.integers(2**62, size=3).tolist() == numpy.integers(2**62, size=3).tolist()


THETAS = [-0.5, 0.0, 0.1, 0.27, 0.5, 0.60, 0.7499, 0.75, 0.76, 1.0, 1.3, *np.linspace(0.2, 0.9, 301).tolist()]


@pytest.mark.parametrize("mechanism", [
    NegativeFeedback(), NegativeFeedback(log_of_negative=True), NegativeFeedback(cost=0.8, kappa=0.1, lam=2.0),
    NegativeFeedback(lam=0.0), NoFeedback(), NoFeedback(cost=1.2, kappa=0.3),
    registry.build("positive_feedback", {}), registry.build("positive_feedback", {"sigma": 0.0}),
    registry.build("positive_feedback_best_response", {"gamma": 0.2, "sigma": 0.3}),
    registry.build("monotone_utility", {}), registry.build("monotone_utility", {"form": "log", "lam": 0.7}),
    registry.build("monotone_utility", {"form": "linear", "lam": 0.1}),
], ids=repr)
def test_a_compiled_rule_is_the_mechanism_s_probability_bit_for_bit(mechanism):
    code, params = compiled.rule_of(mechanism)
    assert code != compiled.NONE
    for n_present, theta in itertools.product([1, 6, 12, 40], THETAS):
        for n in range(n_present + 1):
            assert compiled.probability(code, params, n, theta, n_present) == mechanism.probability(n, theta,
                                                                                                     n_present)


def test_only_the_exact_classes_have_a_compiled_rule():
    class Tuned(NegativeFeedback):  # a subclass may change the probability: only Python can answer
        def probability(self, n, theta, n_present, cost=None):
            return 0.5

    assert compiled.rule_of(Tuned())[0] == compiled.NONE
    own = MonotoneUtility(function=lambda n: 1.0 / (n + 1.0))  # a Python function: only Python can call it
    assert compiled.rule_of(own)[0] == compiled.NONE
    assert compiled.rule_of(registry.build("monotone_utility", {}))[0] == compiled.MONOTONE


def tables(model: ColonyModel) -> tuple[pd.DataFrame, pd.DataFrame]:
    result = collect(model)
    return result.timeseries, result.events


def one_step_at_a_time(model: ColonyModel) -> ColonyModel:
    """A process with an event at every step's SAMPLE: the kernel may then take no step on its own."""
    def every_step():
        for k in range(model.n_steps):
            yield At(model.env, model.time_of(k), SAMPLE)

    model.env.process(every_step())
    return model


@pytest.mark.parametrize("name", registry.names())
def test_every_mechanism_s_run_is_the_same_in_stretches_as_one_step_at_a_time(short, name):
    scenario = short.replace({"mechanism.name": name})
    fast, slow = ColonyModel(scenario, seed=4), one_step_at_a_time(ColonyModel(scenario, seed=4))
    fast.run()
    slow.run()
    for ours, theirs in zip(tables(fast), tables(slow), strict=True):
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
    assert fast.unresolved_steps == slow.unresolved_steps
    assert [s.t for s in fast.snapshots] == [s.t for s in slow.snapshots] == [100.0, 151.0]


@pytest.mark.parametrize("overrides", [
    {"observation.theta_noise": 0.05},  # Python decides when someone is idle
    {"timing.draft_moves": "same_step", "timing.delivery": "on_entry", "timing.redecision": "after_delivery"},
    {"sources.replacement": "new_place", "sources.replacement_delay": 7.0},  # restorations are SimPy's
    {"recording.every": 7},
], ids=lambda o: ",".join(o))
def test_the_stretches_keep_every_setting_s_order_of_events(short, overrides):
    scenario = short.replace(overrides)
    fast, slow = ColonyModel(scenario, seed=2), one_step_at_a_time(ColonyModel(scenario, seed=2))
    fast.run()
    slow.run()
    for ours, theirs in zip(tables(fast), tables(slow), strict=True):
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)


def test_a_failing_colony_fails_at_the_same_step_and_phase_in_stretches(short):
    scenario = short.replace({"energy.initial": 3.0})
    fast, slow = ColonyModel(scenario, seed=1), one_step_at_a_time(ColonyModel(scenario, seed=1))
    fast.run()
    slow.run()
    assert fast.failure_time is not None and fast.failure_time == slow.failure_time
    for ours, theirs in zip(tables(fast), tables(slow), strict=True):
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)


def _kernel_calls(scenario, monkeypatch) -> tuple[ColonyModel, list]:
    """A run of ``scenario`` (seed 0) and the step index of each call of the kernel from Python."""
    model = ColonyModel(scenario, seed=0)
    calls = []
    real = advance.run

    def counted(*args):
        calls.append(args[0])
        return real(*args)

    monkeypatch.setattr(advance, "run", counted)
    model.run()
    return model, calls


def test_simpy_sees_the_instants_that_matter_not_every_step(paper, monkeypatch):
    model, calls = _kernel_calls(paper, monkeypatch)
    events = len(model.log.frame())
    assert model.n_steps == 1800
    assert len(calls) < 2 * events < model.n_steps / 3  # a few calls per event, not one per step


def test_the_kernel_s_own_drafts_pick_ups_and_deliveries_are_no_return_to_python(paper, monkeypatch):
    model, calls = _kernel_calls(paper, monkeypatch)
    kinds = model.log.frame()["kind"]
    drafts, pickups, deliveries = ((kinds == kind).sum() for kind in ("draft", "pickup", "delivery"))
    assert drafts > 20 and pickups > 20 and deliveries > 20
    # the instants Python sees: the two snapshots, the recruitment and the horizon
    assert len(calls) <= len(model.snapshots) + 2


@pytest.mark.parametrize("name", ["negative_feedback", "no_feedback", "positive_feedback",
                                  "positive_feedback_best_response", "response_threshold", "monotone_utility"])
def test_the_compiled_decisions_are_the_ones_python_makes(short, name, monkeypatch):
    scenario = short.replace({"mechanism.name": name})
    compiled_run = ColonyModel(scenario, seed=6)
    compiled_run.run()
    monkeypatch.setattr(compiled, "rule_of", lambda mechanism: (compiled.NONE, np.zeros(0)))
    monkeypatch.setattr(compiled, "thresholds_of", lambda mechanism: False)
    asked = ColonyModel(scenario, seed=6)  # the kernel now stops at every decision and asks the mechanism
    asked.run()
    assert advance.Kernel(asked).decides is False
    for ours, theirs in zip(tables(compiled_run), tables(asked), strict=True):
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)


CLOCK = Path(advance.__file__).parent
# what the clock may touch of its tools (never of the model): an event's outcome, set where SimPy's own
# succeed() sets it (Clock.fire), and the value of a struct Numba's code generation builds (lending.lent)
TOOLS = {"_ok", "_value", "_getvalue"}


def private_reads(path: Path) -> list[str]:
    """Every private attribute a module reads or writes on anything but ``self`` (``getattr`` with a name too)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            if not (isinstance(node.value, ast.Name) and node.value.id == "self") and node.attr not in TOOLS:
                found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
        elif isinstance(node, ast.Call) and ast.unparse(node.func) in ("getattr", "setattr"):
            name = node.args[1] if len(node.args) > 1 else None
            if isinstance(name, ast.Constant) and str(name.value).startswith("_"):
                found.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
    return found


def test_the_clock_reads_no_private_attribute_of_the_model_or_its_parts():
    assert [hit for path in sorted(CLOCK.glob("*.py")) for hit in private_reads(path)] == []


def test_the_rule_sees_a_private_read_however_it_is_written(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text("def f(self, model):\n    self._own = model._signal\n    return getattr(model.swarm, '_x')\n")
    assert private_reads(sample) == ["sample.py:2 model._signal", "sample.py:3 getattr(model.swarm, '_x')"]


def test_the_kernel_takes_where_to_start_and_one_structure(paper):
    assert list(inspect.signature(advance.run.py_func).parameters) == ["k", "phase", "hold", "t_next", "st"]
    assert list(inspect.signature(advance.bind.py_func).parameters) == list(advance.FIELDS)
    kernel = advance.Kernel(ColonyModel(paper, seed=0))
    assert isinstance(kernel.state, advance.KernelState)


@pytest.mark.parametrize("overrides", [
    {"robots.after_delivery": "idle"},
    {"timing.redecision": "after_delivery", "timing.delivery": "on_entry"},
    {"slips.double_count": True, "recording.every": 7},
    {"sources.energy": 1.0, "energy.initial": 15.0},  # deliveries bring little: the colony fails between them
], ids=lambda o: ",".join(o))
def test_the_kernel_s_deliveries_are_the_ones_python_makes(short, overrides, monkeypatch):
    scenario = short.replace(overrides)
    kernel = ColonyModel(scenario, seed=3)
    kernel.run()
    monkeypatch.setattr(compiled, "rule_of", lambda mechanism: (compiled.NONE, np.zeros(0)))
    python = ColonyModel(scenario, seed=3)  # Python decides, so Python delivers
    python.run()
    assert (kernel.log.frame()["kind"] == "delivery").sum() > 0
    assert kernel.failure_time == python.failure_time
    assert (kernel.failure_time is not None) == ("sources.energy" in overrides)
    for ours, theirs in zip(tables(kernel), tables(python), strict=True):
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_kernel_passes_the_authoritys_idle_epochs_and_delivers_its_robots_as_python_does(seed, monkeypatch):
    model = ColonyModel("paper", seed=seed, **{"mechanism.name": "centralised"})
    model.run()
    monkeypatch.setattr(advance, "central_params", lambda mechanism: np.zeros(0))  # Python sees every epoch
    monkeypatch.setattr(advance, "DELIVERING", (advance.RULE,))  # and delivers the authority's robots
    slow = ColonyModel("paper", seed=seed, **{"mechanism.name": "centralised"})
    slow.run()
    fast, python = collect(model), collect(slow)
    pd.testing.assert_frame_equal(fast.timeseries, python.timeseries)
    pd.testing.assert_frame_equal(fast.events, python.events)
    # every epoch in order, those the kernel passed (0 s: no program solved) included
    assert [x == 0.0 for x in model.solve_seconds] == [x == 0.0 for x in slow.solve_seconds]
    assert len(model.solve_seconds) > 10 and 0 < model.solve_seconds.count(0.0) < len(model.solve_seconds)
    assert model.next_epoch == slow.next_epoch


@pytest.mark.parametrize("overrides", [
    {},
    {"timing.redecision": "after_delivery", "timing.delivery": "on_entry"},
    {"slips.double_count": True, "robots.after_delivery": "idle"},
], ids=lambda o: ",".join(o) or "paper")
def test_the_kernel_s_deliveries_under_thresholds_are_the_ones_python_makes(short, overrides, monkeypatch):
    scenario = short.replace({"mechanism.name": "response_threshold", **overrides})
    kernel = ColonyModel(scenario, seed=3)
    kernel.run()
    monkeypatch.setattr(advance, "DELIVERING", (advance.RULE, advance.CENTRAL))  # Python delivers, by thresholds
    python = ColonyModel(scenario, seed=3)
    python.run()
    frame = kernel.log.frame()
    assert (frame["kind"] == "delivery").sum() > 0
    if "robots.after_delivery" not in overrides:  # some robots forage on after a delivery, some idle
        assert {"deliver_forage", "deliver_idle"} <= set(frame["kind"])
    for ours, theirs in zip(tables(kernel), tables(python), strict=True):
        pd.testing.assert_frame_equal(ours, theirs, check_exact=True)


def test_the_kernel_s_event_kinds_are_the_event_log_s_codes():
    from colony_abm.core.recording import EVENT_KINDS

    kinds = (advance.DRAFT, advance.PICKUP, advance.DELIVER_IDLE, advance.DELIVER_FORAGE, advance.DELIVERY,
             advance.SURVEY_START)
    assert kinds == tuple(EVENT_KINDS.index(k) for k in ("draft", "pickup", "deliver_idle", "deliver_forage",
                                                         "delivery", "survey_start"))


def test_a_block_of_the_kernel_s_rows_is_the_same_log_as_its_events_appended_one_by_one():
    from colony_abm.core.recording import EVENT_KINDS, EventLog

    events = [(0.0, -1, "recruit", 0, 3, 2.5), (1.0, 4, "draft", 0, 1, np.nan), (2.0, 4, "pickup", 1, 2, np.nan),
              (3.0, 4, "delivery", -1, -1, 7.25), (3.0, 4, "deliver_idle", 2, 0, np.nan), (4.0, 2, "failure", -1, -1,
                                                                                           -0.5)]
    one_by_one, mixed = EventLog(), EventLog()
    for event in events:
        one_by_one.event(*event)
    mixed.event(*events[0])
    mixed.extend(np.array([(t, i, EVENT_KINDS.index(k), a, b, x) for t, i, k, a, b, x in events[1:4]]))
    mixed.extend(np.array([(t, i, EVENT_KINDS.index(k), a, b, x) for t, i, k, a, b, x in events[4:5]]))
    mixed.event(*events[5])
    assert str(mixed.rows) == str(one_by_one.rows) != "[]"  # the same rows (NaN amounts where they were)
    assert [type(v) for e in mixed.rows for v in e] == [type(v) for e in one_by_one.rows for v in e]
    pd.testing.assert_frame_equal(mixed.frame(), one_by_one.frame())
    assert mixed.frame()["kind"].tolist() == [e[2] for e in events]
    assert len(EventLog().frame()) == 0 and EventLog().rows == []


def test_the_instants_of_a_kind_are_read_from_blocks_and_rows_alike():
    from colony_abm.core.recording import EVENT_KINDS, EventLog

    log = EventLog()
    log.event(5.0, -1, "recruit", 0, 3, 2.0)
    log.extend(np.array([(1.0, 4, EVENT_KINDS.index("draft"), 0, 1, np.nan),
                         (2.0, -1, EVENT_KINDS.index("recruit"), 0, 3, 1.0)]))
    log.event(2.0, -1, "recruit", 1, 3, 1.0)
    log.event(9.5, -1, "recruit", 0, 3, 1.0)
    assert log.times("recruit") == [2.0, 5.0, 9.5]
    assert log.times("recruit") == sorted({e.t for e in log.rows if e.kind == "recruit"})
    assert log.times("failure") == [] and EventLog().times("recruit") == []
