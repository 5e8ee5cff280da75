"""Synthetic batch result sets with known truth, for testing the report's statistics and verdicts."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from colony_abm.report.data import ResultSet

N = 12


def result_set(*, runs: int = 200, p_fail: dict | None = None, gap: float = 0.5,
               compensation: dict | None = None, cost_rho: float | None = None, seed: int = 0,
               recruited=(0, 3, 6, 9), choices=("random", "foragers_first"),
               mechanisms=("negative_feedback", "positive_feedback"), with_timeseries: bool = False,
               regimes: tuple[str, ...] | None = None, kind: Callable | None = None,
               cascade_possible: Callable | None = None, extra_factor: tuple[str, list] | None = None) -> ResultSet:
    """Runs per (regime, choice, recruited, replicate) for every mechanism, with common random numbers.

    ``p_fail[mech](k, choice)`` (or ``(k, choice, regime)`` with ``regimes``) gives P(fail); runs
    that differ only in the mechanism share their seed and the uniform draw that decides failure.
    ``gap``: mean of n_active - n* per run; ``compensation[mech]``: extra active robots after a
    removal, beyond the control's rate applied to the robots that remain; ``cost_rho``: mean
    Spearman(cost, start) (None: no column). ``kind(mech, k, choice, regime)`` names a failed run's
    ``failure_kind`` (None: no such column); ``cascade_possible(mech, regime)`` is the theory's
    flag (None: no column). ``extra_factor = (name, levels)`` adds a factor whose
    level is drawn per run and does nothing.
    """
    rng = np.random.default_rng(seed)
    p_fail = p_fail or {}
    compensation = compensation or {}
    rows = []
    cells = [(g, c, k, r) for g in (regimes or (None,)) for c in choices for k in recruited for r in range(runs)]
    for point, (regime, choice, k, r) in enumerate(cells):
        u = rng.random()
        for mech in mechanisms:
            fn = p_fail.get(mech, lambda *a: 0.0)
            p = fn(k, choice, regime) if regimes else fn(k, choice)
            failed = u < p
            before = rng.normal(3.0, 0.3)
            after = before * (N - k) / N + (compensation.get(mech, 0.0) if k > 0 else 0.0) + rng.normal(0, 0.1)
            star = rng.normal(2.5, 0.3)
            t_fail = rng.uniform(900, 1800) if failed else np.nan
            row = {
                "run": len(rows), "key": f"{regime}|{mech}|{choice}|{k}|{r}", "replicate": r, "seed": point,
                "mechanism": mech, "recruit.choice": choice, "recruit.count": k,
                "survived": not failed, "failure_time": t_fail,
                "t_end": t_fail if failed else 1800.0, "mean_n_active": star + gap + rng.normal(0, 0.2),
                "mean_n_star": star, "recruitment0_time": 900.0,
                "recruitment0_before_mean_n_active": before, "recruitment0_after_mean_n_active": after,
                "recruitment0_after_mean_system_energy": rng.normal(40, 5), "recruited": k,
            }
            if regimes:
                row["regime"] = regime
            if kind is not None:
                row["failure_kind"] = kind(mech, k, choice, regime) if failed else "survived"
            if cascade_possible is not None:
                row["cascade_possible"] = bool(cascade_possible(mech, regime))
            if cost_rho is not None:
                row["cost_start_correlation"] = np.clip(rng.normal(cost_rho, 0.2), -1, 1)
            if extra_factor is not None:
                row[extra_factor[0]] = extra_factor[1][rng.integers(len(extra_factor[1]))]
            rows.append(row)
    summary = pd.DataFrame(rows)
    ts = _timeseries(summary, rng, seed) if with_timeseries else None
    factors = ["mechanism", "recruit.choice", "recruit.count"] + (["regime"] if regimes else [])
    factors += [extra_factor[0]] if extra_factor else []
    manifest = {"experiment": "synthetic", "factors": factors,
                "runs": len(summary), "replicates": runs, "seed": seed, "design": "grid",
                "base_scenario": {"name": "paper", "robots": {"count": N}, "time": {"horizon": 1800.0},
                                  "mechanism": {"name": "negative_feedback",
                                                "params": {"cost": 1.0, "kappa": 0.25, "lambda": 5.5}}}}
    return ResultSet(summary, ts, pd.DataFrame(columns=["key", "error"]), manifest)


def _timeseries(summary: pd.DataFrame, rng: np.random.Generator, seed: int, every: int = 30) -> pd.DataFrame:
    """Decimated rows (every ``every`` s and the last) for 60 runs; a failed run ends at its failure time.

    A failed run's energy falls linearly from its 900 s level to 0 at its failure, and its last
    row, at the failure instant, is off the grid, as the recorder writes it.
    """
    grid = np.arange(0.0, 1800.0 + 1e-9, every)
    frames = []
    for row in summary.sample(min(60, len(summary)), random_state=seed).itertuples():
        t = grid if row.survived else np.r_[grid[grid < row.failure_time], row.failure_time]
        energy = 50 + 10 * np.sin(t / 300) + rng.normal(0, 2, t.size)
        if not row.survived:
            fall = t >= 900
            energy[fall] = energy[fall][0] * (row.failure_time - t[fall]) / (row.failure_time - 900)
        frames.append(pd.DataFrame({"run": row.run, "key": row.key, "t": t, "system_energy": energy,
                                    "n_active": 3, "n_star": 2.5}))
    return pd.concat(frames, ignore_index=True)


TASKS = ("forage", "survey")


def two_task_result_set(failures: dict[tuple[str, int], tuple[int, str, float]], *, runs: int = 100,
                        recruited=(0, 6), removal: float = 600.0,
                        robots: Callable[[str, int, str, int], tuple[float, float]] | None = None) -> ResultSet:
    """A two-task batch: every mechanism in ``failures`` (and negative feedback) x ``recruited`` x ``runs``.

    ``failures[(mech, k)] = (count, task, t)``: replicates 0..count-1 fail, by ``task``, at ``t`` s
    (runs of the same replicate share their seed, so the first failures of two mechanisms pair up).
    ``robots(mech, k, task, replicate) -> (mean_n_task, mean_n_star)`` (default 3 and 2.5).
    """
    robots = robots or (lambda *_: (3.0, 2.5))
    names = sorted({m for m, _ in failures} | {"tasks_negative_feedback"})
    rows = []
    for mech in names:
        for k in recruited:
            count, task, t = failures.get((mech, k), (0, "", 0.0))
            for r in range(runs):
                fails = r < count
                row = {"run": len(rows), "key": f"{mech}|{k}|{r}", "replicate": r, "seed": r + 1000 * k,
                       "mechanism": mech, "recruit.count": k, "survived": not fails,
                       "failure_time": t if fails else np.nan, "t_end": t if fails else 1800.0,
                       "recruitment0_time": removal, "failed_task": task if fails else None}
                for name in TASKS:
                    row[f"survived_{name}"] = not (fails and task == name)
                    row[f"mean_n_task_{name}"], row[f"mean_n_star_{name}"] = robots(mech, k, name, r)
                rows.append(row)
    manifest = {"experiment": "synthetic_tasks", "factors": ["mechanism", "recruit.count"], "runs": len(rows),
                "replicates": runs, "design": "grid",
                "base_scenario": {"name": "paper_two_tasks", "robots": {"count": N}, "time": {"horizon": 1800.0},
                                  "tasks": {"names": list(TASKS)}}}
    return ResultSet(pd.DataFrame(rows), None, pd.DataFrame(columns=["key", "error"]), manifest)
