"""The compiled hypot is the C library's, bit for bit, and the kernel's abs(z) takes it only where it is.

colony_abm.mechanisms.hypot replicates GNU libc's ``hypot`` (2.35 and later, the kernel
without FMA). Its values are compared with the C library's as Numba calls it (a compiled
``abs(complex)``), as Python's ``abs`` of a complex calls it (finite values: Python answers
non-finite ones itself) and as ctypes calls it, down to the NaNs' payloads. Python's own
``math.hypot`` is another algorithm (not the C library's) and is never the reference.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import platform
import struct
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from numba import njit

import colony_abm
from colony_abm.mechanisms import hypot

_libc, _version = platform.libc_ver()
GLIBC_2_35 = _libc == "glibc" and tuple(int(p) for p in _version.split(".")[:2]) >= (2, 35)
pytestmark = pytest.mark.skipif(not GLIBC_2_35, reason="the replica is GNU libc 2.35's hypot")

LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
LIBM.hypot.restype, LIBM.hypot.argtypes = ctypes.c_double, [ctypes.c_double, ctypes.c_double]


@njit
def _library(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = abs(complex(x[i], y[i]))  # Numba's abs: a call of the C library's hypot
    return out


def _float(bits: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


def _bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).view(np.uint64)


def _spread(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n pairs: a quarter of random bit patterns (NaNs, infinities, subnormals among them), a quarter over
    every exponent, a quarter with the parts' ratio over 2^-70 .. 2^70, a quarter of the size runs meet."""
    q = n // 4
    raw = rng.integers(0, 2**64, (2, q), dtype=np.uint64).view(np.float64)
    signs = rng.choice([-1.0, 1.0], (2, q))
    wide = signs * np.ldexp(rng.uniform(0.5, 1.0, (2, q)), rng.integers(-1075, 1025, (2, q)))
    base = signs[0] * np.ldexp(rng.uniform(0.5, 1.0, q), rng.integers(-1070, 1020, q))
    with np.errstate(over="ignore"):  # a few overflow to infinity: inputs too
        ratio = np.ldexp(base, rng.integers(-70, 71, q)) * signs[1]
    near = signs * rng.uniform(0.0, 10.0, (2, q))
    return (np.concatenate([raw[0], wide[0], base, near[0]]), np.concatenate([raw[1], wide[1], ratio, near[1]]))


def _edges() -> list[float]:
    """Zeros, subnormals, the scaled paths' thresholds and their neighbours, the largest, infinities, NaNs."""
    values = [0.0, 5e-324, 2.0**-1074 * 3, 2.0**-1022, hypot.TINY, hypot.LARGE, 1.0, 3.0, 1.7976931348623157e308,
              math.inf, math.nan, _float(0x7FF0000000000001), _float(0x7FF4000000000000),
              _float(0x7FF8000000000123), 2.0**-537, 2.0**537]
    values += [float(np.nextafter(v, 0.0)) for v in values[1:9]] + [float(np.nextafter(v, math.inf))
                                                                    for v in values[1:8]]
    return values + [-v for v in values]


def test_hypot_is_the_c_library_s_on_a_million_inputs_over_every_exponent_and_sign():
    x, y = _spread(np.random.default_rng(28), 1_000_000)
    assert np.array_equal(_bits(hypot.hypot_all(x, y)), _bits(_library(x, y)))


def test_hypot_is_python_s_abs_on_finite_values():
    x, y = _spread(np.random.default_rng(3), 40_000)
    finite = np.isfinite(x) & np.isfinite(y) & (np.maximum(abs(x), abs(y)) < 2.0**1020)
    z = np.empty(int(finite.sum()), dtype=np.complex128)
    z.real, z.imag = x[finite], y[finite]
    assert np.array_equal(_bits(hypot.hypot_all(z.real, z.imag)), _bits([abs(v) for v in z.tolist()]))


def test_every_special_pair_is_the_c_library_s_nan_payloads_included():
    values = _edges()
    x = np.array([a for a in values for _ in values])
    y = np.array([b for _ in values for b in values])
    expected = [LIBM.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)]
    got = hypot.hypot_all(x, y)
    assert np.array_equal(_bits(got), _bits(expected))
    assert np.array_equal(_bits(got), _bits(_library(x, y)))
    assert hypot.hypot(-0.0, 0.0) == 0.0 and math.copysign(1.0, hypot.hypot(-0.0, -0.0)) == 1.0
    assert hypot.hypot(math.inf, _float(0x7FF0000000000001)) != hypot.hypot(math.inf, _float(0x7FF0000000000001))
    assert hypot.hypot(-math.inf, math.nan) == math.inf


