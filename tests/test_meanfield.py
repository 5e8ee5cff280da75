"""The mean-field model (colony_abm.theory.meanfield; docs/theory.md, "The mean-field model")."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd
import pytest

from colony_abm.commands.main import main
from colony_abm.config import load
from colony_abm.mechanisms.contract import Decentralised
from colony_abm.theory import capacity
from colony_abm.theory import meanfield as mf

# trip legs of the paper's order of magnitude, without simulating (s, s, s, deficit / s)
RATES = mf.Rates.constant(120.0, 30.0, 25.0, 0.007)


@dataclass(frozen=True)
class AlwaysForage(Decentralised):
    """Every idle robot starts at once, every delivering robot forages on: no feedback at all."""

    name: ClassVar[str] = "always_forage"

    def probability(self, n: float, theta: float, n_present: int, cost: float | None = None) -> float:
        return 1.0


def _model(mechanism: str, **params: float) -> mf.MeanField:
    scenario = load("paper", {"mechanism.name": mechanism,
                              **{f"mechanism.params.{k}": v for k, v in params.items()}})
    return mf.model(scenario, measured=RATES)


CASES = [("negative_feedback", {}), ("negative_feedback", {"kappa": 0.0}), ("positive_feedback", {}),
         ("positive_feedback_best_response", {}), ("response_threshold", {}), ("monotone_utility", {})]


@pytest.mark.parametrize(("mechanism", "params"), CASES)
def test_fixed_points_satisfy_the_map_to_1e_9(mechanism: str, params: dict) -> None:
    model = _model(mechanism, **params)
    points = [p for present in (6, 12) for p in mf.fixed_points(model, present)]
    assert points, "every case has a surviving fixed point"
    for p in points:
        assert np.max(np.abs(model.step(p.state, p.present) - p.state)) <= 1e-9
        assert 0 <= p.active <= p.present
        assert 0 < mf.system_energy(p.state) <= 100.0
        assert p.theta == pytest.approx(1 - mf.system_energy(p.state) / 100.0)


def _distance_after(model: mf.MeanField, point: mf.FixedPoint, steps: int) -> tuple[float, float]:
    """|x - x*| at the start and after ``steps`` of the map from x* plus a small push of energy and searchers."""
    push = np.array([1e-3, 0.0, 0.0, 1e-2, 0.0, 0.0, 0.0])
    x = tuple(float(v) for v in point.state + push)
    for _ in range(steps):
        x = model.advance(x, point.present)
        if x[3] - x[4] - x[5] - x[6] <= 0:
            return float(np.max(np.abs(push))), math.inf
    return float(np.max(np.abs(push))), float(np.max(np.abs(np.array(x) - point.state)))


@pytest.mark.parametrize(("mechanism", "params"), CASES)
def test_stability_matches_the_map_from_a_perturbed_start(mechanism: str, params: dict) -> None:
    model = _model(mechanism, **params)
    for point in mf.fixed_points(model, 12):
        start, end = _distance_after(model, point, 6000)
        if point.stable:
            assert end < 0.01 * start, (point.theta, point.eigenvalues)
        else:
            assert end > 10 * start, (point.theta, point.eigenvalues)


def test_some_fixed_point_is_unstable_and_one_is_stable() -> None:
    """Both verdicts occur in CASES, so the stability test above checks both directions."""
    kinds = {p.stable for m, params in CASES for p in mf.fixed_points(_model(m, **params), 12)}
    assert kinds == {True, False}


def _energy_slope(model: mf.MeanField, team: int) -> float:
    """System energy gained per second by ``team`` robots that always forage (store unbounded)."""
    x = tuple(float(v) for v in model.initial())
    steps = 4 * model.scenario.time.steps
    trace = []
    for _ in range(steps):
        x = model.advance(x, float(team))
        trace.append(x[3] - x[4] - x[5] - x[6])
    half = steps // 2
    return (trace[-1] - trace[half]) / ((steps - 1 - half) * model.dt)


@pytest.mark.parametrize("after_delivery", ["redecide", "idle"])
def test_always_foraging_energy_balance_gives_the_capacity_limit(after_delivery: str) -> None:
    """With the measured legs and no feedback, the smallest team whose energy does not fall is K (K_fresh)."""
    scenario = load("paper", {"robots.after_delivery": after_delivery, "energy.capacity": 1e9,
                              "energy.initial": 1e6})
    cap = capacity.measure(load("paper"))
    model = mf.model(scenario, AlwaysForage(), mf.rates(load("paper")))
    limit = next(k for k in range(1, 13) if _energy_slope(model, k) >= 0)
    assert limit == (cap.K if after_delivery == "redecide" else cap.K_fresh)


def test_the_two_point_rule_is_the_mechanisms_own_at_whole_counts() -> None:
    model = _model("negative_feedback")
    nf = model.rule.mechanism
    for n in (0, 2, 3, 5):
        for theta in (0.3, 0.6, 0.7):
            assert model.rule.draft(float(n), theta, 12.0) == pytest.approx(nf.probability(n, theta, 12))
            assert model.rule.stay(float(n), theta, 12.0) == pytest.approx(nf.probability(max(n - 1, 0), theta, 12))


def test_thresholds_are_a_quenched_population() -> None:
    """response_threshold: the robots whose threshold is crossed forage, the others stay idle."""
    model = _model("response_threshold")
    eligible = model.rule.mechanism.equilibrium(0.6, 12)   # 12 x the fraction crossed at theta = 0.6
    assert model.rule.draft(0.0, 0.6, 12.0) == pytest.approx(eligible / 12)
    assert model.rule.draft(eligible, 0.6, 12.0) == 0.0
    assert model.rule.stay(eligible / 2, 0.6, 12.0) == 1.0


def test_removals_take_robots_and_their_deficits() -> None:
    x = np.array([2.0, 1.0, 1.0, 40.0, 0.2, 0.1, 0.3])
    y, left = mf.remove(x, 12.0, 6.0, "random")
    assert left == 6.0 and mf.active(y) == pytest.approx(2.0) and y[3] == 40.0
    assert y[4:].sum() == pytest.approx(0.3)
    y, left = mf.remove(x, 12.0, 3.0, "foragers_first")
    assert mf.active(y) == pytest.approx(1.0) and left - mf.active(y) == pytest.approx(8.0)
    y, left = mf.remove(x, 12.0, 9.0, "idle_first")
    assert left - mf.active(y) == pytest.approx(0.0) and mf.active(y) == pytest.approx(3.0)


def test_removing_every_robot_fails_and_removing_none_survives() -> None:
    table = mf.survival_by_count(_model("negative_feedback"))
    assert list(table["count"]) == list(range(13))
    assert table.survived.iloc[0] and not table.survived.iloc[-1]
    assert mf.tolerance(_model("negative_feedback"), table=table) == int(table[table.survived]["count"].max())


def test_phase_map_covers_the_grid_and_refuses_an_unknown_parameter() -> None:
    model = _model("negative_feedback")
    table = mf.phase_map(model, "kappa", [-0.25, 0.5], "lambda", [1.0, 10.0])
    assert len(table) == 4 and set(table.columns) == {"kappa", "lambda", "survived"}
    with pytest.raises(mf.ScenarioError, match="'gain' is not a parameter"):
        mf.phase_map(model, "gain", [0.1], "lambda", [1.0])


def test_centralised_has_no_mean_field_rule() -> None:
    with pytest.raises(mf.ScenarioError, match="not a decentralised"):
        mf.model(load("paper", {"mechanism.name": "centralised"}), measured=RATES)


def test_command_writes_the_tables_and_figures(tmp_path, capsys) -> None:
    out = tmp_path / "mf"
    assert main(["meanfield", "paper", "--phase-size", "3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "predicted time-mean active robots" in printed and "predicted tolerance" in printed
    assert list(pd.read_csv(out / "trajectory.csv").columns) == ["t", "theta", "idle", "searching",
                                                                 "returning", "energy"]
    assert list(pd.read_csv(out / "fixed_points.csv").columns) == ["present", "theta", "active", "stable"]
    for name in ("trajectory.png", "bifurcation.png", "phase_map.png"):
        assert (out / name).stat().st_size > 0


def test_command_writes_the_same_files_with_or_without_its_helper_processes(tmp_path, monkeypatch) -> None:
    from colony_abm.runtime import sidecar

    argv = ["meanfield", "paper", "--phase-size", "3", "--set", "energy.trickle_loss=0.12"]
    assert main([*argv, "--out", str(tmp_path / "forked")]) == 0
    monkeypatch.setattr(sidecar, "spare_core", lambda: False)
    assert main([*argv, "--out", str(tmp_path / "alone")]) == 0
    names = sorted(p.name for p in (tmp_path / "forked").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "alone").iterdir()) and len(names) == 7
    for name in names:
        assert (tmp_path / "forked" / name).read_bytes() == (tmp_path / "alone" / name).read_bytes(), name


@pytest.mark.parametrize("argv", [["--mechanism", "centralised"], ["--phase", "kappa=1:0", "--phase", "lambda=1:2"],
                                  ["--phase", "kappa=0:1"], ["--set", "arena.radius=-1"]])
def test_command_bad_input_is_one_line_and_status_2(tmp_path, capsys, argv: list[str]) -> None:
    assert main(["meanfield", "paper", *argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("colony-abm: error:") and "\n" not in err
    assert not (tmp_path / "x").exists()


def test_tolerance_comparison_draws_one_point_per_cell_with_its_grid_bracket() -> None:
    from matplotlib.figure import Figure

    from colony_abm.theory.meanfield_plots import draw_tolerance_comparison

    joined = pd.DataFrame({"regime": ["paper", "paper", "kappa=0"],
                           "mechanism": ["negative_feedback", "positive_feedback", "negative_feedback"],
                           "measured": [3, 0, -1], "predicted": [3, 1, 2], "next": [6, 3, 0]})
    ax = Figure().subplots()
    draw_tolerance_comparison(ax, joined, top=12)
    bars = [c for c in ax.containers]
    assert sum(len(c.lines[0].get_xdata()) for c in bars) == 3  # one point per cell
    assert ax.get_legend() is None  # the legend is the figure's, outside the data
    assert sorted(label.get_text() for label in ax.texts) == ["negative_feedback", "negative_feedback",
                                                              "positive_feedback"]


@pytest.mark.parametrize(("mechanism", "params"), CASES)
def test_one_steps_draft_and_stay_are_the_rules_own_exactly(mechanism: str,
                                                               params: dict) -> None:
    rule = _model(mechanism, **params).rule
    for n in (0.0, 0.4, 1.0, 1.3, 2.0, 5.75, 11.9, 12.0):
        for theta in (0.05, 0.3, 0.62, 0.9):
            for redecide in (True, False):
                expected = (rule.draft(n, theta, 12.0), rule.stay(n, theta, 12.0) if redecide else 0.0)
                assert rule.decisions(n, theta, 12.0, redecide) == expected


@pytest.mark.parametrize("present", [4.0, 12.0])
def test_where_the_map_settles_from_its_start_is_a_stable_fixed_point_found(present: float) -> None:
    # at 12 the map settles after about 6,000 steps at theta 0.738, just below the fold where the
    # branch of balanced robots ends; at 4 from a low store, where the branch jumps: both were missed
    # by a scan that did not refine the theta grid there
    model = mf.model(load("paper"))  # the measured legs, as the command uses them
    x = (0.0, 0.0, 0.0, 35.0, 0.0, 0.0, 0.0)
    for _ in range(15_000):
        x = model.advance(x, present)
    assert np.max(np.abs(model.step(np.array(x), present) - np.array(x))) < 1e-9
    stable = [p for p in mf.fixed_points(model, present) if p.stable]
    assert any(np.max(np.abs(p.state - np.array(x))) < 1e-6 for p in stable)


def test_a_stable_point_with_every_robot_active_is_found() -> None:
    # the best response with 24 robots: gamma n above c - kappa, so no robot ever goes idle and the
    # balance is 0 exactly at n = N, the scan's last grid point (a scan that looked only for sign
    # changes between grid points missed it, and the map's settled state with it)
    model = mf.model(load("paper", {"robots.count": 24, "mechanism.name": "positive_feedback_best_response"}),
                     measured=RATES)
    x = (0.0, 0.0, 0.0, 35.0, 0.0, 0.0, 0.0)
    for _ in range(15_000):
        x = model.advance(x, 24.0)
    assert np.max(np.abs(model.step(np.array(x), 24.0) - np.array(x))) < 1e-9
    assert sum(x[:3]) == pytest.approx(24.0)
    stable = [p for p in mf.fixed_points(model, 24.0) if p.stable]
    assert any(np.max(np.abs(p.state - np.array(x))) < 1e-6 for p in stable)


@pytest.mark.parametrize(("f", "lo", "hi", "root"), [(lambda x: x * x - 2.0, 0.0, 3.0, math.sqrt(2.0)),
                                                     (lambda x: math.exp(x) - 10.0, 0.0, 5.0, math.log(10.0)),
                                                     (lambda x: (x - 1.0) ** 3, -4.0, 2.5, 1.0),
                                                     (lambda x: x - 0.25, 0.25, 1.0, 0.25)])
def test_the_balance_root_is_found_to_its_tolerance_from_both_sides(f, lo, hi, root) -> None:
    assert mf._illinois(f, lo, hi) == pytest.approx(root, abs=1e-8)
    assert mf._illinois(lambda x: -f(x), lo, hi) == pytest.approx(root, abs=1e-8)
