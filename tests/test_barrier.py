"""The CBF safety filter: an exact 2-D QP, the published barrier, the same run on either index."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog, minimize, nnls

from colony_abm import load
from colony_abm.batch import run_experiment
from colony_abm.config import parse_override
from colony_abm.core.motion.barrier import apply, apply_with, reach, solve
from colony_abm.core.motion.separation import ABSENT, MOVABLE, OBSTACLE
from colony_abm.core.world import layout
from colony_abm.errors import ScenarioError

RADIUS, LIMIT, GAIN, LEAD, DT = 0.25, 29.75, 0.5, 0.5, 1800 / 1799
D0 = (LEAD + np.sqrt(LEAD**2 + 16 * RADIUS**2)) / 2  # where the pair barrier d^2 - 4 r^2 - lead d is 0


def problem(seed: int, m: int, feasible: bool):
    """A random 2-D QP: a target a and m half-planes n . u <= b (around a known point if ``feasible``)."""
    rng = np.random.default_rng(seed)
    a = complex(*rng.normal(0.0, 1.5, 2))
    normals = (rng.normal(size=m) + 1j * rng.normal(size=m)) * rng.choice([0.1, 1.0, 10.0], size=m)
    if feasible:
        inside = complex(*rng.normal(0.0, 1.0, 2))
        rhs = normals.real * inside.real + normals.imag * inside.imag + rng.exponential(0.5, m) * (rng.random(m) < 0.7)
    else:
        rhs = rng.normal(0.0, 2.0, m)
    return a, normals, rhs


def as_matrix(normals):
    return np.column_stack([normals.real, normals.imag])


def objective(u: np.ndarray, a: complex) -> float:
    return float((u[0] - a.real) ** 2 + (u[1] - a.imag) ** 2)


def reference(a, normals, rhs):
    """scipy's SLSQP from the origin and from a, the better of the two feasible answers."""
    A = as_matrix(normals)
    best = None
    for start in ([0.0, 0.0], [a.real, a.imag]):
        res = minimize(lambda u: objective(u, a), start, jac=lambda u: 2 * (u - [a.real, a.imag]),
                       constraints=[{"type": "ineq", "fun": lambda u: rhs - A @ u, "jac": lambda u: -A}],
                       method="SLSQP", options={"ftol": 1e-15, "maxiter": 500})
        if np.all(A @ res.x <= rhs + 1e-9) and (best is None or res.fun < best.fun):
            best = res
    return best


def assert_optimal(a, normals, rhs, u) -> None:
    """u is feasible and optimal outright: a - u is a nonnegative combination of the active normals (KKT)."""
    A, x = as_matrix(normals), np.array([u.real, u.imag])
    scale = np.abs(normals) * (abs(a) + 1) + np.abs(rhs)
    assert np.all(A @ x - rhs <= 1e-9 * scale)  # feasible
    active = A @ x - rhs >= -1e-7 * scale
    if active.any():
        _, residual = nnls(A[active].T, np.array([a.real, a.imag]) - x)
        assert residual <= 1e-7 * (1 + abs(a))
    else:
        assert u == a


@settings(max_examples=3000, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 12))
def test_the_solver_is_exact_on_random_feasible_problems(seed, m):
    a, normals, rhs = problem(seed, m, feasible=True)
    u, ok = solve(a, normals, rhs, m)
    assert ok
    x = np.array([u.real, u.imag])
    ours, ref = objective(x, a), reference(a, normals, rhs)
    assert ref is not None
    assert ours <= ref.fun + 1e-9 * (1 + ref.fun)  # never worse than the general solver
    assert ours == pytest.approx(ref.fun, rel=1e-8, abs=1e-8)
    assert_optimal(a, normals, rhs, u)


@settings(max_examples=1000, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 8))
def test_the_solver_says_infeasible_only_when_no_velocity_satisfies_every_constraint(seed, m):
    a, normals, rhs = problem(seed, m, feasible=False)
    u, ok = solve(a, normals, rhs, m)
    lp = linprog(np.zeros(2), A_ub=as_matrix(normals), b_ub=rhs, bounds=[(None, None)] * 2, method="highs")
    if ok:  # feasible, and then its answer optimal: by KKT, since a general solver can miss a sliver of a region
        assert lp.status == 0
        assert_optimal(a, normals, rhs, u)
    else:
        assert lp.status == 2  # infeasible


