r"""Compiled steps that conedea's FMI front calls without Python, and the tables that tell them where
their arrays are.

conedea's FMI front (``system/conedea/cosim/fmi_front.c``) answers ``fmi2DoStep`` itself when the
slave has registered a *compiled step*: a C function ``int step(double t, double h, void *ctx)``
(here a numba ``cfunc`` of :data:`STEP_SIGNATURE`) and its context ``ctx``. The function returns
:data:`TAKEN` when it took the step ``[t, t + h]`` and committed it (outputs in the slave's arrays
updated), and anything else when it did nothing: the front then calls the slave's Python ``doStep``, which takes
the same step through the same compiled code, or refuses it with its log message. So the compiled
step needs no messages and no Python objects: it runs without the GIL.

The context is a :class:`PointerTable`: an ``int64`` array ``[m, address_0, size_0, ...,
address_{m-1}, size_{m-1}]`` of ``m`` one-dimensional C-contiguous arrays (float64 or int64) that
the slave keeps alive and in place while the table is registered. In compiled code,
:func:`table_of` reads it from ``ctx`` and :func:`entry` gives entry ``k`` as an array again
(no copy).
"""

from __future__ import annotations

import numpy as np
from numba import carray, njit, types
from numba.core.extending import intrinsic

#: the signature of a compiled step: ``(t [s], h [s], ctx) -> TAKEN, else not taken``
STEP_SIGNATURE = types.int32(types.float64, types.float64, types.voidptr)
#: what a compiled step returns when it took the step (the FMI front's test). Not 0: a numba cfunc
#: whose code raised an exception prints it and returns 0, which must send the call to Python (where
#: the same code raises again and the step is refused with the message), not pass for a step taken
TAKEN = 1


@intrinsic
def _pointer(typingctx, address, dtype):
    """The integer ``address`` as a pointer to ``dtype`` (a NumPy scalar type)."""
    ptr = types.CPointer(dtype.dtype)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(ptr))

    return ptr(types.int64, dtype), codegen


@njit(inline="always")
def on_time(t_next, t, h):
    """The step ``[t, t + h]`` is a valid call that begins where the last one ended, ``t_next``:
    ``ConedeaSlave.do_step``'s test (``h`` finite and > 0, ``t`` finite, ``|t - t_next| <= 1e-3 h +
    1e-12 |t|``), for the compiled steps; any other call goes to the slave's Python."""
    return 0.0 < h < np.inf and -np.inf < t < np.inf and abs(t - t_next) <= 1e-3 * h + 1e-12 * abs(t)


@njit(inline="always")
def table_of(ctx):
    """The pointer table at ``ctx`` (a ``void *``), as an ``int64`` array."""
    m = carray(ctx, (1,), np.int64)[0]
    return carray(ctx, (1 + 2 * m,), np.int64)


@njit(inline="always")
def entry(table, k, dtype):
    """Entry ``k`` of ``table`` as a one-dimensional array of ``dtype`` (np.float64 or np.int64)."""
    return carray(_pointer(table[1 + 2 * k], dtype), (table[2 + 2 * k],))


class PointerTable:
    """The context of a compiled step: where ``arrays`` are (kept alive here; they must not be
    rebound or resized while the table is registered). ``address`` is what the front passes as
    ``ctx``."""

    def __init__(self, arrays):
        self.arrays = list(arrays)
        rows = [len(self.arrays)]
        for a in self.arrays:
            if not (isinstance(a, np.ndarray) and a.ndim == 1 and a.flags.c_contiguous
                    and a.dtype in (np.float64, np.int64)):
                raise TypeError("a pointer table holds one-dimensional C-contiguous float64 or int64 arrays")
            rows += [a.ctypes.data, a.shape[0]]
        self.table = np.array(rows, dtype=np.int64)
        self.address = self.table.ctypes.data