@pytest.mark.parametrize("scale", [1.0, 2.0**-600, 2.0**-480, 2.0**520, 2.0**900, 2.0**-1000])
def test_ratios_around_eps_and_equal_parts_are_the_c_library_s(scale):
    """ay <= ax EPS decides ax + ay alone: ratios a few ulps either side of 2^-54, at every scale."""
    rng = np.random.default_rng(int(math.log2(scale)) + 2000)
    ax = rng.uniform(1.0, 2.0, 2000) * scale
    ulps = rng.integers(-64, 65, 2000)
    ay = ax * hypot.EPS * (1.0 + ulps * 2.0**-52)
    for x, y in ((ax, ay), (ay, -ax), (ax, ax), (-ax, np.nextafter(ax, 0.0))):
        assert np.array_equal(_bits(hypot.hypot_all(x, y)), _bits(_library(x, y)))


@pytest.fixture
def choice():
    """The process's choice for absolute(), restored after the test."""
    before = hypot.in_use()
    yield
    hypot.use(before)


def test_absolute_is_abs_either_way(choice):
    rng = np.random.default_rng(5)
    z = rng.normal(0.0, 1.0, 5000) + 1j * rng.normal(0.0, 1.0, 5000)
    z[:4] = [0j, complex(math.inf, math.nan), complex(1e-320, 1e-320), complex(1e300, 1e300)]
    expected = _bits(_library(z.real, z.imag))
    for exact in (True, False):
        hypot.use(exact)
        assert hypot.in_use() is exact
        assert np.array_equal(_bits(hypot.absolute_all(z)), expected)


def test_the_probe_takes_the_replica_only_where_it_is_the_c_library_s(choice):
    assert hypot.probe()
    assert hypot.settle() is True and hypot.in_use()
    # another C library: CPython's own hypot (math.hypot), which differs from glibc's in the last bit
    assert not hypot.probe(lambda z: math.hypot(z.real, z.imag))
    values = hypot.probe_values()
    assert {"large", "tiny", "eps"} <= {"large" if abs(v.real) > hypot.LARGE else "tiny" if 0 < abs(v.imag) < hypot.TINY
                                        else "eps" if 0 < abs(v.imag) <= abs(v.real) * hypot.EPS else "common"
                                        for v in values.tolist()}


def test_a_run_is_the_same_with_the_replica_or_the_c_library_s_hypot(choice):
    scenario = colony_abm.load("paper", {"time.horizon": 250.0, "time.steps": 250, "human.recruitments": [
        {"time": 150.0, "count": 4, "choice": "random"}]})
    tables = []
    for exact in (True, False):
        hypot.settle()
        hypot.use(exact)
        result = colony_abm.run(scenario, seed=7)
        tables.append((result.timeseries, result.events))
    for a, b in zip(*tables, strict=True):
        pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert len(tables[0][1]) > 10, "the case must exercise the switching system"


@pytest.mark.slow
def test_hypot_is_the_c_library_s_on_forty_million_inputs():
    for seed in range(10):
        x, y = _spread(np.random.default_rng(100 + seed), 4_000_000)
        assert np.array_equal(_bits(hypot.hypot_all(x, y)), _bits(_library(x, y)))


CHOSEN = '''
import sys
from numba import njit
from colony_abm.mechanisms import hypot

@njit(cache=True)
def chosen():
    return hypot._exact()

hypot.use(sys.argv[1] == "on")
print(chosen(), chosen.stats.cache_hits and 1 or 0)
'''


def test_a_kernel_loaded_from_the_cache_reads_the_flag_of_the_process_it_runs_in(tmp_path):
    (tmp_path / "chosen.py").write_text(CHOSEN)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def ask(flag: str) -> str:
        return subprocess.run([sys.executable, str(tmp_path / "chosen.py"), flag], env=env, cwd=tmp_path,
                              capture_output=True, text=True, check=True).stdout.split()

    assert ask("on") == ["True", "0"]  # compiled here, and cached
    assert ask("off") == ["False", "1"]  # loaded from the cache: this process's flag
    assert ask("on") == ["True", "1"]
