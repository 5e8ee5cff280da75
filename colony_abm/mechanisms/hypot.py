"""The C library's ``hypot`` in compiled code, bit for bit, and a complex ``abs`` that takes it where it is exact.

A complex ``abs`` (Python's and Numba's alike) is a call of the C library's
``hypot``: about a quarter of the compiled kernel's time in a ``paper``
replicate, most of it the call itself. :func:`hypot` is GNU libc's (2.35 and
later, ``sysdeps/ieee754/dbl-64/e_hypot.c``, the kernel without FMA; read from
this machine's ``hypot@@GLIBC_2.35``) operation for operation, so LLVM inlines
it. With ax >= ay the magnitudes of x and y:

- a non-finite input: +inf if either is infinite and neither a signalling
  NaN, else x + y (a NaN: the first NaN of x, y, made quiet, as the CPU adds);
- ax > 2^511: ax + ay if ay <= ax 2^-54, else the kernel on both times 2^-600,
  times 2^600;
- ay < 2^-459: ax + ay if ax >= ay 2^54, else the kernel on both times 2^600,
  times 2^-600;
- ax + ay if ay <= ax 2^-54; else the kernel: h = sqrt(ax^2 + ay^2), less the
  correction (t1 + t2) / 2h of its rounding (Borges 2019).

:func:`absolute` is the kernel's ``abs(z)``: :func:`hypot` when this process's
C library gives its values (:func:`probe`, asked once per process by
:func:`settle` when the first run's kinematic constants are made; another
glibc, musl or macOS's gives others), else ``abs(z)`` itself, a branch the CPU
always predicts. Both give the same values here: the choice changes the cost,
never a run. It is read at run time from a process-wide flag (an external
symbol the JIT links by name: a kernel loaded from Numba's cache asks the
process it runs in, never the one that compiled it); it starts at abs(z).
"""

from __future__ import annotations

import ctypes
import functools
import math
from collections.abc import Callable

import numpy as np
from llvmlite import binding, ir
from numba import njit
from numba.core import types
from numba.extending import intrinsic

DBL_MAX = 1.7976931348623157e308
LARGE = 2.0**511  # above it the squares may overflow: scaled by SCALE
TINY = 2.0**-459  # below it the squares may underflow: scaled by 1 / SCALE
SCALE = 2.0**-600
EPS = 2.0**-54  # ay at most ax EPS: ax + ay is the answer
QUIET = 0x0008000000000000  # a NaN's quiet bit
EXPONENT, MANTISSA = 0x7FF0000000000000, 0x000FFFFFFFFFFFFF

_SYMBOL = "colony_abm_hypot_exact"
_FLAG = ctypes.c_int64(0)  # 1: absolute() takes hypot(); lives as long as the module
binding.add_symbol(_SYMBOL, ctypes.addressof(_FLAG))


@intrinsic
def _exact(typingctx):
    """Whether :func:`absolute` takes :func:`hypot`: the process's flag, loaded at every call."""
    def codegen(context, builder, signature, args):
        flag = builder.module.globals.get(_SYMBOL)  # one declaration per LLVM module
        if flag is None:
            flag = ir.GlobalVariable(builder.module, ir.IntType(64), _SYMBOL)
        return builder.icmp_signed("!=", builder.load(flag), ir.Constant(ir.IntType(64), 0))

    return types.boolean(), codegen


@intrinsic
def _bits(typingctx, x):
    """The IEEE bits of float64 x, as an int64."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _float(typingctx, b):
    """The float64 of IEEE bits b."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@njit(cache=True)
def _signalling(x: float) -> bool:
    b: int = _bits(x)  # type: ignore[call-arg]
    return (b & EXPONENT) == EXPONENT and (b & QUIET) == 0 and (b & MANTISSA) != 0


@njit(cache=True)
def _nan_sum(x: float, y: float) -> float:
    """x + y when one is a NaN, as the CPU's addition gives it: the first NaN, its quiet bit set."""
    b: int = _bits(x if x != x else y)  # type: ignore[call-arg]
    return _float(b | QUIET)


@njit(cache=True)
def _non_finite(x: float, y: float) -> float:
    if (abs(x) > DBL_MAX or abs(y) > DBL_MAX) and not _signalling(x) and not _signalling(y):
        return math.inf
    return _nan_sum(x, y)


@intrinsic
def _divide(typingctx, a, b):
    """a / b as the CPU divides, without Numba's test of b = 0 (the kernel's b is never 0)."""
    def codegen(context, builder, signature, args):
        return builder.fdiv(args[0], args[1])

    return types.float64(types.float64, types.float64), codegen


@njit(cache=True, inline="always")
def _kernel(ax: float, ay: float) -> float:
    """sqrt(ax^2 + ay^2) corrected for its rounding; ax >= ay > 0, no square under- or overflows."""
    h = math.sqrt(ax * ax + ay * ay)
    if h <= 2.0 * ay:
        delta = h - ay
        t1 = ax * (2.0 * delta - ax)
        t2 = (delta - 2.0 * (ax - ay)) * delta
    else:
        delta = h - ax
        t1 = 2.0 * delta * (ax - 2.0 * ay)
        t2 = (4.0 * delta - ay) * ay + delta * delta
    return h - _divide(t1 + t2, 2.0 * h)  # type: ignore[call-arg]


