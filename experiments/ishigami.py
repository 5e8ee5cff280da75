"""The Ishigami function through the sensitivity code path: Sobol' indices and Morris mu* against the analytic values.

    .venv/bin/python experiments/ishigami.py
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from test_sensitivity import FACTORS, analytic, as_summary, exact_mu_star

from colony_abm.batch import design, sampling
from colony_abm.stats.sensitivity import morris_effects, point_outputs, sobol_indices


def main() -> None:
    first, total = analytic()
    points = design.points(design.Design("saltelli", 2048), FACTORS, root_seed=11)
    summary, y = as_summary(points)
    sobol = sobol_indices(list(FACTORS), point_outputs(summary, y, 1, len(points)), seed=3).set_index("factor")
    print(f"Sobol' (Saltelli design, N = 2048, {len(points)} evaluations)")
    for name in FACTORS:
        row = sobol.loc[name]
        print(f"  {name}: S1 {row['S1']:.3f} [{row['S1 low']:.3f}, {row['S1 high']:.3f}] analytic {first[name]:.3f};"
              f"  ST {row['ST']:.3f} [{row['ST low']:.3f}, {row['ST high']:.3f}] analytic {total[name]:.3f}")
    exact = exact_mu_star(8)
    points = design.points(design.Design("morris", 60), FACTORS, root_seed=5, options={"levels": 8})
    summary, y = as_summary(points)
    unit = sampling.Spec("morris", 60, tuple(FACTORS), 5, levels=8).unit()
    morris = morris_effects(list(FACTORS), unit, point_outputs(summary, y, 1, len(points)), levels=8, seed=2)
    print(f"Morris (60 trajectories, 8 levels, {len(points)} evaluations)")
    for row in morris.itertuples(index=False):
        print(f"  {row.factor}: mu* {row[2]:.3f} (exact on the grid {exact[row.factor]:.3f}), sigma {row.sigma:.3f}")


if __name__ == "__main__":
    main()
