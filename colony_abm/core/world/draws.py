"""The run's random generator, drawn from inside compiled code.

A compiled kernel that advances many steps draws each step's uniforms from
the model's own ``numpy.random.Generator``, in the order NumPy would fill
them, so that a run is the same draw for draw whether its steps are taken
in Python or in the kernel. NumPy's ``Generator.random`` calls its bit
generator's ``next_double(state)`` once per float64; :func:`uniform` makes
the same call through the two addresses :func:`source` reads from the
generator's ``bitgen_t`` (passing the Generator itself to Numba
costs about 10 microseconds a call, more than a whole step).

A standard normal (``Generator.standard_normal``'s draw) is NumPy's own
``random_standard_normal(bitgen_t *)``, the ziggurat the Generator calls, through
its address in ``numpy.random._generator`` and the bit generator's ``bitgen_t``: the
same function on the same stream, so the same values in the same order.

The addresses stay valid as long as the generator lives: the model that
owns the generator passes them, never stores them beyond a run.
"""

from __future__ import annotations

import ctypes
import functools
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


@functools.cache
def _standard_normal() -> int:
    """The address of NumPy's ``double random_standard_normal(bitgen_t *)`` (0 if this NumPy exports none)."""
    from numpy.random import _generator

    try:
        function = ctypes.CDLL(_generator.__file__).random_standard_normal
    except (AttributeError, OSError):
        return 0
    return ctypes.cast(function, ctypes.c_void_p).value or 0


# The bit generator's ``bitgen_t`` (NumPy's public C API, numpy/random/bitgen.h): state, next_uint64,
# next_uint32, next_double, next_raw, pointers in that order; read through its capsule, not through
# ``bit_generator.ctypes`` (which builds a ctypes interface per generator: five times the cost)
_NEXT_DOUBLE = 3 * ctypes.sizeof(ctypes.c_void_p)
_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_pointer_at = ctypes.c_void_p.from_address


def source(rng: np.random.Generator) -> np.ndarray:
    """The addresses :func:`uniform` and :func:`normal` call, as uint64.

    (next_double, the bit generator's state, random_standard_normal, the bit generator's
    ``bitgen_t``); the third is 0 when NumPy exports no ``random_standard_normal``
    (:func:`has_normal`). The values of the generator's ``ctypes`` interface
    (``next_double``, ``state_address``, ``bit_generator``), read from its ``bitgen_t``.
    """
    bitgen = _capsule_pointer(rng.bit_generator.capsule, b"BitGenerator")
    return np.array([_pointer_at(bitgen + _NEXT_DOUBLE).value, _pointer_at(bitgen).value, _standard_normal(),
                     bitgen], dtype=np.uint64)


def has_normal(bits: np.ndarray) -> bool:
    """Whether compiled code can draw standard normals from ``bits`` (see :func:`source`)."""
    return bool(bits[2])


def _typed_next_double(typingctx, function, state):
    """Call ``double next_double(void *state)`` at the address ``function``."""
    signature = types.float64(types.uint64, types.uint64)

    def codegen(context, builder, sig, args):
        pointer = ir.IntType(8).as_pointer()
        kind = ir.FunctionType(ir.DoubleType(), [pointer])
        call = builder.inttoptr(args[0], kind.as_pointer())
        return builder.call(call, [builder.inttoptr(args[1], pointer)])

    return signature, codegen


_next_double: Any = intrinsic(_typed_next_double)  # called with (function, state) in compiled code


@njit(cache=True, inline="always")
def uniform(bits: np.ndarray) -> float:
    """One float64 in [0, 1) from the generator ``bits`` points at (see :func:`source`)."""
    return _next_double(bits[0], bits[1])


@njit(cache=True, inline="always")
def normal(bits: np.ndarray) -> float:
    """One standard normal from the generator ``bits`` points at: ``Generator.standard_normal``'s next value."""
    return _next_double(bits[2], bits[3])  # the same C signature: double f(void *)


@njit(cache=True)
def fill(bits: np.ndarray, out: np.ndarray) -> None:
    """Fill the 2-D ``out`` row by row, as ``Generator.random(out=out)`` does."""
    for r in range(out.shape[0]):
        for i in range(out.shape[1]):
            out[r, i] = _next_double(bits[0], bits[1])