def test_a_robot_approaching_a_standing_robot_head_on_slows_to_a_stop_short_of_contact():
    z = np.array([0.0 + 0j, 10.0 + 0j])
    role = np.full(2, MOVABLE, dtype=np.int8)
    speed = np.ones(2)
    want = np.array([1.0 * DT + 0j, 0.0])  # robot 0 wants full speed toward robot 1, which stands
    gaps, speeds, restless = [], [], np.ones(2, dtype=bool)
    for _ in range(60):
        before = z.copy()
        assert apply(z, before, want, role, speed, DT, RADIUS, LIMIT, GAIN, LEAD, 1.0, True, False, restless) == 0
        gaps.append(abs(z[1] - z[0]))
        speeds.append(abs(z[0] - before[0]) / DT)
    assert z[1] == 10.0  # the standing robot never moves
    assert np.all(np.diff(gaps) < 0) and gaps[-1] > D0 > 2 * RADIUS  # closer every step, never touching
    assert gaps[-1] == pytest.approx(D0, abs=1e-3) and speeds[-1] < 1e-3  # it has come to a stop
    # the published cap toward a neighbour at d: (d^2 - 4 r^2 - d v_max / 2) / (8 d), full speed beyond 8.5 m
    d = np.array(gaps[:-1])
    np.testing.assert_allclose(speeds[1:], np.minimum(1.0, (d * d - 0.25 - 0.5 * d) / (8 * d)))


def test_the_published_figures_of_the_speed_cap():
    cap = [(d * d - 4 * RADIUS**2 - d * LEAD) / (8 * d) for d in (2.0, 5.0)]
    assert cap == pytest.approx([0.17, 0.56], abs=0.01)
    assert pytest.approx(0.81, abs=0.005) == D0
    assert reach(1.0, GAIN**2, 4 * RADIUS**2, LEAD) == pytest.approx(8.5, abs=0.05)
    assert reach(0.0, GAIN**2, 4 * RADIUS**2, LEAD) == pytest.approx(D0)


def test_idle_robots_stand_obstacles_never_move_absent_robots_take_no_part():
    z = np.array([0.0 + 0j, 1.0 + 0j, 2.0 + 0j, 0.5 + 0j])
    role = np.array([MOVABLE, OBSTACLE, MOVABLE, ABSENT], dtype=np.int8)
    want = np.array([0.0, 1.0, -1.0, 0.0], dtype=complex)  # 2 heads for the obstacle; 3 is absent, 0.5 m from 0
    before = z.copy()
    apply(z, before, want, role, np.ones(4), 1.0, RADIUS, LIMIT, GAIN, LEAD, 1.0, True, False, np.ones(4, bool))
    assert z[0] == 0.0 and z[1] == 1.0 and z[3] == 0.5
    assert 1.0 + D0 <= z[2].real < 2.0 and z[2].imag == 0.0  # slowed by the obstacle, stopped short of d0


@pytest.mark.parametrize("n", [12, 100, 1000, 5000])
def test_robots_starting_in_the_nest_are_feasible_and_stand_still(n):
    nest = 5.0 * np.sqrt(n / 12)
    z = layout.start_positions(n, nest, RADIUS)
    gaps = np.abs(z[:, None] - z[None, :]) + np.eye(n) * 99 if n <= 1000 else None
    if gaps is not None:
        assert gaps.min() > D0  # 4 r apart on their rings: every barrier starts positive
    before = z.copy()
    role = np.full(n, MOVABLE, dtype=np.int8)
    assert apply(z, before, np.zeros(n, complex), role, np.ones(n), DT, RADIUS, 30 * np.sqrt(n / 12) - RADIUS,
                 GAIN, LEAD, 1.0, True, True, np.ones(n, bool)) == 0
    assert np.array_equal(z, before)


def test_a_pair_nearer_than_the_barrier_allows_is_counted_and_gets_no_closer():
    z = np.array([0.0 + 0j, 0.4 + 0j, -0.4 + 0j])  # robot 0 wedged between two, both nearer than d0
    role = np.array([MOVABLE, OBSTACLE, OBSTACLE], dtype=np.int8)
    before = z.copy()
    assert apply(z, before, np.array([0.3, 0, 0], dtype=complex), role, np.ones(3), 1.0, RADIUS, LIMIT,
                 GAIN, LEAD, 1.0, True, False, np.ones(3, bool)) == 1
    assert abs(z[1] - z[0]) >= 0.4 - 1e-12 and abs(z[2] - z[0]) >= 0.4 - 1e-12


