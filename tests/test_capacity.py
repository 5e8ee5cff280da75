"""The capacity limit measured by simulation: teams of always-foraging robots among the scenario's N."""

from __future__ import annotations

import itertools
import subprocess
import sys

import pytest

from colony_abm.config import load
from colony_abm.theory import capacity
from colony_abm.theory.capacity import measure

LOSSES, COSTS, ENERGIES = (0.05, 0.1, 0.15, 0.3), (0.005, 0.01, 0.02), (3.0, 4.0, 5.0, 6.0)


def _sweep(robots: int = 12) -> dict[tuple[float, float, float], capacity.Capacity]:
    base = load("paper").replace({"robots.count": robots, "human.recruitments": []})
    return {(loss, cost, energy): measure(base.replace({"energy.trickle_loss": loss, "robots.cost_per_metre": cost,
                                                        "sources.energy": energy}))
            for loss, cost, energy in itertools.product(LOSSES, COSTS, ENERGIES)}


def _order(k: int | None) -> float:
    return float("inf") if k is None else float(k)   # "no team" is above every team


@pytest.mark.parametrize("robots", [6, 12])
def test_k_and_k_fresh_rise_with_the_loss_and_the_cost_and_fall_with_the_source_energy(robots):
    sweep = _sweep(robots)
    for (loss, cost, energy), cap in sweep.items():
        i, j, k = LOSSES.index(loss), COSTS.index(cost), ENERGIES.index(energy)
        for field in ("K", "K_fresh"):
            here = _order(getattr(cap, field))
            if i + 1 < len(LOSSES):
                assert _order(getattr(sweep[(LOSSES[i + 1], cost, energy)], field)) >= here
            if j + 1 < len(COSTS):
                assert _order(getattr(sweep[(loss, COSTS[j + 1], energy)], field)) >= here
            if k + 1 < len(ENERGIES):
                assert _order(getattr(sweep[(loss, cost, ENERGIES[k + 1])], field)) <= here
    # the sweep reaches both ends: a limit inside the colony and no team that holds it
    assert any(c.K is not None for c in sweep.values()) and any(c.K_fresh is None for c in sweep.values())


@pytest.mark.parametrize("robots", [6, 12])
def test_k_is_at_most_n_wherever_the_whole_colony_foraging_covers_the_loss(robots):
    for cap in _sweep(robots).values():
        for teams, k in ((cap.teams, cap.K), (cap.fresh_teams, cap.K_fresh)):
            sizes = [t.size for t in teams]
            assert sizes == sorted(sizes) and sizes[0] == 1
            if k is None:  # then every team measured falls short, the whole colony included
                assert sizes[-1] == robots and not any(t.covers for t in teams)
            else:
                assert 1 <= k <= robots and next(t for t in teams if t.size == k).covers
                assert not any(t.covers for t in teams if t.size < k)
            whole = [t for t in teams if t.size == robots]
            if whole and whole[0].covers:
                assert k is not None and k <= robots


def test_the_paper_limits_with_their_intervals_and_what_a_mean_field_model_needs():
    cap = measure(load("paper"))
    assert cap.K == 2 and cap.K_interval[0] <= 2 <= cap.K_interval[1]
    assert cap.K_fresh is not None and cap.K < cap.K_fresh <= 12
    lo, hi = cap.K_fresh_interval
    assert lo is not None and lo <= cap.K_fresh and (hi is None or cap.K_fresh <= hi)
    assert cap.theta_late_interval[0] <= cap.theta_late <= cap.theta_late_interval[1] < 1
    assert cap.theta_late == pytest.approx(1 - 0.1 * cap.fresh_trip_time / 100)
    assert len(cap.trip_times_memory) > 100 and len(cap.trip_times_fresh) > 100
    mean = sum(cap.trip_times_fresh) / len(cap.trip_times_fresh)
    assert mean > sum(cap.trip_times_memory) / len(cap.trip_times_memory)   # from scratch takes longer
    assert 0 < cap.cost_per_trip < 5.0 and cap.fresh_cost_per_trip > 0
    team = cap.teams[cap.K - 1]
    assert team.delivery_rate_interval[0] <= team.delivery_rate <= team.delivery_rate_interval[1]
    assert team.net_rate == pytest.approx(team.delivery_rate * 5.0 - 0.1 - team.cost_per_trip * team.delivery_rate,
                                          abs=0.01)


def test_no_team_is_reported_as_such_and_the_line_says_so():
    cap = measure(load("paper").replace({"robots.count": 3, "energy.trickle_loss": 0.5, "human.recruitments": []}))
    assert cap.K is None and cap.K_fresh is None and cap.needed() == 4
    assert cap.line().startswith("capacity: K = none [") and "no team of at most 3 robots out-forages the loss" \
        in cap.line()


def test_the_line_has_the_stated_form():
    line = measure(load("paper")).line()
    assert line.startswith("capacity: K = 2 [") and ", K_fresh = " in line and ", theta_late = 0." in line


def test_sizes_are_every_k_then_a_grid_ending_at_n():
    assert capacity.sizes(5) == [1, 2, 3, 4, 5]
    grid = capacity.sizes(100)
    assert capacity.sizes(48)[:24] == list(range(1, 25)) and capacity.sizes(48)[-1] == 48
    assert grid == [1, 2, 4, 8, 16, 32, 64, 100]


def test_a_second_process_reads_the_measurement_from_the_disk_cache_unchanged(tmp_path, monkeypatch):
    monkeypatch.setenv("COLONY_ABM_CACHE", str(tmp_path))
    scenario = load("paper").replace({"robots.count": 5, "human.recruitments": []})
    capacity._runs.cache_clear()
    first = measure(scenario)
    stored = sorted(tmp_path.glob("capacity-*.json"))
    assert stored  # every team's runs written
    capacity._runs.cache_clear()  # as a new process would start
    monkeypatch.setattr(capacity, "_simulate", lambda *a: pytest.fail("simulated again"))
    assert measure(scenario) == first


def test_the_t_quantiles_of_the_seeds_counts_are_scipys_bit_for_bit():
    from scipy import special

    q = 0.5 + capacity.LEVEL / 2
    assert {(len(capacity.SEEDS) - 1, q), (len(capacity.LARGE_SEEDS) - 1, q)} <= set(capacity.T_QUANTILES)
    for (df, level), value in capacity.T_QUANTILES.items():
        assert value == float(special.stdtrit(df, level))
    assert capacity.t_quantile(5, q) == float(special.stdtrit(5, q))  # not in the table: SciPy's


def test_a_limit_from_cached_runs_needs_no_scipy():
    measure(load("paper"))  # the teams' runs now in the test run's cache, which the process below shares
    code = ("import sys, colony_abm; from colony_abm.theory import capacity; "
            "capacity.measure(colony_abm.load('paper')); print('scipy.special' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "False"
