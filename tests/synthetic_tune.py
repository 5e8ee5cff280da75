"""A synthetic tuning problem with a known optimum, answered without simulating (for tests of `tune`).

With a = lambda / 8 and b = kappa / 0.7 (both in [0, 1]): replicate r survives
when its uniform draw u_r (from its seed: common to every trial) is below
a + b - 0.5, and its effort is a + 2 b. Least effort with P(survive) >= 0.9
is at a = 1 and b as small as the constraint allows: b = q - 0.5 for q the
18th smallest of the 20 draws (:func:`optimum`; about 0.4 in expectation).
"""

from __future__ import annotations

import time

import numpy as np

from colony_abm.batch.experiment import Run
from colony_abm.batch.worker import ChunkResult

TEXT = """
name = "synthetic"
scenario = "paper"
seed = 5
replicates = 20
budget = {budget}

[parameters]
"mechanism.params.lambda" = {{ low = 0.0, high = 8.0 }}
"mechanism.params.kappa" = {{ low = 0.0, high = 0.7 }}

[objective]
minimize = "forage_robot_seconds"
constraints = [{{ output = "survived", at_least = 0.9 }}]
"""


def evaluate(runs: list[Run], pause: float = 0.0) -> ChunkResult:
    """The synthetic answer for a trial's runs, as rows a worker would give back."""
    result = ChunkResult()
    for run in runs:
        a = run.factors["mechanism.params.lambda"] / 8.0
        b = run.factors["mechanism.params.kappa"] / 0.7
        u = draw(run.seed)
        result.rows.append({"run": run.index, "key": run.key, "replicate": run.replicate, "seed": run.seed,
                            **run.factors, "survived": bool(u < a + b - 0.5), "forage_robot_seconds": a + 2 * b})
    time.sleep(pause)
    return result


def draw(seed: int) -> float:
    return float(np.random.default_rng(np.random.SeedSequence(seed)).random())


def optimum(root_seed: int = 5, replicates: int = 20, survive: float = 0.9) -> tuple[float, float, float]:
    """The exact optimum under the replicates' draws: (lambda, kappa, effort)."""
    from colony_abm.batch import seeds

    u = sorted(draw(seeds.run_seed(root_seed, seeds.run_key({}, r))) for r in range(replicates))
    q = u[int(np.ceil(survive * replicates)) - 1]  # a + b - 0.5 just above it: that many survive
    b = max(0.0, q - 0.5)
    return 8.0, 0.7 * b, 1.0 + 2.0 * b


def slow(runs: list[Run]) -> ChunkResult:
    return evaluate(runs, pause=0.15)


if __name__ == "__main__":  # python synthetic_tune.py FILE OUT: the slow search, to be killed
    import sys

    from colony_abm.tune import tune

    tune(sys.argv[1], sys.argv[2], slow, resume=True)
