r"""Values computed a block ahead and served one per communication step by a compiled step (the driver
FMUs' fast ``fmi2DoStep``, see :mod:`conedea_plant.native`).

A source whose output at the end of a step depends on the time alone (a drive: ``V(t + h)``) does not
need Python per step: when a step ``(t, h)`` comes that the block does not hold, the slave fills the
block with the next ``K`` communication points it expects and the values there, and every later step
whose ``(t, h)`` is the next point of the block is served from it, by :func:`serve` (compiled, also
called from Python, so that both paths give the same doubles).

Which points a master passes, and which steps: each master puts its communication points on a grid
of its own and passes ``h`` either as its fixed step or as the difference of two grid points:

=============  ====================================  ======================================
rule           points ``t_k``                        steps ``h_k``
=============  ====================================  ======================================
``GRID``       ``t0 + k h`` (conedea's master)        ``h``
``SUMS``       ``t_{k-1} + h`` (a loop ``t += h``)    ``h``
``SPACED``     ``t0 + k dt`` (fmpy's simulate_fmu)    ``t_{k+1} - t_k`` (differs from ``dt``
                                                     in the last bits)
``NANOS``      ``n_k / 1e9``, ``n_k = n_0 + k m``      ``t_{k+1} - t_k`` (libcosim: integer
               (libcosim's integer nanoseconds)      nanoseconds, ``to_double_duration``)
=============  ====================================  ======================================

The first block assumes ``GRID`` (``t + j h`` if ``t`` is not on ``t0 + k h``). At every later fill the
rule is learnt from the two last steps: the rule of the last block if, applied to the step served
last, it gives this step (point and step, to the bit), else the first rule of the table that does
(``dt`` of ``SPACED``: the step the master passed at ``t0``, else the last step; ``m`` of ``NANOS``:
the step in nanoseconds). The block then doubles, up to :data:`BLOCK`. A master whose points follow
none of these misses the block at every step: the block then shrinks to what the last one served
(twice that, at least 1), so that a fill costs no more than the steps it serves.

Arrays (a :class:`conedea_plant.native.PointerTable` of them is the compiled step's context):
``times[K]``, ``steps[K]``, ``values[K]``, ``control[1]`` (the step passed at ``t0``, NaN until
then), ``counters[5]`` (:data:`NEXT`, :data:`FILLED`, :data:`FAST`, :data:`SIZE`, :data:`RULE`), the
output slot ``out[1]`` and the slave's ``clock[1]`` (where the next step begins).
"""

from __future__ import annotations

import math

import numpy as np
from numba import cfunc, njit

from .native import STEP_SIGNATURE, TAKEN, entry, on_time, table_of

#: the largest block [communication points]
BLOCK = 1024
#: counters: the next point to serve, the points filled, the steps served by the compiled step
#: without Python (for tests), the size of the last fill, the rule of the points (RULES)
NEXT, FILLED, FAST, SIZE, RULE = range(5)
COUNTERS = 5
#: the masters' rules of points and steps (the module docstring), in the order they are tried
RULES = GRID, SUMS, SPACED, NANOS = range(4)


def new_block(size: int = BLOCK) -> tuple:
    """The arrays of a block before the output and clock: ``times, steps, values, control, counters``."""
    return (np.zeros(size), np.zeros(size), np.zeros(size), np.full(1, np.nan),
            np.zeros(COUNTERS, dtype=np.int64))


@njit(cache=True)
def serve(t, h, times, steps, values, control, counters, out, clock):
    """Serve the step ``(t, h)`` [s] from the block: TAKEN if ``(t, h)`` is the next point and step the
    block holds and ``t`` where the last step ended (``ConedeaSlave.do_step``'s tolerance): ``out``
    is then the value there and ``clock`` ``t + h``; else 0 and nothing changes."""
    j = counters[NEXT]
    if not (j < counters[FILLED] and t == times[j] and h == steps[j]):
        return 0
    if not on_time(clock[0], t, h):
        return 0
    out[0] = values[j]
    counters[NEXT] = j + 1
    clock[0] = t + h
    return TAKEN


