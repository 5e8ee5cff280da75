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

A uniform from a ``PCG64`` generator (``default_rng``'s) is computed in the compiled code itself
(:func:`_pcg64_double`: NumPy's step and output, state = state x multiplier + increment, then
XSL-RR, on the generator's own 128-bit state in memory) rather than through a call into NumPy:
the same value and the same state afterwards, without a call per draw (24 a step in ``paper``).
:func:`source` turns it on only for a ``PCG64`` bit generator, and only once :func:`inline_matches`
has found it equal to NumPy's ``next_double`` on a probe (values and the state after them); else
every uniform is NumPy's call.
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


# NumPy's PCG64 (numpy/random/src/pcg64/pcg64.h): PCG_DEFAULT_MULTIPLIER_128, its state and increment as two
# 128-bit integers at the address the first field of its ``pcg64_state`` holds
PCG64_MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
PROBE_DRAWS = 4096  # draws compared by inline_matches (with the state after them)


# The bit generator's ``bitgen_t`` (NumPy's public C API, numpy/random/bitgen.h): state, next_uint64,
# next_uint32, next_double, next_raw, pointers in that order; read through its capsule, not through
# ``bit_generator.ctypes`` (which builds a ctypes interface per generator: five times the cost)
_NEXT_DOUBLE = 3 * ctypes.sizeof(ctypes.c_void_p)
_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_pointer_at = ctypes.c_void_p.from_address


def source(rng: np.random.Generator) -> np.ndarray:
    """The addresses :func:`uniform` and :func:`normal` call, as uint64, and how :func:`uniform` draws.

    (next_double, the bit generator's state, random_standard_normal, the bit generator's
    ``bitgen_t``, 1 if a uniform is computed inline: :func:`_pcg64_double`); the third is 0 when
    NumPy exports no ``random_standard_normal`` (:func:`has_normal`). The values of the generator's
    ``ctypes`` interface (``next_double``, ``state_address``, ``bit_generator``), read from its ``bitgen_t``.
    """
    return _addresses(rng, inline=type(rng.bit_generator) is np.random.PCG64 and inline_matches())


def _addresses(rng: np.random.Generator, inline: bool) -> np.ndarray:
    bitgen = _capsule_pointer(rng.bit_generator.capsule, b"BitGenerator")
    return np.array([_pointer_at(bitgen + _NEXT_DOUBLE).value, _pointer_at(bitgen).value, _standard_normal(),
                     bitgen, 1 if inline else 0], dtype=np.uint64)


@functools.cache
def inline_matches() -> bool:
    """Whether :func:`_pcg64_double` gives NumPy's PCG64 ``next_double`` here: :data:`PROBE_DRAWS` values
    from a seeded generator, bit for bit, and the bit generator's state after them (once a process)."""
    ours, numpy_s = np.random.default_rng(20261225), np.random.default_rng(20261225)
    ours.random(3)  # a state that is not the seed's first
    numpy_s.random(3)
    drawn = np.empty((1, PROBE_DRAWS))
    fill(_addresses(ours, inline=True), drawn)
    expected = numpy_s.random((1, PROBE_DRAWS))
    return drawn.tobytes() == expected.tobytes() and ours.bit_generator.state == numpy_s.bit_generator.state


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


def _typed_pcg64_double(typingctx, state):
    """NumPy's ``pcg64_next_double(pcg64_state *)`` at the address ``state``, in line.

    The 128-bit state s at the address the struct's first field holds, the increment after it:
    s = s x PCG64_MULTIPLIER + increment (mod 2^128), stored; the output is the XSL-RR of the new s,
    (high 64 bits xor low 64 bits) rotated right by its top 6 bits; the double is (output >> 11) x 2^-53.
    """
    signature = types.float64(types.uint64)

    def codegen(context, builder, sig, args):
        i64, i128 = ir.IntType(64), ir.IntType(128)
        owner = builder.inttoptr(args[0], i128.as_pointer().as_pointer())
        at = builder.load(owner, align=8)
        increment = builder.load(builder.gep(at, [ir.Constant(ir.IntType(32), 1)]), align=8)
        state = builder.add(builder.mul(builder.load(at, align=8), ir.Constant(i128, PCG64_MULTIPLIER)), increment)
        builder.store(state, at, align=8)
        mixed = builder.xor(builder.trunc(builder.lshr(state, ir.Constant(i128, 64)), i64), builder.trunc(state, i64))
        turn = builder.trunc(builder.lshr(state, ir.Constant(i128, 122)), i64)
        back = builder.and_(builder.sub(ir.Constant(i64, 0), turn), ir.Constant(i64, 63))
        output = builder.or_(builder.lshr(mixed, turn), builder.shl(mixed, back))
        top = builder.uitofp(builder.lshr(output, ir.Constant(i64, 11)), ir.DoubleType())
        return builder.fmul(top, ir.Constant(ir.DoubleType(), 1.0 / 9007199254740992.0))

    return signature, codegen


_pcg64_double: Any = intrinsic(_typed_pcg64_double)  # called with the bit generator's state in compiled code


@njit(cache=True, inline="always")
def uniform(bits: np.ndarray) -> float:
    """One float64 in [0, 1) from the generator ``bits`` points at (see :func:`source`)."""
    if bits[4]:
        return _pcg64_double(bits[1])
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
            out[r, i] = uniform(bits)
