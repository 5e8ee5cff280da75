"""One explicit generator per run: same seed, same tables; another seed, another run."""

from __future__ import annotations

import pandas as pd
import pytest

from colony_abm import run


@pytest.mark.parametrize("safety", ["cbf", "overlap"])
def test_same_seed_gives_identical_tables(short, safety):
    short = short.replace({"safety.filter": safety})
    a, b = run(short, seed=42), run(short, seed=42)
    pd.testing.assert_frame_equal(a.timeseries, b.timeseries)
    pd.testing.assert_frame_equal(a.events, b.events)
    assert a.summary == b.summary


def test_another_seed_differs(short):
    a, b = run(short, seed=42), run(short, seed=43)
    assert not a.timeseries.equals(b.timeseries)


def test_no_global_random_state_is_used(short):
    import random

    import numpy as np

    random.seed(1)
    np.random.seed(1)
    a = run(short, seed=7)
    random.seed(2)
    np.random.seed(2)
    b = run(short, seed=7)
    pd.testing.assert_frame_equal(a.timeseries, b.timeseries)
