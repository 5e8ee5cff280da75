"""Synthetic batch result sets with known truth, for testing the report's statistics and verdicts."""

from __future__ import annotations

import numpy as np
import pandas as pd

from colony_abm.report.data import ResultSet

N = 12


def result_set(*, runs: int = 200, p_fail: dict | None = None, gap: float = 0.5,
               share_change: dict | None = None, cost_rho: float | None = None, seed: int = 0,
               recruited=(0, 3, 6, 9), choices=("random", "foragers_first"),
               mechanisms=("negative_feedback", "positive_feedback"), with_timeseries: bool = False) -> ResultSet:
    """Runs per (mechanism, choice, recruited) point; ``p_fail[mech](k, choice)`` gives P(fail).

    ``gap``: mean of n_active - n* per run; ``share_change[mech]``: change in the share of robots
    foraging after recruitment; ``cost_rho``: mean Spearman(cost, start) (None: no column).
    """
    rng = np.random.default_rng(seed)
    p_fail = p_fail or {}
    share_change = share_change or {}
    rows = []
    for mech in mechanisms:
        for choice in choices:
            for k in recruited:
                p = p_fail.get(mech, lambda k, c: 0.0)(k, choice)
                for r in range(runs):
                    failed = rng.random() < p
                    before = rng.normal(3.0, 0.3)
                    after_share = before / N + share_change.get(mech, 0.0) + rng.normal(0, 0.02)
                    star = rng.normal(2.5, 0.3)
                    rows.append({
                        "run": len(rows), "key": f"{mech}|{choice}|{k}|{r}", "replicate": r, "seed": len(rows),
                        "mechanism": mech, "recruit.choice": choice, "recruit.count": k,
                        "survived": not failed, "failure_time": rng.uniform(900, 1800) if failed else np.nan,
                        "t_end": 1800.0, "mean_n_active": star + gap + rng.normal(0, 0.2), "mean_n_star": star,
                        "recruitment0_time": 900.0,
                        "recruitment0_before_mean_n_active": before,
                        "recruitment0_after_mean_n_active": after_share * (N - k),
                        "recruitment0_after_mean_system_energy": rng.normal(40, 5),
                        "recruited": k,
                        **({"cost_start_correlation": np.clip(rng.normal(cost_rho, 0.2), -1, 1)}
                           if cost_rho is not None else {}),
                    })
    summary = pd.DataFrame(rows)
    ts = None
    if with_timeseries:
        t = np.linspace(0, 1800, 61)
        ts = pd.concat([pd.DataFrame({"run": row.run, "key": row.key, "t": t,
                                      "system_energy": 50 + 10 * np.sin(t / 300) + rng.normal(0, 2, t.size),
                                      "n_active": 3, "n_star": 2.5})
                        for row in summary.sample(60, random_state=seed).itertuples()], ignore_index=True)
    manifest = {"experiment": "synthetic", "factors": ["mechanism", "recruit.choice", "recruit.count"],
                "runs": len(summary), "replicates": runs, "seed": seed, "design": "grid",
                "base_scenario": {"name": "paper", "robots": {"count": N}, "time": {"horizon": 1800.0}}}
    return ResultSet(summary, ts, pd.DataFrame(columns=["key", "error"]), manifest)
