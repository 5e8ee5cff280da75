"""Arrays lent to compiled code without reference counting, for the length of one kernel call.

Numba counts references to every array it passes between compiled functions:
an atomic increment at a callee's entry and a decrement at its exit, paid per
robot and per step by the kernel's many small calls. :func:`lent` gives the same
array (data, shape, strides: the same type, so the same compiled callees) with no
owner to count, so that those counts are a null test instead. The rule: a lent
array is used only while its owner (the kernel's state, which holds the NumPy
array, or a compiled function's own variable) is alive, and never stored or
returned beyond the call. Numba frees an array after its variable's last use:
an owner that is a compiled function's variable is passed to :func:`held` after
the last call that uses what was lent from it.
"""

from __future__ import annotations

from typing import Any

from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array


def _typed_lent(typingctx, ary):
    """The array ``ary`` with its owner (meminfo) and parent left out."""
    if not isinstance(ary, types.Array):
        return None

    def codegen(context, builder, sig, args):
        source = make_array(ary)(context, builder, value=args[0])
        out = make_array(ary)(context, builder)
        for name in ("data", "shape", "strides", "itemsize", "nitems"):
            setattr(out, name, getattr(source, name))
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        return out._getvalue()

    return ary(ary), codegen


lent: Any = intrinsic(_typed_lent)  # called in compiled code: lent(array) -> the same array, uncounted


@njit(cache=True)
def held(*owners):
    """Nothing but a use of ``owners``: a compiled caller's arrays stay alive until this call."""
    return None