@settings(max_examples=150, deadline=None)
@given(n=st.integers(2, 300), spread=st.floats(0.5, 15.0), seed=st.integers(0, 2**32 - 1),
       sequential=st.booleans(), gain=st.sampled_from([0.0, 0.2, 0.5, 1.0]))
def test_the_grid_and_the_scan_of_all_robots_give_the_same_steps_bit_for_bit(n, spread, seed, sequential, gain):
    # five steps: from the second on, the grid skips the standing robots nobody came near
    rng = np.random.default_rng(seed)
    z = spread * (rng.standard_normal(n) + 1j * rng.standard_normal(n)) + 0.7 * LIMIT
    z[rng.random(n) < 0.05] = z[0]  # coincident robots: infeasible problems too
    z[np.abs(z) > LIMIT] *= LIMIT / np.abs(z[np.abs(z) > LIMIT])
    role = rng.choice(np.array([ABSENT, MOVABLE, MOVABLE, MOVABLE, OBSTACLE], dtype=np.int8), size=n)
    speed = rng.uniform(0.3, 2.0, n)
    a, b = z.copy(), z.copy()
    flags_a, flags_b = np.ones(n, bool), np.ones(n, bool)
    args = (role, speed, DT, RADIUS, LIMIT, gain, LEAD, 1.0, sequential)
    for _ in range(5):
        want = speed * DT * np.exp(1j * rng.uniform(0, 2 * np.pi, n)) * (rng.random(n) < 0.2)
        assert apply(a, a.copy(), want, *args, True, flags_a) == apply(b, b.copy(), want, *args, False, flags_b)
        assert np.array_equal(a, b) and np.array_equal(flags_a, flags_b)
    assert np.all(np.abs(a[role == MOVABLE]) <= LIMIT + 1e-12)


def test_paper_uses_the_published_filter_and_overlap_is_one_setting_away(paper):
    assert (paper.safety.filter, paper.safety.gain, paper.safety.speed_term, paper.safety.order) == (
        "cbf", 0.5, 0.5, "index")
    assert paper.replace({"safety.filter": "overlap"}).safety.filter == "overlap"


def test_the_filter_slows_active_robots_but_never_lets_a_pair_touch(short, watch):
    from colony_abm.core.model import ColonyModel

    model = ColonyModel(short, seed=2)
    nearest = []

    def measure(m, k):
        z = m.swarm.z[m.role != ABSENT]
        gaps = np.abs(z[:, None] - z[None, :]) + np.eye(z.size) * 99
        nearest.append(gaps.min())

    watch(model, measure)
    model.run()
    assert min(nearest) >= D0 - 1e-9 and model.unresolved_steps == 0
    assert model.swarm.distance.max() < 0.9 * short.time.horizon


