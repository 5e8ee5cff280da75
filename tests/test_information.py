"""Information models: what each robot believes about n and theta, and that mechanisms decide from it.

The specification (docs/information.md): ``broadcast`` is the exact global
knowledge of before; ``delayed`` with no latency and no loss, and ``local``
with a radius beyond the arena's diameter, are the same run bit for bit;
the estimators are checked against the truth on constructed swarms.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pandas as pd
import pytest

from colony_abm.config import load
from colony_abm.core.information import beliefs
from colony_abm.core.information.state import BELIEF_COLUMNS, GRAPH_COLUMNS, Beliefs, delay_steps
from colony_abm.core.model import ColonyModel
from colony_abm.core.recording import TIMESERIES_COLUMNS
from colony_abm.errors import ScenarioError
from colony_abm.mechanisms.negative_feedback import NegativeFeedback
from colony_abm.runs.simulation import collect

IDLE, FORAGE, RETURN, REMOVED = 0, 1, 2, 3
EVERYONE = {"information.radius": 1e6, "information.beacon_range": 1e6}  # an "infinite" radius


def tables(seed: int = 3, mechanism=None, **settings) -> tuple[pd.DataFrame, pd.DataFrame, ColonyModel]:
    model = ColonyModel("paper", seed=seed, mechanism=mechanism, **settings)
    model.run()
    result = collect(model)
    assert len(result.timeseries) == model.n_steps or model.failure_time is not None
    return result.timeseries, result.events, model


# ---------------------------------------------------------------- identical runs


@pytest.mark.parametrize("mechanism", ["negative_feedback", "positive_feedback_best_response", "response_threshold",
                                       "monotone_utility"])
@pytest.mark.parametrize("information", [{"information.model": "delayed"},
                                         {"information.model": "local", **EVERYONE}], ids=["delayed", "local"])
def test_no_latency_and_everyone_heard_are_the_broadcast_bit_for_bit(mechanism, information):
    truth, truth_events, _ = tables(**{"mechanism.name": mechanism})
    ts, events, _ = tables(**{"mechanism.name": mechanism}, **information)
    pd.testing.assert_frame_equal(ts[list(TIMESERIES_COLUMNS)], truth, check_exact=True)
    pd.testing.assert_frame_equal(events, truth_events, check_exact=True)
    assert (ts[list(BELIEF_COLUMNS)] == 0.0).all().all()  # every belief is the truth


def test_a_broadcast_run_has_no_belief_columns():
    ts, _, model = tables()
    assert tuple(ts.columns) == TIMESERIES_COLUMNS and model.beliefs is None


SUMMARY_COLUMNS = tuple(f"mean_{name}" for name in BELIEF_COLUMNS + GRAPH_COLUMNS)


def summary_of(**settings) -> tuple[dict, pd.DataFrame]:
    model = ColonyModel("paper", seed=3, **{"human.recruitments": [], **settings})
    model.run()
    result = collect(model)
    return result.summary, result.timeseries


def test_a_run_s_summary_gives_the_time_mean_of_its_beliefs_and_graph():
    # everyone heard: every belief is the truth and the graph is complete over the 12 robots present
    summary, _ = summary_of(**{"information.model": "local"}, **EVERYONE)
    assert {k: summary[k] for k in SUMMARY_COLUMNS} == dict(zip(SUMMARY_COLUMNS, [0.0, 0.0, 0.0, 0.0, 1.0, 11.0],
                                                                strict=True))
    # news that never arrives: every robot keeps n = 0, theta = 0.5 (no spread) while robots forage, the store fills
    summary, ts = summary_of(**{"information.model": "delayed", "information.latency": 1e5})
    assert not any(k.startswith("mean_graph") for k in summary)
    assert summary["mean_belief_n_spread"] == 0.0
    assert summary["mean_belief_theta_spread"] == pytest.approx(0.0, abs=1e-12)
    assert summary["mean_belief_n_error"] == ts.belief_n_error.mean() < 0.0
    assert summary["mean_belief_theta_error"] == ts.belief_theta_error.mean() > 0.0
    # every tenth row recorded: the mean of the rows kept
    summary, ts = summary_of(**{"information.model": "local", "information.radius": 3.0, "recording.every": 10})
    assert len(ts) == 181 and summary["mean_graph_mean_degree"] == ts.graph_mean_degree.mean() > 0.0


def test_a_broadcast_run_s_summary_has_no_belief_columns():
    summary, _ = summary_of()
    assert not any(k.startswith(("mean_belief", "mean_graph")) for k in summary)


class Asked(NegativeFeedback):
    """The paper's rule, but not its exact class: no compiled rule, so Python is asked at each decision."""


