r"""The fused speaker FMU's communication step as one compiled call, which conedea's FMI front calls
for ``fmi2DoStep`` without Python (:mod:`conedea_plant.native`), and which the slave's Python step
calls too (one implementation: the two paths give the same doubles).

:func:`slave_step` does what the slave's Python step did around the block's interval
(:func:`conedea_plant.fused.advance`):

1. the tests of ``ConedeaSlave.do_step``: ``0 < h < inf``, ``t`` finite and where the last step
   ended, ``|t - t_next| <= 1e-3 h + 1e-12 |t|``; the inputs ``V``, ``F_ext`` finite;
2. the interval (the history's bookkeeping included);
3. on success: the breakdown monitor's two ends (the positions ``q`` and the element voltages
   ``V_el`` before the step into ``q_prev``, ``V_prev``: ``E_peak`` is the larger field
   ``V lambda_1 lambda_2 / t0`` of the two ends, evaluated from these arrays when it is read), the
   element voltages (``V`` at every element without the RC line; the line's own otherwise), the
   pressure output, and the clock (``t_next`` and the slave's time ``t``, both ``t + h``).

Anything else it leaves to Python, changing nothing but its own bookkeeping (``status`` below): a
bad time or step, a non-finite input, a history that must grow (Python makes room, in new arrays,
and registers the step again), a failure of the radiator or the DEA (nothing committed by the kernels;
Python logs it). A failure the compiled step met is not met twice: it is left *pending* in
``status`` with its ``(t, h)``, and the Python step of the same ``fmi2DoStep`` reports it without
running the kernels again (the Newton factor the failed attempt left would make a second attempt
differ from the per-variable path's one).
"""

from __future__ import annotations

import numpy as np
from numba import cfunc, njit

from . import layout as lay
from .fused import DEA_FAILED, DONE, HISTORY_FULL, PRESSURE, RADIATOR_FAILED, WITH_RC, advance  # noqa: F401
from .integrator import state_segment
from .native import STEP_SIGNATURE, TAKEN, entry, on_time, table_of
from .streaming import _NF

#: what :func:`slave_step` returns
BAD_CALL, NOT_FINITE, FULL, RADIATOR, DEA = range(2, 7)  # not taken (TAKEN = 1, native)
#: the slave's ``status`` (int64): steps taken by the compiled step (for tests), a pending failure
#: (0/1), its status, code, info, the steps taken by either path (a stamp: what E_peak was evaluated
#: at); ``pending_at`` (float64): the pending failure's ``(t, h)``
FAST_STEPS, PENDING, LAST_STATUS, LAST_CODE, LAST_INFO, STEPS = range(6)
STATUS_SIZE = 6


@njit(cache=True)
def slave_step(t, h, fb, ib, rfb, rib, arrival, value, scalars, counters, inputs, clock, p_out, V_el,
               q_prev, V_prev, status):
    """One communication step of the fused speaker slave (the module docstring); returns
    :data:`TAKEN`, or why not (:data:`BAD_CALL`, :data:`NOT_FINITE`, :data:`FULL`, :data:`RADIATOR`,
    :data:`DEA`; the part's code and info in ``status``). ``q_prev``, ``V_prev`` have room for two
    copies (the second half: the values before the step, kept until it succeeds)."""
    if not on_time(clock[0], t, h):
        return BAD_CALL
    V, F = inputs[0], inputs[1]
    if not (np.isfinite(V) and np.isfinite(F)):
        return NOT_FINITE
    q = state_segment(fb, ib, lay.SQ)
    N, n = q.shape[0], V_el.shape[0]
    for j in range(N):
        q_prev[N + j] = q[j]
    for e in range(n):
        V_prev[n + e] = V_el[e]
    done, code, info = advance(fb, ib, rfb, rib, arrival, value, scalars, counters, t, h, V, F)
    if done != DONE:
        status[LAST_STATUS], status[LAST_CODE], status[LAST_INFO] = done, code, info
        return FULL if done == HISTORY_FULL else (RADIATOR if done == RADIATOR_FAILED else DEA)
    for j in range(N):
        q_prev[j] = q_prev[N + j]
    for e in range(n):
        V_prev[e] = V_prev[n + e]
    if counters[WITH_RC] == 0:
        for e in range(n):
            V_el[e] = V
    p_out[0] = scalars[PRESSURE]
    clock[0] = t + h
    clock[1] = t + h
    status[STEPS] += 1
    return TAKEN


@cfunc(STEP_SIGNATURE, cache=True)
def fused_step(t, h, ctx):
    """:func:`slave_step` as the FMI front's compiled step. Context: the pointer table of ``fb, ib,
    rfb, rib, arrival, value`` (the history, flat), ``scalars, counters, inputs, clock, p_out, V_el,
    q_prev, V_prev, status, pending_at``."""
    tab = table_of(ctx)
    f, i = np.float64, np.int64
    rfb = entry(tab, 2, f)
    ns = (rfb.shape[0] - _NF) // 2
    arrival, value = entry(tab, 4, f), entry(tab, 5, f)
    status, pending_at = entry(tab, 14, i), entry(tab, 15, f)
    status[PENDING] = 0
    done = slave_step(t, h, entry(tab, 0, f), entry(tab, 1, i), rfb, entry(tab, 3, i),
                      arrival.reshape((arrival.shape[0] // ns, ns)), value.reshape((value.shape[0] // ns, ns)),
                      entry(tab, 6, f), entry(tab, 7, i), entry(tab, 8, f), entry(tab, 9, f), entry(tab, 10, f),
                      entry(tab, 11, f), entry(tab, 12, f), entry(tab, 13, f), status)
    if done == TAKEN:
        status[FAST_STEPS] += 1
    elif done == RADIATOR or done == DEA:
        status[PENDING] = 1
        pending_at[0], pending_at[1] = t, h
    return done
