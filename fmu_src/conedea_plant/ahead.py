r"""Values computed a block ahead and served one per communication step by a compiled step (the driver
FMUs' fast ``fmi2DoStep``, see :mod:`conedea_plant.native`).

A source whose output at the end of a step depends on the time alone (a drive: ``V(t + h)``) does not
need Python per step: when a step ``(t, h)`` comes that the block does not hold, the slave fills the
block with the next ``K`` communication points it expects and the values there, and every later step
whose ``(t, h)`` is the next point of the block is served from it, by :func:`serve` (compiled, also
called from Python, so that both paths give the same doubles).

Which points a master passes: conedea's master (and fmpy's) steps on the integer grid
``t_k = t0 + k h``. So if the step's ``t`` equals ``t0 + k h`` for ``k = round((t - t0) / h)`` the
block expects ``t_{k+j} = t0 + (k + j) h``, computed in the same order of operations (the same
doubles); else ``t + j h``. A master that adds the step up (``t += h``, as many simple loops do) is
recognised when it misses a block at the point after the last one served plus ``h``: from then on
the block holds the running sum (``numpy.add.accumulate`` adds in order: the same doubles). A master
whose points are none of these (libcosim's integer nanoseconds, fmpy's step sizes that differ in the
last bits) misses the block at every step: the block then shrinks to what the last one served
(twice that, at least 1) and grows back by doubling up to :data:`BLOCK` while it is served in full.

Arrays (a :class:`conedea_plant.native.PointerTable` of them is the compiled step's context):
``times[K]``, ``values[K]``, ``control[1]`` (``h`` of the block), ``counters[5]``
(:data:`NEXT`, :data:`FILLED`, :data:`FAST`, :data:`SIZE`, :data:`SUMS`), the output slot ``out[1]`` and the
slave's ``clock[1]`` (where the next step begins).
"""

from __future__ import annotations

import numpy as np
from numba import cfunc, njit

from .native import STEP_SIGNATURE, TAKEN, entry, on_time, table_of

#: the largest block [communication points]
BLOCK = 1024
#: counters: the next point to serve, the points filled, the steps served by the compiled step
#: without Python (for tests), the size of the last fill, 1 if the master adds its steps up
NEXT, FILLED, FAST, SIZE, SUMS = range(5)
COUNTERS = 5


@njit(cache=True)
def serve(t, h, times, values, control, counters, out, clock):
    """Serve the step ``(t, h)`` [s] from the block: TAKEN if ``t`` is the next point the block holds,
    ``h`` its step and ``t`` where the last step ended (``ConedeaSlave.do_step``'s tolerance): ``out``
    is then the value there and ``clock`` ``t + h``; else 0 and nothing changes."""
    j = counters[NEXT]
    if not (j < counters[FILLED] and t == times[j] and h == control[0]):
        return 0
    if not on_time(clock[0], t, h):
        return 0
    out[0] = values[j]
    counters[NEXT] = j + 1
    clock[0] = t + h
    return TAKEN


@cfunc(STEP_SIGNATURE, cache=True)
def serve_step(t, h, ctx):
    """:func:`serve` as the FMI front's compiled step (context: the pointer table of ``times,
    values, control, counters, out, clock``); counts what it served."""
    tab = table_of(ctx)
    counters = entry(tab, 3, np.int64)
    done = serve(t, h, entry(tab, 0, np.float64), entry(tab, 1, np.float64), entry(tab, 2, np.float64),
                 counters, entry(tab, 4, np.float64), entry(tab, 5, np.float64))
    if done == TAKEN:
        counters[FAST] += 1
    return done


def expected_times(t0: float, t: float, h: float, count: int, sums: bool = False) -> np.ndarray:
    """The ``count`` communication points a master is expected to pass from ``t`` on with the step
    ``h`` (the module docstring): the running sum ``t + h + h ...`` if ``sums``, else
    ``t0 + (k + j) h`` if ``t = t0 + k h``, else ``t + j h``."""
    if sums:
        steps = np.full(count, h)
        steps[0] = t
        return np.add.accumulate(steps)
    k = round((t - t0) / h)
    if t0 + k * h == t:
        return t0 + (k + np.arange(count)) * h
    return t + np.arange(count) * h


def fill(times, values, control, counters, t0: float, t: float, h: float, voltages) -> None:
    """Fill the block from the step ``(t, h)``: the expected points and ``voltages(points + h)`` (a
    vectorised function of time), sized by what the last block served (the module docstring)."""
    served, last = int(counters[NEXT]), int(counters[SIZE])
    if counters[FILLED] == 0:  # no block yet (or dropped)
        size = BLOCK
    elif served >= last:  # the last block served in full: grow
        size = min(BLOCK, 2 * last)
    else:  # it was missed after `served` points
        size = max(1, min(BLOCK, 2 * served))
        if served > 0:  # the master adds its steps up, or not
            counters[SUMS] = 1 if h == control[0] and t == times[served - 1] + h else 0
    points = expected_times(t0, t, h, size, bool(counters[SUMS]))
    times[:size] = points
    values[:size] = voltages(points + h)
    control[0] = h
    counters[NEXT], counters[FILLED], counters[SIZE] = 0, size, size


def invalidate(counters) -> None:
    """Drop the block (after a restored state or a new start): the next step fills it again."""
    counters[NEXT] = counters[FILLED] = counters[SIZE] = counters[SUMS] = 0