def test_python_and_the_kernel_decide_on_beliefs_alike():
    local = {"information.model": "local", "information.radius": 4.0}
    compiled_ts, compiled_events, _ = tables(**local)
    asked_ts, asked_events, _ = tables(mechanism=Asked(), **local)
    pd.testing.assert_frame_equal(asked_ts, compiled_ts, check_exact=True)
    pd.testing.assert_frame_equal(asked_events, compiled_events, check_exact=True)


def test_local_runs_are_reproducible():
    settings = {"information.model": "local", "information.estimate": "gossip", "information.theta": "carried"}
    first, _, _ = tables(seed=5, **settings)
    again, _, _ = tables(seed=5, **settings)
    pd.testing.assert_frame_equal(first, again, check_exact=True)
    assert list(first.columns[-6:]) == list(BELIEF_COLUMNS + GRAPH_COLUMNS)


# ---------------------------------------------------------------- decisions on beliefs


def test_news_that_never_arrives_leaves_every_decision_on_the_first_belief():
    ts, _, model = tables(**{"information.model": "delayed", "information.latency": 1e5})
    first = NegativeFeedback().probability(0, 1 - 50 / 100, 12)  # n = 0 and theta at J(0) = 50
    before = ts[(ts.t > 0) & (ts.t < 899)]  # (with no robot idle, p is that of a robot with the mean belief)
    assert (before.p == first).all() and before.n_idle.max() > 0
    assert (model.beliefs.n == 0.0).all() and (model.beliefs.theta == 0.5).all()


def test_lost_messages_are_events_drawn_from_the_run_s_generator():
    ts, events, model = tables(**{"information.model": "delayed", "information.loss": 1.0})
    lost = events[events.kind == "message_lost"]
    # every robot present misses every message, from step 1 (the robots present in a step are its row's)
    assert len(lost) == ts.n_present[ts.t > 0].sum()
    assert lost.groupby("t").size().max() == 12 and set(lost.robot) == set(range(12))
    assert (model.beliefs.n == 0.0).all()
    half, _, _ = tables(**{"information.model": "delayed", "information.loss": 0.5})
    assert not half.equals(ts)


def test_lost_message_counts_follow_the_loss_probability():
    ts, events, _ = tables(**{"information.model": "delayed", "information.loss": 0.25})
    lost = int((events.kind == "message_lost").sum())
    sent = int(ts.n_present[ts.t > 0].sum())
    assert abs(lost / sent - 0.25) < 4 * math.sqrt(0.25 * 0.75 / sent)


# ---------------------------------------------------------------- the estimators on constructed swarms


def settings_for(**info) -> tuple[Beliefs, np.ndarray]:
    scenario = load("paper", {f"information.{k}": v for k, v in info.items()})
    held = Beliefs(scenario, 1.0, 0.5, 0)
    return held, held.settings


def test_the_disc_graph_links_robots_within_the_radius():
    z = np.arange(6) * 1.0 + 0j  # a line, 1 m apart
    status = np.array([IDLE, FORAGE, IDLE, REMOVED, RETURN, IDLE], dtype=np.int8)
    heads, links = beliefs.disc(z, status, 1.5)
    heard = [links[heads[i]:heads[i + 1]].tolist() for i in range(6)]
    assert heard == [[1], [0, 2], [1], [], [5], [4]]
    assert beliefs.components(status, heads, links) == 2