@pytest.mark.parametrize(("setting", "message"), [
    ("safety.gain=-0.5", "safety.gain: must be >= 0, got -0.5"),
    ("safety.filter=magic", "safety.filter: must be one of cbf, overlap, got 'magic'"),
    ("safety.order=random", "safety.order: must be one of index, simultaneous"),
    ("safety.speed_term=-1", "safety.speed_term: must be >= 0"),
    ("safety.aim=0", "safety.aim: must be > 0"),
    ("timing.delivery=later", "timing.delivery: must be one of next_step, on_entry"),
    ("timing.redecision=never", "timing.redecision: must be one of step_start, after_delivery"),
    ("timing.draft_moves=2", "timing.draft_moves: must be a string"),
])
def test_bad_safety_and_timing_settings_are_one_line_errors_exit_2(tmp_path, setting, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load("paper", dict([parse_override(setting)]))
    proc = subprocess.run([sys.executable, "-m", "colony_abm.commands.main", "run", "paper", "--set", setting,
                           "--out", str(tmp_path / "never")], capture_output=True, text=True, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in proc.stderr


def test_either_filter_gives_the_same_table_on_every_executor(tmp_path):
    spec = {"name": "filters", "scenario": "paper", "seed": 5, "replicates": 2,
            "set": {"time.horizon": 60.0, "time.steps": 61, "recruit.time": 30.0},
            "factors": {"safety.filter": ["cbf", "overlap"]}}
    serial = run_experiment(spec, tmp_path / "serial", executor="serial")
    pooled = run_experiment(spec, tmp_path / "pool", executor="pool", workers=2)
    pd.testing.assert_frame_equal(pooled, serial)
    assert sorted(serial["safety.filter"].unique()) == ["cbf", "overlap"]


def plain_step(z, want, role, speed, dt, limit, sequential):
    """One step of the filter by the plain-Python rules (core/agents/safety.py: every constraint, no lens)."""
    from colony_abm.core.agents import safety

    start, now, roles = z.tolist(), z.tolist(), role.tolist()
    for i in range(z.size):
        if role[i] != MOVABLE:
            continue
        a = complex(want[i]) * (1.0 / dt)
        u, length, _ = safety.filtered_velocity(i, a, now if sequential else start, roles, GAIN, 4 * RADIUS**2,
                                                LEAD, limit)
        if length > speed[i]:
            u *= speed[i] / length
        if u != 0.0:
            now[i] = safety.into_circle(start[i] + u * dt, limit)
    return np.array(now)


@pytest.mark.parametrize("sequential", [True, False])
def test_a_scratch_lent_to_every_step_whatever_it_held_gives_the_plain_rules_steps(sequential):
    # the kernel makes the filter's scratch once per call and lends it to every step (apply_with): what
    # it holds on entry never matters; 12 robots scanned (the paper's path), some standing, a few pressed
    rng = np.random.default_rng(11)
    z = 2.0 * (rng.standard_normal(12) + 1j * rng.standard_normal(12))
    z[:3] = z[3] + np.array([0.5, -0.6j, 0.4 + 0.3j])  # nearer a neighbour than d0
    role = np.full(12, MOVABLE, dtype=np.int8)
    role[[4, 9]] = ABSENT, OBSTACLE
    speed = rng.uniform(0.8, 1.0, 12)
    normals, rhs = np.full(13, np.nan + 1j * np.nan), np.full(13, np.nan)  # the same scratch for every step
    ours, flags = z.copy(), np.ones(12, bool)
    for _ in range(20):
        want = speed * DT * np.exp(1j * rng.uniform(0, 2 * np.pi, 12)) * (rng.random(12) < 0.6)
        expected = plain_step(ours, want, role, speed, DT, LIMIT, sequential)
        apply_with(ours, ours.copy(), want, role, speed, DT, RADIUS, LIMIT, GAIN, LEAD, 1.0, sequential, False, flags,
                   normals, rhs)
        assert np.array_equal(ours.view(np.uint64), expected.view(np.uint64))
    assert not np.isnan(rhs[:3]).any() and np.abs(ours - z).max() > 1.0  # the scratch was used, the robots moved


@pytest.mark.parametrize("sequential", [True, False])
def test_in_a_crowd_the_lens_and_the_strips_give_every_constraint_s_answer_bit_for_bit(sequential):
    # 400 robots packed 1 m apart, all heading out at full speed (the jam of paper@10000 at t = 250 s), a few
    # pairs nearer than d0 (infeasible problems: the whole problem is solved); three steps
    rng = np.random.default_rng(7)
    side = np.arange(20) - 9.5
    z = (side[:, None] + 1j * side[None, :]).ravel() + 0.05 * (rng.standard_normal(400) + 1j * rng.standard_normal(400))
    z[rng.choice(400, 6, replace=False)] += 0.45  # some now nearer a neighbour than d0
    role = np.full(400, MOVABLE, dtype=np.int8)
    role[rng.choice(400, 10, replace=False)] = OBSTACLE
    speed = rng.uniform(0.8, 1.0, 400)
    limit = 100.0
    ours, flags = z.copy(), np.ones(400, bool)
    for _ in range(3):
        heading = ours / np.abs(ours) * np.exp(1j * rng.uniform(-0.5, 0.5, 400))
        want = speed * DT * heading * (rng.random(400) < 0.95)
        expected = plain_step(ours, want, role, speed, DT, limit, sequential)
        apply(ours, ours.copy(), want, role, speed, DT, RADIUS, limit, GAIN, LEAD, 1.0, sequential, True, flags)
        assert np.array_equal(ours.view(np.uint64), expected.view(np.uint64))
    assert np.abs(ours - z).max() > 0.5  # the crowd moved


def test_the_strips_search_a_region_holding_every_constraint_the_lens_keeps():
    # _behind and _ahead bound where a kept constraint's robot can lie (the strips search no farther):
    # every robot _pair files for a moving robot at the origin is inside both bounds, and the disc
    # leaves out much of the reach circle (the search's saving)
    from colony_abm.core.motion.barrier import LENS, _ahead, _behind, _pair

    rng = np.random.default_rng(3)
    gain2, contact2 = GAIN**2, 4 * RADIUS**2
    normals, rhs = np.empty(1, np.complex128), np.empty(1)
    kept_total = 0
    for speed in (1e-3, 0.1, 0.5, 1.0):
        a = speed * np.exp(1j * rng.uniform(0, 2 * np.pi))
        lens, far = speed * (1 + LENS), reach(speed, gain2, contact2, LEAD)
        offset, radius = _ahead(speed, speed, far, gain2, contact2, LEAD, lens)
        back = _behind(speed, speed, far, gain2, contact2, LEAD, lens)
        assert radius < far
        q = (rng.uniform(-1, 1, 20000) + 1j * rng.uniform(-1, 1, 20000)) * (far + 1)
        for dp in q:
            if _pair(0j, dp, speed, far * far, gain2, contact2, LEAD, normals, rhs, 0, a, lens):
                kept_total += 1
                ahead = (dp * np.conj(a)).real / speed
                assert abs(dp - a / speed * offset) <= radius and -ahead <= back and abs(dp) <= far
    assert kept_total > 1000


@pytest.mark.parametrize("sequential, late", [(True, False), (False, True)])
def test_the_fused_scan_step_gives_the_general_step_bit_for_bit(sequential, late):
    # kinematics.scanned_step (the kernel's step for the CBF over every robot, the filter fused) against
    # kinematics.step on random swarms of the paper's size: foragers, returners, idle robots, some pressed
    # nearer than d0, absent and obstacle robots; 30 steps of two copies, every block compared bit for bit
    from colony_abm.core.motion import kinematics
    from colony_abm.core.world.switching import State

    c = kinematics.constants(load("paper"), DT)
    c[kinematics.SEQUENTIAL], c[kinematics.LATE] = float(sequential), float(late)
    assert kinematics.scanned(c)
    seen = np.zeros(3)  # over all swarms: the problems left unresolved, the events raised, the distance moved
    for seed in range(6):
        rng = np.random.default_rng(seed)
        n = 12
        points = np.zeros((4, n), dtype=np.complex128)
        points[0] = 6.0 * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
        points[0, :4] = points[0, 4] + np.array([0.4, -0.4, 0.4j, -0.4j])  # robot 4 boxed in nearer than d0
        points[1] = 10.0 * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
        reals = np.zeros((5, n))
        reals[2] = rng.uniform(0.8, 1.0, n)
        codes = np.zeros((3, n), dtype=np.int8)
        codes[0] = rng.choice(np.array([State.IDLE, State.FORAGE, State.FORAGE, State.RETURN], dtype=np.int8), n)
        codes[1] = rng.choice(np.array([MOVABLE] * 6 + [ABSENT, OBSTACLE], dtype=np.int8), n)
        codes[0, :5], codes[1, :5] = State.FORAGE, MOVABLE  # infeasible problems: raised right-hand sides
        flags = np.ones((2, n), dtype=bool)
        flags[0] = rng.random(n) < 0.5
        sources = 12.0 * np.exp(2j * np.pi * rng.random(6))
        blocks = [(points, reals, codes, flags, np.zeros(n, dtype=np.int64))]
        blocks.append(tuple(b.copy() for b in blocks[0]))
        scratch = np.full(n + 1, np.nan + 1j * np.nan), np.full(n + 1, np.nan)
        for _ in range(30):
            reals[4] = blocks[1][1][4] = rng.random(n)
            general = kinematics.step(*blocks[0], sources, c, *scratch)
            fused = kinematics.scanned_step(*blocks[1], sources, c, *scratch)
            assert general == fused
            seen[:2] += general[0], general[2]
            for one, other in zip(blocks[0], blocks[1], strict=True):
                assert np.array_equal(one.view(np.uint8), other.view(np.uint8))
        seen[2] += reals[1].sum()
    assert seen.min() > 0.0, seen
