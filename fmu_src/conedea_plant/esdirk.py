r"""The one ESDIRK driver of the DEA's time integration, with a pluggable stage problem.

:func:`advance` integrates the packed state (:data:`conedea_plant.layout.STATE`) over one
communication interval at held inputs: the step control, the reuse of the Newton factor, the
rejections and the Newton predictor's bookkeeping (the method, its tableaux and its error control are
derived in :mod:`conedea_plant.integrator`). What a step solves is its stage problem, chosen by the
type of the argument ``line`` when the driver is compiled:

- ``None``: the paper's plant; the stage unknowns are the accelerations ``A_i``
  (:mod:`conedea_plant.integrator`);
- the RC line's work arrays (:class:`conedea_plant.rc_line.RcWork`): the element voltages ``U_i``
  join them in one Newton matrix (:mod:`conedea_plant.rc_line`).

A stage problem implements the hooks below (stubs here: each problem ``@overload`` s them for the
type of its ``line``; an overload that returns nothing leaves the type to the other problem). So the
paper's step compiles none of the line's kernels, and the line's step runs the same driver:

- ``start(line, st, c, V, F)``: the acceleration ``a`` (and the problem's algebraic unknowns) at
  the interval's start, at its held inputs (``c``: :func:`plant_constants`);
- ``factor(line, st, c, V, hg, newton_ab)``: form and factor the Newton matrix at ``h g``
  (the jacobian's ``jac_info``, ``stats[3]``); False if a pivot is zero;
- ``stages(line, st, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate)``: every
  implicit stage of one step, the last (the new ``q, v, a``) left in the rows ``YQ, YV, AI`` of
  ``work``; returns ``(status, element that folded, eta)``; with ``extrapolate`` Newton starts each
  stage from :func:`predict_stage` over the problem's kept stages;
- ``error(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol)``: the weighted RMS norm of the
  filtered local error estimate;
- ``accept(line, st, h, whole)``: commit the problem's own unknowns of the accepted step and keep
  its stages for the predictor (the driver commits ``q, v, a`` and keeps ``ka``);
- for :func:`committed`, the interval's roll-back and tension check: ``keep(line, st)`` and
  ``restore(line, st)`` the problem's own unknowns (and kept stages) beside ``q, v, a, stats``;
  ``least_stress(line, st, V)`` the end state's least stress into ``st.stress`` (stress, element,
  direction).

The Newton predictor (:func:`predict_stage`, :func:`conedea_plant.layout.keep_stages`,
:func:`conedea_plant.layout.predictor_ready`) is the same code for every kept quantity: the stage
accelerations in the segment ``pred``, the RC line's stage voltages in ``pred_rc``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as lay
from .layout import PREDICTOR_DEPTH, keep_stages, predictor_ready, work_arrays

#: status codes of :func:`advance` (and of the committed steps; LOST_TENSION: theirs only)
OK, NEWTON_FAILED, FOLDED, NOT_FINITE, TOO_MANY_STEPS, LOST_TENSION = 0, 1, 2, 3, 4, 5

NEWTON_MAX = 8
FAC_MAX = 2.0  # largest step growth per accepted step
REUSE_THETA = 0.1  # the Newton factor is reused while the iteration contracts faster than this
NEWTON_KAPPA = 0.05  # Newton stops at kappa times the error tolerance (Hairer & Wanner's choice)
MAX_STEPS_PER_INTERVAL = 1_000_000
ATOL_LENGTH_FRACTION = 1e-3  # atol of positions: rtol * 1e-3 (r_o - r_i), a 20 um vibration here
VELOCITY_FREQUENCY = 1000.0  # [Hz]: atol of velocities = atol of positions * 2 pi * 1 kHz

#: rows of the work array of one step: the stage's Z, Y (positions, rates), acceleration, residual
ZQ, ZV, YQ, YV, AI, RES, TMP, EQ, EV = range(9)


@njit(inline="always")
def plant_constants(st):
    """The arguments of :func:`conedea_plant.dynamics.force` after ``(q, v, V, F)``, from the state."""
    sc = st.sc
    return (st.n, sc[lay.R_O], sc[lay.R_I], st.H, st.Sig, st.Omega, st.cap, sc[lay.LAMBDA_P], sc[lay.C10],
            sc[lay.C20], sc[lay.C30], sc[lay.K_E], sc[lay.L_E], sc[lay.ETA], sc[lay.B_ZN], st.dof)


@njit(inline="always")
def predict_stage(i, pred, x):
    """Newton's starting value ``x`` of stage ``i`` of a step that covers its interval: the quadratic
    extrapolation ``3 x_i^(-1) - 3 x_i^(-2) + x_i^(-3)`` of the same stage of the last three
    intervals (each one step of the same size, :func:`predictor_ready`), kept in ``pred`` by
    :func:`keep_stages`. The stage values of consecutive intervals are samples of a smooth sequence:
    the motion's, and the response to the held input's jump at every communication point, which
    follows the drive; the previous stage's value (the start otherwise) misses the latter, which cost
    a second Newton iteration per stage."""
    N = x.shape[0]
    L = pred.shape[0] // PREDICTOR_DEPTH
    for j in range(N):
        k = 1 + i * N + j
        x[j] = 3.0 * pred[k] - 3.0 * pred[L + k] + pred[2 * L + k]


@njit(inline="always")
def next_step(err, h, err_exp, h_max):
    """Step control after an accepted step: ``h min(2, max(0.2, 0.9 err^-err_exp))``, <= ``h_max``."""
    fac = FAC_MAX if err == 0.0 else min(FAC_MAX, max(0.2, 0.9 * err ** (-err_exp)))
    return min(h * fac, h_max)


@njit(inline="always")
def retry_step(status, err, h, err_exp):
    """Step control after a rejected step: by the error estimate, or halved after a failure."""
    fac = max(0.2, 0.9 * err ** (-err_exp)) if status == OK else 0.5
    return h * min(fac, 0.9)


# ----------------------------------------------------------------------------- the hooks (module docstring)
_HOOK = "a stage problem's hook, compiled only (conedea_plant.esdirk): no problem for line = {!r}"


def start(line, st, c, V, F):
    raise TypeError(_HOOK.format(line))


def factor(line, st, c, V, hg, newton_ab):
    raise TypeError(_HOOK.format(line))


def stages(line, st, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate):
    raise TypeError(_HOOK.format(line))


def error(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol):
    raise TypeError(_HOOK.format(line))


def accept(line, st, h, whole):
    raise TypeError(_HOOK.format(line))


def keep(line, st):
    raise TypeError(_HOOK.format(line))


def restore(line, st):
    raise TypeError(_HOOK.format(line))


def least_stress(line, st, V):
    raise TypeError(_HOOK.format(line))


@njit(cache=True)
def advance(st, line, t_span, V, F):
    """Integrate the state ``st`` (:class:`~conedea_plant.layout.DeaState`) over ``t_span`` [s] at
    constant ``V``, ``F`` (in place; ``line``: the stage problem, module docstring), starting with
    the internal step ``H_NEXT``. Returns ``(status, h_next, info)``: ``info`` is the element that
    folded (status FOLDED) or 0. The Newton factor is reused while the step is the same and Newton
    contracts fast (``theta < REUSE_THETA``), refreshed otherwise or when Newton fails with it.
    ``stats`` accumulates accepted and rejected steps, Newton iterations and Jacobians and keeps
    the last contraction estimate."""
    q, v, a, stats, jac_info, A, sc = st.q, st.v, st.a, st.stats, st.jac_info, st.A, st.sc
    c = plant_constants(st)
    N, s = q.shape[0], A.shape[0]
    g, err_exp, h_max, rtol = A[1, 1], sc[lay.ERR_EXP], sc[lay.H_MAX], sc[lay.RTOL]
    atol_q = rtol * ATOL_LENGTH_FRACTION * (sc[lay.R_O] - sc[lay.R_I])
    atol_v = atol_q * 2.0 * np.pi * VELOCITY_FREQUENCY
    h_min = 1e-14 * max(t_span, 1e-9)
    kq, ka, work, newton_ab = work_arrays(st)
    # theta / (1 - theta) of the last Newton iteration, kept across stages and intervals
    eta_newton = stats[4] if stats[4] > 0.0 else 1e3
    t, steps, last_fold, last_status = 0.0, 0, 0, OK
    start(line, st, c, V, F)  # V, F may have changed
    h = min(sc[lay.H_NEXT], h_max, t_span)
    while t < t_span:
        steps += 1
        if steps > MAX_STEPS_PER_INTERVAL:
            return TOO_MANY_STEPS, h, 0
        rest = t_span - t
        if h >= 0.99 * rest:
            h = rest
        elif 2.0 * h > rest:
            h = 0.5 * rest
        hg = h * g
        whole = t == 0.0 and h == rest  # one step over the interval
        reused = jac_info[0] == 1.0 and jac_info[1] == hg and eta_newton <= REUSE_THETA / (1.0 - REUSE_THETA)
        ok = reused or factor(line, st, c, V, hg, newton_ab)
        status, fold, err = NEWTON_FAILED, 0, 2.0
        if ok:
            status, fold, eta_newton = stages(line, st, c, V, F, h, hg, kq, ka, work, eta_newton, atol_q, atol_v,
                                              rtol, whole and predictor_ready(st.pred, h, N, s))
        if status == OK:
            err = error(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol)
            if not np.isfinite(err):
                status = NOT_FINITE
        if fold != 0:
            last_fold = fold
        if status == OK and err <= 1.0:
            t = t_span if h == rest else t + h
            q[:], v[:], a[:] = work[YQ], work[YV], work[AI]
            keep_stages(st.pred, h, ka, whole)
            accept(line, st, h, whole)
            stats[0] += 1
            h = next_step(err, h, err_exp, h_max)
            last_status = OK
        elif status == NEWTON_FAILED and reused:
            jac_info[0] = 0.0  # an old factor: refresh it and try the same step again
            eta_newton = 1e3
        else:
            stats[1] += 1
            if status != OK:
                last_status = status
            h = retry_step(status, err, h, err_exp)
            if h < h_min:
                return (NEWTON_FAILED if last_status == OK else last_status), h, last_fold
    stats[4] = eta_newton
    # a: the last stage's acceleration (M a = f to Newton's tolerance; the next interval begins by
    # evaluating it again at its own V, F, and the outputs carry the mean acceleration)
    return OK, h, 0


@njit(inline="always")  # into each step: a call would pass the state's views again (~5 % of a step)
def committed(st, line, dt, V, F):
    """One communication interval of the packed state ``st``, committed only if it succeeds:
    :func:`advance` over ``dt`` [s], then (with ``check_tension``) refuse an end state with a stress
    <= 0 (the least stress is left in the ``stress`` segment). On failure the state (``q``, ``v``,
    ``a``, ``stats``, the problem's own unknowns, ``t``, ``h``) is as before the call (the Newton
    factor may have changed: a stale one is only slower) and no stages are kept for the predictor.
    Returns ``(status, info)``."""
    q, v, a, stats, sv, stress, sc = st.q, st.v, st.a, st.stats, st.saved, st.stress, st.sc
    N = q.shape[0]
    for j in range(N):
        sv[j], sv[N + j], sv[2 * N + j] = q[j], v[j], a[j]
    for j in range(5):
        sv[3 * N + j] = stats[j]
    keep(line, st)
    status, h, info = advance(st, line, dt, V, F)
    if status == OK and sc[lay.CHECK_TENSION] != 0.0:
        least_stress(line, st, V)
        if not stress[0] > 0.0:
            status, info = LOST_TENSION, int(stress[1])
    if status != OK:
        for j in range(N):
            q[j], v[j], a[j] = sv[j], sv[N + j], sv[2 * N + j]
        for j in range(5):
            stats[j] = sv[3 * N + j]
        restore(line, st)
        st.pred[:] = 0.0  # the kept stages may be the failed interval's: none
        return status, info
    sc[lay.T] += dt
    sc[lay.H_NEXT] = h
    return OK, 0