def test_the_grid_disc_graph_has_the_links_of_the_scan_of_all_pairs():
    rng = np.random.default_rng(1)
    z = rng.uniform(-30, 30, 300) + 1j * rng.uniform(-30, 30, 300)
    status = rng.integers(0, 4, 300).astype(np.int8)
    heads, links = beliefs.disc(z, status, 4.0)
    brute = [[j for j in range(300) if j != i and status[i] != REMOVED and status[j] != REMOVED
              and abs(z[j] - z[i]) <= 4.0] for i in range(300)]
    assert [sorted(links[heads[i]:heads[i + 1]].tolist()) for i in range(300)] == brute


def test_each_robot_hears_its_k_nearest():
    z = np.array([0.0, 1.0, 3.0, 6.0, 10.0]) + 0j
    status = np.zeros(5, dtype=np.int8)
    heads, links = beliefs.nearest(z, status, 2)
    assert [links[heads[i]:heads[i + 1]].tolist() for i in range(5)] == [[1, 2], [0, 2], [0, 1], [2, 4], [2, 3]]


def test_counting_scales_the_active_robots_heard_by_the_robots_present():
    # a star: robot 0 hears 1..4, each of them hears robot 0 only; 5 is alone
    held, bset = settings_for(model="local", graph="given", edges=[[0, i] for i in range(1, 5)])
    status = np.array([IDLE, FORAGE, FORAGE, RETURN, IDLE, IDLE] + [IDLE] * 6, dtype=np.int8)
    heads, links = held.given[:13], held.given[13:]
    beliefs._estimate_n(status, 12, heads, links, False, bset, held.rows)
    # robot 0 hears 5 robots, 3 of them active: 3 x 12 / 5; robot 1 hears itself (active) and 0: 1 x 12 / 2
    assert held.n[:6].tolist() == [3 * 12 / 5, 6.0, 6.0, 6.0, 0.0, 0.0]
    beliefs._estimate_n(status, 12, heads, links, True, bset, held.rows)  # complete: the exact count
    assert (held.n == 3.0).all()


def test_gossip_keeps_the_swarm_s_share_on_a_regular_graph():
    n = 12
    held, bset = settings_for(model="local", graph="given", estimate="gossip", mix=0.2,
                              edges=[[i, (i + 1) % n] for i in range(n)])  # a cycle: every robot hears 2
    status = np.array([FORAGE] * 4 + [IDLE] * 8, dtype=np.int8)
    links = held.given
    for _ in range(400):
        beliefs._estimate_n(status, n, links[: n + 1], links[n + 1:], False, bset, held.rows)
    assert held.rows[beliefs.SHARE].mean() == pytest.approx(4 / 12)
    assert held.n.mean() == pytest.approx(4.0)  # unbiased over the swarm, each robot leaning to its own state
    assert held.n[:4].min() > 4.0 > held.n[4:].max()
    # on a complete graph the fixed point is mix a_i + (1 - mix) * the true share
    for _ in range(200):
        beliefs._estimate_n(status, n, links[: n + 1], links[n + 1:], True, bset, held.rows)
    share = 0.2 * (status > 0) + 0.8 * 4 / 12
    assert held.rows[beliefs.SHARE] == pytest.approx(share)


def test_the_beacon_reaches_only_robots_within_its_range():
    held, bset = settings_for(model="local", beacon_range=5.0)
    z = np.array([0.0, 4.9, 5.1, 20.0] + [0.0] * 8) + 0j
    status = np.zeros(12, dtype=np.int8)
    heads, links = np.zeros(13, dtype=np.int64), np.zeros(0, dtype=np.int64)
    beliefs._read_theta(7.0, z, status, 0.9, heads, links, False, bset, held.rows)
    assert held.theta[:4].tolist() == [0.9, 0.9, 0.5, 0.5]


def test_a_carried_reading_travels_one_hop_a_step():
    n = 12
    held, bset = settings_for(model="local", graph="given", theta="carried",
                              edges=[[i, i + 1] for i in range(n - 1)])  # a path 0 - 1 - ... - 11
    status = np.zeros(n, dtype=np.int8)
    links = held.given
    held.read_at_delivery(0, 0.8, 3.0)
    z = np.zeros(n, dtype=np.complex128)
    for step in range(1, 4):
        beliefs._read_theta(3.0 + step, z, status, 0.1, links[: n + 1], links[n + 1:], False, bset, held.rows)
        assert held.theta.tolist() == [0.8] * (step + 1) + [0.5] * (n - step - 1)


