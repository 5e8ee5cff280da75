"""The compiled motion's shortcuts past the hypotenuse decide exactly as ``abs`` (the C library's ``hypot``) does."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from colony_abm.core.motion.foraging import _nearest, _toward, _within


def _scan(p: complex, sources: np.ndarray) -> tuple[int, float]:
    """The rule in plain Python: the first source of least abs(source - p)."""
    best, index = np.inf, -1
    for j, s in enumerate(sources.tolist()):
        d = abs(s - p)
        if d < best:
            best, index = d, j
    return index, best


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.sampled_from([1e-3, 1.0, 30.0, 1e4]))
def test_the_nearest_source_and_its_distance_are_the_hypotenuse_scan_s_ties_and_near_ties_included(seed, n, spread):
    rng = np.random.default_rng(seed)
    p = complex(*(spread * rng.standard_normal(2)))
    sources = p + spread * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    # near ties: the first source's offset turned by a quarter or a half turn, or scaled by a few ulps
    for k in range(1, n):
        pick = rng.integers(4)
        d = sources[0] - p
        if pick == 0:
            sources[k] = p + d * 1j
        elif pick == 1:
            sources[k] = p - d
        elif pick == 2:
            sources[k] = p + d * (1.0 + rng.integers(-4, 5) * 2.0**-52)
    sources[rng.random(n) < 0.2] = complex(np.inf, np.inf)  # away
    assert _nearest(p, sources) == _scan(p, sources)


@settings(max_examples=200, deadline=None)
@given(st.floats(1e-6, 1e6), st.floats(0.0, 2 * np.pi), st.integers(-8, 8), st.sampled_from([0.5, 1.0, 1.0, 2.0]))
def test_within_is_the_hypotenuse_s_test_at_and_around_the_boundary(reach, angle, ulps, scale):
    delta = complex(np.cos(angle), np.sin(angle)) * reach * scale * (1.0 + ulps * 2.0**-52)
    assert _within(delta, reach) == (abs(delta) <= reach)
    capped = delta if abs(delta) <= reach else delta * (reach / abs(delta))
    assert _toward(delta, reach) == capped


def test_within_falls_back_to_the_hypotenuse_for_tiny_huge_and_odd_values():
    for delta, reach in [(1e-160 + 1e-160j, 1e-159), (1e300 + 0j, 1e301), (complex(np.nan, 0.0), 1.0),
                         (complex(np.inf, np.nan), 1.0), (0j, 0.0), (1 + 1j, -1.0), (0.6 + 0.8j, 1.0)]:
        assert _within(delta, reach) == (abs(delta) <= reach)
