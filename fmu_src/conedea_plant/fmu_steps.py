r"""The compiled communication steps of the separate chain's FMUs (the radiator's, the DEA's), which
conedea's FMI front calls for ``fmi2DoStep`` without entering Python (:mod:`conedea_plant.native`).

Each is a numba ``cfunc`` of :data:`~conedea_plant.native.STEP_SIGNATURE` around the same compiled
body that the slave's Python ``doStep`` calls, so the two paths cannot differ: the front's call
takes the step (returns 0) only in the usual case, and returns nonzero *without changing anything*
in every case the Python path treats specially (it then takes the call, with its log message):

- the step does not begin where the last one ended, within ``ConedeaSlave.do_step``'s tolerance
  ``|t - t_next| <= 1e-3 h + 1e-12 |t|``, or ``h`` is not finite and > 0, or ``t`` is not finite;
- an input is not finite;
- the body refuses: a full history (the radiator's ``make_room`` is Python), or any failure of the
  kernels (nothing committed; the Python path reports it).

The context of each is a :class:`~conedea_plant.native.PointerTable` whose entry 0 is the slave's
*clock* (:data:`CLOCK`): where the next step begins, and the number of steps this path took (what
a test reads to see that ``fmi2DoStep`` took the compiled path).
"""

from __future__ import annotations

import numpy as np
from numba import cfunc, njit

from .native import STEP_SIGNATURE, entry, table_of
from .streaming import OK as RAD_OK
from .streaming import _NF, push_inputs

#: the clock array of a slave with a compiled step: ``[t_next [s], steps taken by the compiled path]``
CLOCK = ("t_next", "compiled_steps")
T_NEXT, COMPILED_STEPS = range(2)


@njit(inline="always")
def _on_time(clock, t, h):
    """The step ``[t, t + h]`` begins where the last one ended (``ConedeaSlave.do_step``'s test)."""
    return (clock.shape[0] == len(CLOCK) and 0.0 < h < np.inf and -np.inf < t < np.inf
            and abs(t - clock[T_NEXT]) <= 1e-3 * h + 1e-12 * abs(t))


@njit(inline="always")
def _commit(clock, t, h):
    clock[T_NEXT] = t + h
    clock[COMPILED_STEPS] += 1.0


@cfunc(STEP_SIGNATURE, cache=True)
def radiator_step(t, h, ctx):
    """The radiator FMU's step; table: clock, inputs ``u``, the pressure ``p`` (1), the radiator's
    ``rfb``, ``rib``, ``arrival`` and ``value`` (flat views, :class:`~conedea_plant.streaming.StreamingRadiator`)."""
    tab = table_of(ctx)
    clock = entry(tab, 0, np.float64)
    if not _on_time(clock, t, h):
        return 1
    u = entry(tab, 1, np.float64)
    for x in u:
        if not np.isfinite(x):
            return 2
    rfb, rib = entry(tab, 3, np.float64), entry(tab, 4, np.int64)
    ns = (rfb.shape[0] - _NF) // 2
    arrival, value = entry(tab, 5, np.float64), entry(tab, 6, np.float64)
    rows = arrival.shape[0] // ns
    status, p = push_inputs(rfb, rib, arrival.reshape((rows, ns)), value.reshape((rows, ns)), t, t + h, u)
    if status != RAD_OK:
        return 3
    entry(tab, 2, np.float64)[0] = p
    _commit(clock, t, h)
    return 0