def test_a_delayed_message_arrives_its_latency_later():
    held, bset = settings_for(model="delayed", latency=3.0)
    assert delay_steps(3.0, 1.0) == 3 and delay_steps(2.5, 1.0) == 3 and delay_steps(0.0, 1.0) == 0
    status = np.zeros(12, dtype=np.int8)
    status[11] = REMOVED
    bits = np.zeros(2, dtype=np.uint64)  # never read: no loss, no draw
    seen = []
    for s in range(1, 8):
        beliefs._delayed(s, status, s, s / 10, bset, held.rows, held.history, held.lost, bits)
        seen.append(held.n[0])
    assert seen == [0, 0, 0, 1, 2, 3, 4]
    assert held.theta[0] == 0.4 and held.n[11] == 0.0  # a robot taken away hears nothing


def test_the_errors_are_the_mean_and_spread_of_belief_minus_truth():
    held, bset = settings_for(model="delayed")
    held.rows[beliefs.N, :4] = [1.0, 2.0, 3.0, 6.0]
    held.rows[beliefs.THETA, :4] = [0.5, 0.5, 0.7, 0.7]
    status = np.array([IDLE] * 4 + [REMOVED] * 8, dtype=np.int8)
    beliefs.errors(status, 2, 0.6, bset, held.rows)
    assert bset[beliefs.ERR_N] == 1.0 and bset[beliefs.SD_N] == pytest.approx(np.std([1, 2, 3, 6]))
    assert bset[beliefs.ERR_THETA] == pytest.approx(0.0) and bset[beliefs.SD_THETA] == pytest.approx(0.1)