@njit(cache=True)
def _every_path(x: float, y: float) -> float:
    """:func:`hypot` in glibc's order of tests (non-finite, large, tiny, then the common case)."""
    mx, my = abs(x), abs(y)
    if not (mx <= DBL_MAX and my <= DBL_MAX):
        return _non_finite(x, y)
    ax, ay = (my, mx) if my > mx else (mx, my)
    if ax > LARGE:
        if ay <= ax * EPS:
            return ax + ay
        return _kernel(ax * SCALE, ay * SCALE) * (1.0 / SCALE)
    if ay < TINY:
        if ax >= ay * (1.0 / EPS):
            return ax + ay
        return _kernel(ax * (1.0 / SCALE), ay * (1.0 / SCALE)) * SCALE
    if ay <= ax * EPS:
        return ax + ay
    return _kernel(ax, ay)


@njit(cache=True, inline="always")
def hypot(x: float, y: float) -> float:
    """GNU libc's hypot(x, y) (2.35 and later, without FMA), bit for bit on every input.

    Compiled into each caller: the common case (both finite, ax <= LARGE, ay >= TINY) inline,
    the others through :func:`_every_path`.
    """
    mx, my = abs(x), abs(y)
    ax, ay = (my, mx) if my > mx else (mx, my)
    if ax <= LARGE and ay >= TINY:  # false for a NaN or an infinity
        if ay <= ax * EPS:
            return ax + ay
        return _kernel(ax, ay)
    return _every_path(x, y)


@njit(cache=True, inline="always")
def absolute(z: complex) -> float:
    """abs(z): :func:`hypot` where it is this process's C library's (:func:`probe`), else abs(z) itself."""
    if _exact():  # type: ignore[call-arg]
        return hypot(z.real, z.imag)
    return abs(z)


@njit(cache=True)
def hypot_all(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """:func:`hypot` element by element."""
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = hypot(x[i], y[i])
    return out


@njit(cache=True)
def absolute_all(z: np.ndarray) -> np.ndarray:
    """:func:`absolute` element by element."""
    out = np.empty(z.size)
    for i in range(z.size):
        out[i] = absolute(z[i])
    return out


@njit(cache=True)
def _library_all(z: np.ndarray) -> np.ndarray:
    """Numba's own abs(z) (the C library's hypot) element by element."""
    out = np.empty(z.size)
    for i in range(z.size):
        out[i] = abs(z[i])
    return out


def probe_values() -> np.ndarray:
    """The complex values :func:`probe` asks about: every path of :func:`hypot`, and where forms differ.

    Random values over the exponents runs meet (1e-3 .. 1e3), a sweep of all exponents and of the ratios
    around EPS, the scaled paths' thresholds, equal parts and the hypotenuses whose correction changes the
    square root's last bit (where hypot's of other C libraries tend to differ).
    """
    rng = np.random.default_rng(20211207)
    near = rng.uniform(-1.0, 1.0, (2, 4096)) * 10.0 ** rng.uniform(-3.0, 3.0, (2, 4096))
    wide = np.ldexp(rng.uniform(0.5, 1.0, (2, 1024)), rng.integers(-1074, 1024, (2, 1024)))
    ratio = np.ldexp(1.0, rng.integers(-60, -48, 256)) * rng.uniform(0.9, 1.1, 256)
    base = rng.uniform(1.0, 2.0, 256)
    edges = np.array([LARGE, TINY, 2.0**-1022, 5e-324, 1.0, DBL_MAX / 2.0])
    edges = np.concatenate([edges, np.nextafter(edges, 0.0), np.nextafter(edges, np.inf)])
    x = np.concatenate([near[0], wide[0], base, edges, edges, edges, base, [DBL_MAX, 0.0, -0.0]])
    y = np.concatenate([near[1], wide[1], base * ratio, edges, np.roll(edges, 1), np.roll(edges, 6), base,
                        [1.0, 0.0, -0.0]])
    z = np.empty(x.size, dtype=np.complex128)
    z.real, z.imag = x, y
    with np.errstate(over="ignore", under="ignore"):
        rounded = np.sqrt(x * x + y * y)  # where the correction moves the square root: the telling values
    telling = hypot_all(x, y) != rounded
    return np.concatenate([z, z[telling][:1024]])


def probe(abs_of: Callable[[complex], float] = abs) -> bool:
    """Whether :func:`hypot` is this process's C library's: equal, bit for bit, to Python's ``abs``
    (``abs_of``) and to Numba's on every probe value."""
    z = probe_values()
    python = np.array([abs_of(v) for v in z.tolist()])
    exact = hypot_all(z.real, z.imag).view(np.int64)
    return bool(np.array_equal(exact, python.view(np.int64)) and np.array_equal(exact, _library_all(z).view(np.int64)))


@functools.cache
def settle() -> bool:
    """Set :func:`absolute`'s choice by :func:`probe`, once per process (until then it takes abs(z)); the choice."""
    use(probe())
    return in_use()


def use(exact: bool) -> None:
    """Make :func:`absolute` take :func:`hypot` (True) or abs(z) (False) in this process from now on."""
    _FLAG.value = 1 if exact else 0


def in_use() -> bool:
    """Whether :func:`absolute` takes :func:`hypot` in this process."""
    return _FLAG.value != 0

