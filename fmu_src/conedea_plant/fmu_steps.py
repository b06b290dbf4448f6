r"""The compiled communication steps of the separate chain's FMUs (the radiator's, the DEA's), which
conedea's FMI front calls for ``fmi2DoStep`` without entering Python (:mod:`conedea_plant.native`).

Each is a numba ``cfunc`` of :data:`~conedea_plant.native.STEP_SIGNATURE` around the same compiled
body that the slave's Python ``doStep`` calls, so the two paths cannot differ: the front's call
takes the step (returns ``TAKEN``) only in the usual case, and returns a negative code *without changing anything*
in every case the Python path treats specially (it then takes the call, with its log message):

- the step does not begin where the last one ended, within ``ConedeaSlave.do_step``'s tolerance
  ``|t - t_next| <= 1e-3 h + 1e-12 |t|``, or ``h`` is not finite and > 0, or ``t`` is not finite;
- an input is not finite;
- the body refuses: a full history (the radiator's ``make_room`` is Python), or any failure of the
  kernels (nothing committed; the Python path reports it).

The context of each is a :class:`~conedea_plant.native.PointerTable` whose entry 0 is the slave's
*clock* (:data:`CLOCK`): where the next step begins, and the number of steps this path took (what
a test reads to see that ``fmi2DoStep`` took the compiled path).

The DEA's body, :func:`dea_step`, is the integrator's committed step (with the RC line or the dense
air-loading mass where the state has them), the outputs of the new state in the state's own output
segment ``y`` (the slave's output array is that segment), and what the slave keeps per step: the
element voltages ``V_el`` (``V`` everywhere without the RC line), the last interval, and the
breakdown monitor's start of the step (``q_prev``, ``V_prev``: ``E_peak`` is evaluated from them
and the state when it is read, ``conedea_fmu_plant.BreakdownMonitor.watch``).
A failure of the DEA's kernels in the compiled call is not computed again by the Python path (a
failed step may leave another Newton factor, and a second attempt could end otherwise): the call
records it in ``pending`` (:data:`PENDING`), and the Python step reports that record.

(The steps compile the integrator's and the radiator's kernels into themselves, and numba keys its
on-disk cache on this file alone: after a change to those modules alone, clear the cache.)
"""

from __future__ import annotations

import numpy as np
from numba import cfunc, njit

from . import layout as lay
from .integrator import OK, state_segment, step, update_outputs
from .native import STEP_SIGNATURE, TAKEN, entry, on_time, table_of
from .rc_line import step_rc, update_outputs_rc
from .streaming import OK as RAD_OK
from .streaming import _NF, push_inputs

#: the clock array of a slave with a compiled step: ``[t_next [s], steps taken by the compiled path]``
CLOCK = ("t_next", "compiled_steps")
T_NEXT, COMPILED_STEPS = range(2)


@njit(inline="always")
def _on_time(clock, t, h):
    """The step ``[t, t + h]`` begins where the last one ended (``ConedeaSlave.do_step``'s test)."""
    return clock.shape[0] == len(CLOCK) and on_time(clock[T_NEXT], t, h)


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
        return -1
    u = entry(tab, 1, np.float64)
    for x in u:
        if not np.isfinite(x):
            return -2
    rfb, rib = entry(tab, 3, np.float64), entry(tab, 4, np.int64)
    ns = (rfb.shape[0] - _NF) // 2
    arrival, value = entry(tab, 5, np.float64), entry(tab, 6, np.float64)
    rows = arrival.shape[0] // ns
    status, p = push_inputs(rfb, rib, arrival.reshape((rows, ns)), value.reshape((rows, ns)), t, t + h, u)
    if status != RAD_OK:
        return -3
    entry(tab, 2, np.float64)[0] = p
    _commit(clock, t, h)
    return TAKEN


#: a failure of the compiled call: ``[1 if recorded, t, h, V, F, status, info]``
PENDING = 7
#: status of :func:`dea_step` for a non-finite input (the integrator's codes are >= 0)
INPUT_NOT_FINITE = -1


@njit(inline="always")
def _ends(fb, ib, V_el, q_prev, V_prev, rc):
    """The breakdown monitor's start of the last step (``conedea_fmu_plant.BreakdownMonitor.watch``):
    the positions before it (the integrator's roll-back copy) and the element voltages before it
    (the RC line's copy, else ``V_el`` as it was, the previous step's ``V``)."""
    saved, n = state_segment(fb, ib, lay.SSAVED), ib[0]
    for j in range(2 * n - 1):
        q_prev[j] = saved[j]
    saved_rc = state_segment(fb, ib, lay.SSAVED_RC)
    for e in range(n):
        V_prev[e] = saved_rc[n + e] if rc else V_el[e]


@njit(cache=True)
def dea_step(fb, ib, inputs, V_el, q_prev, V_prev, last_dt, h):
    """The DEA FMU's communication step of ``h`` [s] at the held inputs ``(V, F_ext)``; returns
    ``(status, info)`` of :func:`conedea_plant.integrator.step` (``INPUT_NOT_FINITE``: nothing
    tried). Nothing changes unless the status is OK (the Newton factor aside)."""
    V, F = inputs[0], inputs[1]
    if not (np.isfinite(V) and np.isfinite(F)):
        return INPUT_NOT_FINITE, 0
    rc = state_segment(fb, ib, lay.SSCALARS)[lay.RC] != 0.0
    if rc:
        status, info = step_rc(fb, ib, h, V, F)
    else:
        status, info = step(fb, ib, h, V, F)
    if status != OK:
        return status, info
    _ends(fb, ib, V_el, q_prev, V_prev, rc)
    if rc:
        update_outputs_rc(fb, ib, h)
    else:
        update_outputs(fb, ib, V, h)
        V_el[:] = V
    last_dt[0] = h
    return OK, 0


@cfunc(STEP_SIGNATURE, cache=True)
def dea_fast_step(t, h, ctx):
    """The DEA FMU's step; table: clock, the state's ``fb``, ``ib``, the inputs ``(V, F_ext)``,
    ``V_el``, the monitor's ``q_prev``, ``V_prev``, the last interval (1), ``pending`` (:data:`PENDING`)."""
    tab = table_of(ctx)
    clock = entry(tab, 0, np.float64)
    if not _on_time(clock, t, h):
        return -1
    inputs = entry(tab, 3, np.float64)
    f = np.float64
    status, info = dea_step(entry(tab, 1, f), entry(tab, 2, np.int64), inputs, entry(tab, 4, f), entry(tab, 5, f),
                            entry(tab, 6, f), entry(tab, 7, f), h)
    if status == INPUT_NOT_FINITE:
        return -2
    if status != OK:
        pending = entry(tab, 8, np.float64)
        pending[0], pending[1], pending[2], pending[3], pending[4] = 1.0, t, h, inputs[0], inputs[1]
        pending[5], pending[6] = status, info
        return -3
    _commit(clock, t, h)
    return TAKEN