def test_the_graph_is_networkx_for_analysis_and_the_viewer():
    model = ColonyModel("paper", seed=0, **{"information.model": "local", "information.radius": 2.5})
    g = model.beliefs.graph(model.swarm.z, model.swarm.state)
    assert g.number_of_nodes() == 12
    z = model.swarm.z
    pairs = {(i, j) for i in range(12) for j in range(i + 1, 12) if abs(z[j] - z[i]) <= 2.5}
    assert set(g.edges) == pairs and pairs  # the ring in the nest: each robot hears its nearest


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(("key", "value", "message"), [
    ("information.model", "psychic", "information.model: must be one of broadcast, delayed, local"),
    ("information.loss", 1.5, "information.loss: must be <= 1"),
    ("information.latency", -1.0, "information.latency: must be >= 0"),
    ("information.radius", 0.0, "information.radius: must be > 0"),
    ("information.neighbours", 0, "information.neighbours: must be >= 1"),
    ("information.mix", 0.0, "information.mix: must be > 0"),
    ("information.edges", [[0, 1]], "information.edges: only allowed with graph = 'given'"),
])
def test_bad_information_settings_name_the_field(key, value, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(")):
        load("paper", {key: value})


@pytest.mark.parametrize(("edges", "message"), [
    ([[0, 12]], r"information.edges\[0\]: robot ids must lie in 0..11, got 12"),
    ([[0, 1], [2, 2]], r"information.edges\[1\]: must be a pair \[i, j\] of two different robots"),
    ([[0, 1, 2]], r"information.edges\[0\]: must be a pair"),
    ([["a", 1]], r"information.edges\[0\]\[0\]: must be an integer"),
])
def test_bad_edges_name_the_edge(edges, message):
    with pytest.raises(ScenarioError, match=message):
        load("paper", {"information.graph": "given", "information.edges": edges})


def test_the_command_line_says_one_line_and_exits_2(capsys, tmp_path):
    from colony_abm.commands.main import main

    code = main(["run", "paper", "--set", "information.loss=2", "--out", str(tmp_path / "out")])
    assert code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith("information.loss: must be <= 1, got 2.0")


@pytest.mark.parametrize("size", [40, 300])  # listed by the scan of all pairs, and through the grid
@pytest.mark.parametrize(("estimate", "theta"), [("count", "beacon"), ("gossip", "carried")])
def test_a_disc_graph_s_one_visit_of_its_pairs_is_its_listed_links(size, estimate, theta):
    rng = np.random.default_rng(size)
    z = rng.uniform(-20, 20, size) + 1j * rng.uniform(-20, 20, size)
    status = rng.integers(0, 4, size).astype(np.int8)
    scenario = load("paper", {"information.model": "local", "information.estimate": estimate,
                              "information.theta": theta, "robots.count": 12})
    visited, listed = Beliefs(scenario, 1.0, 0.5, 0), Beliefs(scenario, 1.0, 0.5, 0)
    for held in (visited, listed):
        held.rows = np.zeros((beliefs.ROWS, size))
        held.rows[beliefs.SHARE] = rng.uniform(0, 1, size) if held is visited else visited.rows[beliefs.SHARE]
        held.rows[beliefs.STAMP] = np.floor(rng.uniform(0, 4, size)) if held is visited else visited.rows[beliefs.STAMP]
        held.rows[beliefs.THETA] = rng.uniform(0, 1, size) if held is visited else visited.rows[beliefs.THETA]
    present = int(np.count_nonzero(status != REMOVED))
    beliefs.disc_step(9.0, z, status, 0.7, present, visited.settings, visited.rows, np.zeros(4 * size, dtype=np.int64))
    heads, links = beliefs.disc(z, status, 5.0)
    beliefs._estimate_n(status, present, heads, links, False, listed.settings, listed.rows)
    beliefs._read_theta(9.0, z, status, 0.7, heads, links, False, listed.settings, listed.rows)
    beliefs.connectivity(status, present, heads, links, False, listed.settings)
    same = np.array_equal if estimate == "count" else np.allclose  # gossip: the same sums in another order
    assert same(visited.n, listed.n)
    assert np.array_equal(visited.theta, listed.theta)
    assert np.array_equal(visited.rows[beliefs.STAMP], listed.rows[beliefs.STAMP])
    stats = [beliefs.COMPONENTS, beliefs.DEGREE]
    assert visited.settings[stats].tolist() == listed.settings[stats].tolist()


def test_a_large_swarm_is_the_broadcast_when_everyone_hears_everyone_and_counts_its_graph_otherwise():
    short = {"time.horizon": 120.0, "time.steps": 121}
    truth = ColonyModel("paper@100", seed=1, **short)
    everyone = ColonyModel("paper@100", seed=1, **short, **{"information.model": "local",
                                                           "information.radius": 1e6, "information.beacon_range": 1e6})
    disc = ColonyModel("paper@100", seed=1, **short, **{"information.model": "local"})
    for model in (truth, everyone, disc):
        model.run()
    pd.testing.assert_frame_equal(everyone.recorder.frame()[list(TIMESERIES_COLUMNS)], truth.recorder.frame(),
                                  check_exact=True)
    ts = disc.recorder.frame()
    assert ts.graph_mean_degree.gt(0).all() and not ts[list(BELIEF_COLUMNS + GRAPH_COLUMNS)].isna().any().any()
    fresh = ColonyModel("paper@100", seed=1, **short, **{"information.model": "local"})
    graph = fresh.beliefs.graph(fresh.swarm.z, fresh.swarm.state)  # the starting ring, as networkx
    assert ts.graph_components.iloc[0] == nx.number_connected_components(graph)
    assert ts.graph_mean_degree.iloc[0] == pytest.approx(2 * graph.number_of_edges() / 100)


@pytest.mark.parametrize("settings", [{"robots.cost_spread": 0.2},
                                      {"observation.theta_noise": 0.05, "observation.n_noise": 0.5}],
                         ids=["heterogeneous", "noisy"])
def test_robots_deciding_one_by_one_in_python_see_their_beliefs_and_the_noise_on_top(settings):
    truth, truth_events, _ = tables(**settings)
    ts, events, _ = tables(**settings, **{"information.model": "local", **EVERYONE})
    pd.testing.assert_frame_equal(ts[list(TIMESERIES_COLUMNS)], truth, check_exact=True)
    pd.testing.assert_frame_equal(events, truth_events, check_exact=True)
    late, _, _ = tables(**settings, **{"information.model": "delayed", "information.latency": 120.0})
    assert not late[list(TIMESERIES_COLUMNS)].equals(truth)