@cfunc(STEP_SIGNATURE, cache=True)
def serve_step(t, h, ctx):
    """:func:`serve` as the FMI front's compiled step (context: the pointer table of ``times, steps,
    values, control, counters, out, clock``); counts what it served."""
    tab = table_of(ctx)
    counters = entry(tab, 4, np.int64)
    done = serve(t, h, entry(tab, 0, np.float64), entry(tab, 1, np.float64), entry(tab, 2, np.float64),
                 entry(tab, 3, np.float64), counters, entry(tab, 5, np.float64), entry(tab, 6, np.float64))
    if done == TAKEN:
        counters[FAST] += 1
    return done


def expected(rule: int, t0: float, t: float, h: float, count: int,
             spacing: float = math.nan) -> tuple[np.ndarray, np.ndarray] | None:
    """The ``count`` points and steps a master of ``rule`` passes from the step ``(t, h)`` on (the
    module docstring; ``spacing``: the ``dt`` of ``SPACED``), or None if ``(t, h)`` is not a step of
    that rule."""
    j = np.arange(count + 1)
    if rule == SUMS:
        steps = np.full(count, h)
        steps[0] = t
        return np.add.accumulate(steps), np.full(count, h)
    if rule == GRID:
        k = round((t - t0) / h)
        return (t0 + (k + j[:-1]) * h if t0 + k * h == t else t + j[:-1] * h), np.full(count, h)
    if rule == SPACED:
        if not 0.0 < spacing < math.inf:
            return None
        grid = t0 + (round((t - t0) / spacing) + j) * spacing
    else:  # NANOS
        n, m = round(t * 1e9), round(h * 1e9)
        if m <= 0 or not abs(n) + count * m < 2 ** 53 or n / 1e9 != t:
            return None
        grid = (n + m * j).astype(np.float64) / 1e9
    if grid[0] != t or grid[1] - grid[0] != h:
        return None
    return grid[:-1], np.diff(grid)


def learn(t0: float, t: float, h: float, before: tuple[float, float], spacing: float,
          current: int) -> tuple[int, float] | None:
    """The rule (and its ``dt``) that gives the step ``(t, h)`` from the step ``before`` (the step
    served last): the ``current`` rule if it does, else the first of :data:`RULES` that does; ``dt`` of
    SPACED is tried as ``spacing`` (the step passed at ``t0``), then as the last step. None if none
    does."""
    for rule in (current, *RULES):
        for dt in ((spacing, before[1]) if rule == SPACED else (math.nan,)):
            guess = expected(rule, t0, before[0], before[1], 2, dt)
            if guess is not None and guess[0][1] == t and guess[1][1] == h:
                return rule, dt
    return None


def fill(block: tuple, t0: float, t: float, h: float, voltages) -> None:
    """Fill the block (``times, steps, values, control, counters``) from the step ``(t, h)``: the
    expected points and steps, and ``voltages(points + steps)`` (a vectorised function of time), sized
    by what the last block served (the module docstring)."""
    times, steps, values, control, counters = block[:5]
    served, last = int(counters[NEXT]), int(counters[SIZE])
    if t == t0:
        control[0] = h  # SPACED's dt: fmpy's first step is its output interval (exactly when t0 = 0)
    # the rule the master follows: the one that led from the last step served to this one
    rule = learn(t0, t, h, (float(times[served - 1]), float(steps[served - 1])), float(control[0]),
                 int(counters[RULE])) if served > 0 else None
    points = None if rule is None else expected(rule[0], t0, t, h, BLOCK, rule[1])
    if counters[FILLED] == 0:  # no block yet (or dropped)
        size = BLOCK
    elif points is not None:  # the last block served in full, or a rule learnt: grow
        size = min(BLOCK, 2 * last)
    else:  # missed after `served` points, by a master of no known rule: shrink
        size = max(1, min(BLOCK, 2 * served))
    if points is None:
        rule, points = (GRID, math.nan), expected(GRID, t0, t, h, size)
    counters[RULE] = rule[0]
    times[:size], steps[:size] = points[0][:size], points[1][:size]
    values[:size] = voltages(times[:size] + steps[:size])
    counters[NEXT], counters[FILLED], counters[SIZE] = 0, size, size


def invalidate(counters) -> None:
    """Drop the block (after a restored state or a new start): the next step fills it again."""
    counters[NEXT] = counters[FILLED] = counters[SIZE] = counters[RULE] = 0
