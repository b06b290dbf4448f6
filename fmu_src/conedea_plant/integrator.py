r"""A compiled stiff integrator of ``M qddot = f(q, qdot, V, F)`` (Eq. 10) with step-size control.

Method
------
Singly diagonally implicit Runge-Kutta methods with an explicit first stage (ESDIRK), stiffly
accurate and L-stable, applied to the first-order form ``y = (q, v)``, ``y' = (v, M^-1 f)``. A stage
``Y_i = Z_i + h g k_i`` (``g`` = the diagonal coefficient, ``Z_i = y_n + h sum_{j<i} a_ij k_j``) has
the slope ``k_i = (Yv_i, A_i)``; writing it with the stage acceleration ``A_i`` as the unknown,

    Yv_i = Zv_i + h g A_i,     Yq_i = Zq_i + h g Zv_i + (h g)^2 A_i
    R(A_i) = M A_i - f(Yq_i, Yv_i, V, F) = 0,   dR/dA = M - h g df/dv - (h g)^2 df/dq

(the banded Newton matrix of :meth:`conedea_plant.model.FirstOrderJacobian.solve_shifted`). The
Newton matrix is formed from the analytic Jacobians of the existing kernels (``assemble_energy``
with its Hessian and ``assemble_viscous``) at a step's start, factored by a banded LU with partial
pivoting (bandwidth 3 below, 6 above after pivoting) and used by every stage and iteration
(simplified Newton; every ESDIRK stage has the same diagonal ``g``). The factor is kept for the
next steps while the step size is the same and Newton contracts faster than ``REUSE_THETA`` (the
usual case at a fixed audio-rate communication step); it is refreshed otherwise, and at once when
Newton fails with an old factor. The stage residuals use :func:`force`, an allocation-free fusion of
the sums of ``ConeDEA.generalized_force`` (tested equal to round-off).

Tableaux (``METHODS``):
- ``"trbdf2"``: TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996), 3 stages, order 2, with the
  order-3 companion for the error estimate; ``g = 1 - sqrt(2)/2``.
- ``"esdirk3"``: ESDIRK3(2)4L[2]SA (the implicit part of Kennedy & Carpenter's ARK3(2)4L[2]SA,
  2003), 4 stages, order 3 with an embedded order-2 estimate; ``g = 0.4358665215``.

Error control: the local error estimate ``e = h sum (b_i - bhat_i) k_i`` is filtered by
``(I - h g J)^-1`` (Hosea & Shampine) so that stiff components, which an L-stable method damps, do
not force tiny steps; its weighted RMS norm with the weights ``atol_i + rtol max(|y_n|, |y_n+1|)``
must be <= 1. ``atol`` is ``rtol`` times a vibration scale, ``1e-3 (r_o - r_i)`` for positions (20 um
for Table 1) and that times ``2 pi * 1 kHz`` for velocities, so that ``rtol`` alone sets the accuracy
(positions themselves are about 1000 times larger, so ``rtol |q|`` dominates there).
New step ``h * min(2, max(0.2, 0.9 err^(-1/3)))`` (the estimate is O(h^3) for both tableaux),
never larger than ``h_max`` nor past the end of the interval; a step within 1 % of the rest of the
interval is stretched to land on it. Newton stops when the estimated distance to the solution,
``theta/(1 - theta)`` times the last correction, is below ``NEWTON_KAPPA`` of the tolerance; the
contraction ``theta`` is carried from stage to stage, so a converged-looking first correction is
accepted without a second residual (Hairer & Wanner IV.8).

A trial step is rejected (and halved) when Newton does not converge (rate >= 1 or more than
``NEWTON_MAX`` iterations), a value is not finite, or an element folds over (``r_k >= r_{k-1}``) or a
node reaches the axis. Below ``h_min`` the interval fails with a status naming the cause. An interval
whose end state has a membrane stress <= 0 fails with ``LOST_TENSION`` (the membrane carries no
compression, as on the static branch; checked at the end of every interval, i.e. at the
communication points, by :func:`least_stress`).

The inputs ``V`` and ``F`` are held constant over an interval (zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .elements import (band_matvec_into, domain_code, element_area, element_capacitance,
                       element_stretches, normal_acceleration, tension_message, yeoh_gradient)
from .elements import least_stress as elements_least_stress
from .kernels import assemble_energy, assemble_viscous, nodes_from_q
from . import layout as lay
from .layout import output_size  # noqa: F401  (re-exported: the plant_outputs array length)
from .model import ConeDEA

#: status codes of :func:`advance`
OK, NEWTON_FAILED, FOLDED, NOT_FINITE, TOO_MANY_STEPS, LOST_TENSION = 0, 1, 2, 3, 4, 5

NEWTON_MAX = 8
FAC_MAX = 2.0  # largest step growth per accepted step
REUSE_THETA = 0.1  # the Newton factor is reused while the iteration contracts faster than this
NEWTON_KAPPA = 0.05  # Newton stops at kappa times the error tolerance (Hairer & Wanner's choice)
MAX_STEPS_PER_INTERVAL = 1_000_000
RTOL_RANGE = (1e-14, 0.1)  # the relative tolerances accepted: round-off below, no accuracy above
ATOL_LENGTH_FRACTION = 1e-3  # atol of positions: rtol * 1e-3 (r_o - r_i), a 20 um vibration here
VELOCITY_FREQUENCY = 1000.0  # [Hz]: atol of velocities = atol of positions * 2 pi * 1 kHz


def _trbdf2():
    g = 1.0 - math.sqrt(2.0) / 2.0  # the trapezoidal stage ends at c2 = 2 g = 2 - sqrt 2
    w = math.sqrt(2.0) / 4.0
    A = np.array([[0.0, 0.0, 0.0], [g, g, 0.0], [w, w, g]])
    b = A[-1].copy()
    bhat = np.array([(1.0 - w) / 3.0, (3.0 * w + 1.0) / 3.0, g / 3.0])
    return A, b, bhat, 2, 3


def _esdirk3():
    g = 1767732205903.0 / 4055673282236.0
    A = np.zeros((4, 4))
    A[1, :2] = [g, g]
    A[2, :3] = [2746238789719.0 / 10658868560708.0, -640167445237.0 / 6845629431997.0, g]
    A[3, :4] = [1471266399579.0 / 7840856788654.0, -4482444167858.0 / 7529755066697.0,
                11266239266428.0 / 11593286722821.0, g]
    b = A[-1].copy()
    bhat = np.array([2756255671327.0 / 12835298489170.0, -10771552573575.0 / 22201958757719.0,
                     9247589265047.0 / 10645013368117.0, 2193209047091.0 / 5459859503100.0])
    return A, b, bhat, 3, 2


#: the integrators: (name, the FMU's Integer ``method`` code, tableau). A code is fixed once
#: published: a new method takes a new code, none is renumbered or reused.
_METHOD_TABLE = (("trbdf2", 1, _trbdf2()), ("esdirk3", 2, _esdirk3()))
#: name -> (A, b, bhat, order, embedded order); A[i, i] = g for i >= 1, A[0, 0] = 0, b = A[-1]
METHODS = {name: tableau for name, _, tableau in _METHOD_TABLE}
#: name -> the FMU's code
METHOD_CODES = {name: code for name, code, _ in _METHOD_TABLE}
METHOD_NAMES = tuple(METHODS)


# ----------------------------------------------------------------------------- band LU (numba)
@njit(cache=True)
def band_lu(ab, W, piv):
    """LU with partial pivoting of the (3, 3) band matrix ``ab`` into ``W`` (N, 10), LINPACK style.

    ``W[i, j - i + 3]`` holds row i, column j for ``j`` in ``i-3 .. i+6`` (pivoting fills up to
    6 super-diagonals). Returns False if a pivot is zero.
    """
    N = ab.shape[1]
    for i in range(N):
        for c in range(10):
            W[i, c] = 0.0
        for j in range(max(0, i - 3), min(N, i + 4)):
            W[i, j - i + 3] = ab[3 + i - j, j]
    for k in range(N):
        last = min(N - 1, k + 3)
        p = k
        best = abs(W[k, 3])
        for i in range(k + 1, last + 1):
            a = abs(W[i, k - i + 3])
            if a > best:
                best = a
                p = i
        piv[k] = p
        if best == 0.0 or not np.isfinite(best):
            return False
        jend = min(N - 1, k + 6)
        if p != k:
            for j in range(k, jend + 1):
                t = W[k, j - k + 3]
                W[k, j - k + 3] = W[p, j - p + 3] if j - p + 3 <= 9 else 0.0
                if j - p + 3 <= 9:
                    W[p, j - p + 3] = t
        pivot = W[k, 3]
        for i in range(k + 1, last + 1):
            m = W[i, k - i + 3] / pivot
            W[i, k - i + 3] = m
            if m != 0.0:
                for j in range(k + 1, jend + 1):
                    W[i, j - i + 3] -= m * W[k, j - k + 3]
    return True


@njit(cache=True)
def band_lu_solve(W, piv, b):
    """Solve in place with the factors of :func:`band_lu`."""
    N = b.shape[0]
    for k in range(N):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
        for i in range(k + 1, min(N, k + 4)):
            b[i] -= W[i, k - i + 3] * b[k]
    for k in range(N - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, min(N, k + 7)):
            s -= W[k, j - k + 3] * b[j]
        b[k] = s / W[k, 3]


# ----------------------------------------------------------------------------- the plant (numba)
@njit(cache=True)
def force(q, v, V, F, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn,
          dof, out):
    """``f(q, v, V, F)`` of Eq. 10 into ``out``, without allocating (the per-stage residual).

    The sum of ``ConeDEA.generalized_force`` (``-grad(U_m - V^2 C/2) - J^T D J v - B_zn zdot_n e_n
    + F e_n``) written element by element with the formulas of :mod:`conedea_plant.kernels` (stretches
    Eq. 1, Yeoh Eq. 16, capacitance Eq. 6, Kelvin-Voigt Eqs. 8-9), fused into one loop: the kernels
    allocate their Hessian work arrays at every call, which costs more than the arithmetic at
    n = 5. Tested against ``generalized_force`` to round-off.
    """
    N = q.shape[0]
    a_cap = -0.5 * V * V
    for i in range(N):
        out[i] = 0.0
    for e in range(n):
        # local coordinates (r_a, z_a, r_b, z_b) and rates, fixed ones filled in
        d0, d1, d2, d3 = dof[e, 0], dof[e, 1], dof[e, 2], dof[e, 3]
        ra = q[d0] if d0 >= 0 else r_o
        za = q[d1] if d1 >= 0 else 0.0
        rb = q[d2] if d2 >= 0 else r_i
        zb = q[d3] if d3 >= 0 else 0.0
        vra = v[d0] if d0 >= 0 else 0.0
        vza = v[d1] if d1 >= 0 else 0.0
        vrb = v[d2] if d2 >= 0 else 0.0
        vzb = v[d3] if d3 >= 0 else 0.0
        l1, l2, _, er, ez = element_stretches(ra, za, rb, zb, H[e], Sig[e], lam_p)  # Eq. 1
        c1 = lam_p / H[e]
        c2 = lam_p / Sig[e]
        # Yeoh (Eq. 16) and the capacitance (Eq. 6) as functions of the stretches
        p1, p2 = yeoh_gradient(l1, l2, C10, C20, C30)
        w1 = Omega[e] * p1 + a_cap * 2.0 * cap[e] * l1 * l2 * l2
        w2 = Omega[e] * p2 + a_cap * 2.0 * cap[e] * l1 * l1 * l2
        # Kelvin-Voigt (Eqs. 8-9): eta Omega (ldot_i / l_i) g_i
        ld1 = c1 * (er * (vrb - vra) + ez * (vzb - vza))
        ld2 = c2 * (vra + vrb)
        cv = eta * Omega[e]
        s1 = w1 + cv * ld1 / l1  # coefficient of g1
        s2 = w2 + cv * ld2 / l2  # coefficient of g2
        fr = s1 * c1 * er
        fz = s1 * c1 * ez
        if d0 >= 0:
            out[d0] += fr - s2 * c2
        if d1 >= 0:
            out[d1] += fz
        if d2 >= 0:
            out[d2] += -fr - s2 * c2
        if d3 >= 0:
            out[d3] += -fz
    out[N - 1] += k_e * (l_e - q[N - 1]) + F - B_zn * v[N - 1]


@njit(cache=True)
def geometry_code(q, n, r_o, r_i):
    """0 if ``q`` is in the model's domain; else ``-1`` (not finite), or ``k >= 1``: the first
    element ``k`` that folded over or whose edge reached the axis
    (:func:`conedea_plant.elements.domain_code`)."""
    for i in range(q.shape[0]):
        if not np.isfinite(q[i]):
            return -1
    r, z = nodes_from_q(q, n, r_o, r_i)
    return domain_code(r)


@njit(cache=True)
def least_stress(q, V, H, Sig, c, out):
    """The smallest true membrane stress [Pa] (:func:`conedea_plant.elements.least_stress`) into
    ``out = [stress, element (1..n), direction (1 meridian, 2 circumferential)]``; ``c = [n, r_o,
    r_i, lambda_p, C10, C20, C30, epsilon / t0^2]`` (few arguments: the call is made at every
    communication step)."""
    r, z = nodes_from_q(q, int(c[0]), c[1], c[2])
    out[0], out[1], out[2] = elements_least_stress(r, z, V, H, Sig, c[3], c[4], c[5], c[6], c[7])


@njit(cache=True)
def advance(q, v, a, t_span, V, F, h, rtol, h_max, A, b, bhat, err_exp, n, r_o, r_i, H, Sig,
            Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn, dof, mass_ab, mass_W, mass_piv,
            stats, W, piv, dfdq, jac_info):
    """Integrate over ``t_span`` [s] at constant ``V``, ``F``; ``q``, ``v``, ``a`` are updated in place.

    ``a`` is the acceleration at ``(q, v)`` on entry; ``h`` the internal step to try first.
    ``W``, ``piv`` (the factored Newton matrix), ``dfdq`` (its df/dq band, for the error filter) and
    ``jac_info`` = (valid, h g of the factor) persist between calls: the factor is reused while the
    step is the same and Newton contracts fast (``theta < REUSE_THETA``), and refreshed otherwise
    or when Newton fails with it (before the step is shortened). Returns
    ``(status, h_next, info)``: ``info`` is the element that folded (status FOLDED) or 0. ``stats``
    (5,) accumulates accepted steps, rejected steps, Newton iterations and Jacobian evaluations, and
    keeps the last Newton contraction estimate in ``stats[4]``.
    """
    N = q.shape[0]
    s = A.shape[0]
    g = A[1, 1]
    L = r_o - r_i
    atol_q = rtol * ATOL_LENGTH_FRACTION * L
    atol_v = atol_q * 2.0 * np.pi * VELOCITY_FREQUENCY
    h_min = 1e-14 * max(t_span, 1e-9)
    kq = np.empty((s, N))
    ka = np.empty((s, N))
    Zq = np.empty(N)
    Zv = np.empty(N)
    Yq = np.empty(N)
    Yv = np.empty(N)
    Ai = np.empty(N)
    res = np.empty(N)
    tmp = np.empty(N)
    eq = np.empty(N)
    ev = np.empty(N)
    qn = np.empty(N)
    vn = np.empty(N)
    newton_ab = np.empty((7, N))
    # eta = theta / (1 - theta) of the last Newton iteration, kept across stages and intervals:
    # a first correction that small times eta is converged (Hairer & Wanner IV.8)
    eta_newton = stats[4] if stats[4] > 0.0 else 1e3
    t = 0.0
    steps = 0
    last_fold = 0
    last_status = OK
    # the acceleration at the start is recomputed: V, F may have changed since the last interval
    force(q, v, V, F, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn,
          dof, a)
    band_lu_solve(mass_W, mass_piv, a)
    h = min(h, h_max, t_span)
    while t < t_span:
        steps += 1
        if steps > MAX_STEPS_PER_INTERVAL:
            return TOO_MANY_STEPS, h, 0
        rest = t_span - t
        if h >= 0.99 * rest:
            h = rest
        hg = h * g
        reused = (jac_info[0] == 1.0 and jac_info[1] == hg
                  and eta_newton <= REUSE_THETA / (1.0 - REUSE_THETA))
        if reused:
            ok = True
        else:
            # Newton matrix at the start of the step: M - h g df/dv - (h g)^2 df/dq
            _, _, hess = assemble_energy(q, 1.0, -0.5 * V * V, True, n, r_o, r_i, H, Sig, Omega,
                                         cap, lam_p, C10, C20, C30, k_e, l_e, dof)
            _, b_ab, dq_ab = assemble_viscous(q, v, eta, n, r_o, r_i, H, Sig, Omega, lam_p, dof)
            stats[3] += 1
            for r in range(7):
                for j in range(N):
                    dfdq[r, j] = -(hess[r, j] + dq_ab[r, j])
                    newton_ab[r, j] = mass_ab[r, j] + hg * b_ab[r, j] - hg * hg * dfdq[r, j]
            newton_ab[3, N - 1] += hg * B_zn
            ok = band_lu(newton_ab, W, piv)
            jac_info[0] = 1.0 if ok else 0.0
            jac_info[1] = hg
        status = OK
        if ok:
            for j in range(N):
                kq[0, j] = v[j]
                ka[0, j] = a[j]
                Ai[j] = a[j]
            for i in range(1, s):
                for j in range(N):
                    sq = 0.0
                    sv = 0.0
                    for m in range(i):
                        sq += A[i, m] * kq[m, j]
                        sv += A[i, m] * ka[m, j]
                    Zq[j] = q[j] + h * sq
                    Zv[j] = v[j] + h * sv
                converged = False
                prev = 0.0
                for it in range(NEWTON_MAX):
                    stats[2] += 1
                    for j in range(N):
                        Yv[j] = Zv[j] + hg * Ai[j]
                        Yq[j] = Zq[j] + hg * Zv[j] + hg * hg * Ai[j]
                    force(Yq, Yv, V, F, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e,
                          l_e, eta, B_zn, dof, tmp)
                    band_matvec_into(mass_ab, Ai, res)
                    for j in range(N):
                        res[j] = tmp[j] - res[j]  # -R(A)
                    band_lu_solve(W, piv, res)
                    norm = 0.0
                    finite = True
                    for j in range(N):
                        Ai[j] += res[j]
                        dq = hg * hg * res[j] / (atol_q + rtol * abs(Zq[j]))
                        dv = hg * res[j] / (atol_v + rtol * abs(Zv[j]))
                        norm += dq * dq + dv * dv
                        if not np.isfinite(res[j]):
                            finite = False
                    if not finite:
                        break
                    norm = np.sqrt(norm / (2 * N))
                    if it > 0:
                        rate = norm / prev
                        if rate >= 1.0:
                            break
                        eta_newton = max(rate / (1.0 - rate), 1e-2)
                        if eta_newton * norm <= NEWTON_KAPPA:
                            converged = True
                            break
                    elif eta_newton * norm <= NEWTON_KAPPA:
                        converged = True
                        break
                    prev = norm
                if not converged:
                    status = NEWTON_FAILED
                    break
                for j in range(N):
                    Yv[j] = Zv[j] + hg * Ai[j]
                    Yq[j] = Zq[j] + hg * Zv[j] + hg * hg * Ai[j]
                    kq[i, j] = Yv[j]
                    ka[i, j] = Ai[j]
                if i < s - 1:
                    fold = geometry_code(Yq, n, r_o, r_i)
                    if fold != 0:
                        status = FOLDED if fold > 0 else NOT_FINITE
                        last_fold = fold
                        break
        else:
            status = NEWTON_FAILED
        err = 2.0
        if status == OK:
            fold = geometry_code(Yq, n, r_o, r_i)  # Yq, Yv: the last stage = the new state
            if fold != 0:
                status = FOLDED if fold > 0 else NOT_FINITE
                last_fold = fold
        if status == OK:
            for j in range(N):
                sq = 0.0
                sv = 0.0
                for m in range(s):
                    sq += (b[m] - bhat[m]) * kq[m, j]
                    sv += (b[m] - bhat[m]) * ka[m, j]
                eq[j] = h * sq
                ev[j] = h * sv
            # filter (I - h g J)^-1 e: ev' = LU^-1 (M ev + h g df/dq eq), eq' = eq + h g ev'
            band_matvec_into(mass_ab, ev, tmp)
            band_matvec_into(dfdq, eq, res)
            for j in range(N):
                tmp[j] += hg * res[j]
            band_lu_solve(W, piv, tmp)
            err = 0.0
            for j in range(N):
                e_v = tmp[j]
                e_q = eq[j] + hg * e_v
                wq = atol_q + rtol * max(abs(q[j]), abs(Yq[j]))
                wv = atol_v + rtol * max(abs(v[j]), abs(Yv[j]))
                err += (e_q / wq) ** 2 + (e_v / wv) ** 2
            err = np.sqrt(err / (2 * N))
            if not np.isfinite(err):
                status = NOT_FINITE
        if status == OK and err <= 1.0:
            t = t_span if h == rest else t + h
            for j in range(N):
                q[j] = Yq[j]
                v[j] = Yv[j]
                a[j] = Ai[j]
            stats[0] += 1
            fac = FAC_MAX if err == 0.0 else min(FAC_MAX, max(0.2, 0.9 * err ** (-err_exp)))
            h = min(h * fac, h_max)
            last_status = OK
        elif status == NEWTON_FAILED and reused:
            jac_info[0] = 0.0  # an old factor: refresh it and try the same step again
            eta_newton = 1e3
        else:
            stats[1] += 1
            if status == OK:
                fac = max(0.2, 0.9 * err ** (-err_exp))
            else:
                fac = 0.5
                last_status = status
            h = h * min(fac, 0.9)
            if h < h_min:
                if last_status == OK:
                    last_status = NEWTON_FAILED
                return last_status, h, last_fold
    stats[4] = eta_newton
    # the acceleration at the end (the last stage solves M A = f up to the Newton tolerance)
    force(q, v, V, F, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn,
          dof, a)
    band_lu_solve(mass_W, mass_piv, a)
    return OK, h, 0


@njit(cache=True)
def element_outputs(q, v, a, n, r_o, r_i, normal_acc, area, r_mid, z_mid, r_nodes, z_nodes,
                    vr_nodes, vz_nodes):
    """What the radiator needs per element, and the node motion (Eqs. 6, 11-14).

    ``normal_acc[k] = n_k . (a_{k-1} + a_k)/2`` with ``n_k = [z_{k-1} - z_k, r_k - r_{k-1}] / L_k``
    (towards the listener; the rows of ``radiator.normal_projection``), ``area = pi (r_{k-1} + r_k) L_k``,
    the mid-point ``(r_mid, z_mid)``.
    """
    r, z = nodes_from_q(q, n, r_o, r_i)
    vr, vz = nodes_from_q(v, n, 0.0, 0.0)
    ar, az = nodes_from_q(a, n, 0.0, 0.0)
    for j in range(n + 1):
        r_nodes[j] = r[j]
        z_nodes[j] = z[j]
        vr_nodes[j] = vr[j]
        vz_nodes[j] = vz[j]
    for k in range(n):
        dr = r[k + 1] - r[k]
        dz = z[k + 1] - z[k]
        normal_acc[k] = normal_acceleration(r[k], z[k], r[k + 1], z[k + 1], ar[k], az[k], ar[k + 1], az[k + 1])
        area[k] = element_area(r[k], r[k + 1], np.sqrt(dr * dr + dz * dz))
        r_mid[k] = 0.5 * (r[k] + r[k + 1])
        z_mid[k] = 0.5 * (z[k] + z[k + 1])


@njit(cache=True)
def plant_outputs(q, v, a, n, r_o, r_i, H, Sig, Omega, cap, lam_p, y):
    """Every output of the plant in one flat array ``y`` (one call per communication step).

    Layout: the plant fields of :data:`conedea_plant.layout.OUTPUTS` (``a_n``, ``S``, ``r_mid``,
    ``z_mid`` per element, see :func:`element_outputs`; the edges' ``r``, ``z``, ``vr``, ``vz``; the
    capacitance ``C = sum cap_k (lambda_1k lambda_2k)^2`` [F], Eq. 6).
    """
    o = (lay.y_offset(lay.A_N, n), lay.y_offset(lay.S, n), lay.y_offset(lay.R_MID, n),
         lay.y_offset(lay.Z_MID, n), lay.y_offset(lay.R, n), lay.y_offset(lay.Z, n),
         lay.y_offset(lay.VR, n), lay.y_offset(lay.VZ, n), lay.y_offset(lay.C, n))
    element_outputs(q, v, a, n, r_o, r_i, y[o[0]:o[1]], y[o[1]:o[2]], y[o[2]:o[3]], y[o[3]:o[4]],
                    y[o[4]:o[5]], y[o[5]:o[6]], y[o[6]:o[7]], y[o[7]:o[8]])
    r = y[o[4]:o[5]]
    z = y[o[5]:o[6]]
    cap_total = 0.0
    for k in range(n):
        l1, l2, _, _, _ = element_stretches(r[k], z[k], r[k + 1], z[k + 1], H[k], Sig[k], lam_p)
        cap_total += element_capacitance(cap[k], l1, l2)
    y[o[8]] = cap_total


@njit(cache=True)
def charge_outputs(y, n, V, dt):
    """The charge ``Q = C V`` [C] of the output array ``y`` (its ``C`` filled by
    :func:`plant_outputs`) and the mean current ``(Q - Q_before) / dt`` [A] over the last
    communication step (0 if ``dt`` is 0: at initialisation)."""
    iQ = lay.y_offset(lay.Q, n)
    Q = y[lay.y_offset(lay.C, n)] * V
    y[lay.y_offset(lay.I, n)] = (Q - y[iQ]) / dt if dt > 0.0 else 0.0
    y[iQ] = Q


# ----------------------------------------------------------------------------- Python wrapper
STATUS_TEXT = {
    NEWTON_FAILED: "the Newton iteration of the implicit step did not converge however small the step",
    FOLDED: "element {info} folded over or reached the axis",
    NOT_FINITE: "the state became non-finite",
    TOO_MANY_STEPS: f"more than {MAX_STEPS_PER_INTERVAL} internal steps in one interval",
    LOST_TENSION: "loss of tension in element {info} (a membrane needs a stress > 0)",  # step(): the full one
}


class IntegrationError(RuntimeError):
    """An interval could not be integrated; ``status`` is one of the codes of this module."""

    def __init__(self, message: str, status: int, element: int = 0):
        self.status = status
        self.element = element
        super().__init__(message)


@dataclass
class IntegratorState:
    """Everything :class:`DeaIntegrator` needs to continue: a copy can be restored exactly."""

    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    h: float
    stats: np.ndarray
    #: the factored Newton matrix reused from step to step: LU rows, pivots, df/dq, (valid, h g)
    W: np.ndarray
    piv: np.ndarray
    dfdq: np.ndarray
    jac_info: np.ndarray

    def copy(self) -> "IntegratorState":
        return IntegratorState(self.t, self.q.copy(), self.v.copy(), self.a.copy(), self.h,
                               self.stats.copy(), self.W.copy(), self.piv.copy(), self.dfdq.copy(),
                               self.jac_info.copy())


class DeaIntegrator:
    """Step the nonlinear plant over communication intervals (see the module docstring).

    ``rtol`` is the relative tolerance, ``h_max`` [s] the largest internal step, ``method`` a key of
    :data:`METHODS`.
    """

    def __init__(self, model: ConeDEA, q0: np.ndarray, v0: np.ndarray | None = None,
                 rtol: float = 1e-6, h_max: float = 1e-3, method: str = "esdirk3", t0: float = 0.0,
                 check_tension: bool = True):
        if method not in METHODS:
            raise ValueError(f"unknown integrator method '{method}' (valid: {', '.join(METHODS)})")
        if not (np.isfinite(rtol) and RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]):
            raise ValueError(f"relative tolerance rtol = {rtol} violates {RTOL_RANGE[0]:g} <= rtol <= {RTOL_RANGE[1]:g}")
        if not (np.isfinite(h_max) and h_max > 0.0):
            raise ValueError(f"largest internal step h_max = {h_max} s violates h_max > 0")
        self.model = model
        #: refuse an interval that ends with a membrane stress <= 0 (LOST_TENSION): the membrane
        #: carries no compression, as on the static branch (checked at communication points)
        self.check_tension = bool(check_tension)
        pp = model.params
        self._tension_consts = np.array([model.n, pp.r_o, pp.r_i, pp.lambda_p, pp.C10, pp.C20, pp.C30,
                                         pp.epsilon / pp.t0**2])
        self._stress = np.zeros(3)
        self.rtol = float(rtol)
        self.h_max = float(h_max)
        self.method = method
        A, b, bhat, p, phat = METHODS[method]
        self._A, self._b, self._bhat = A, b, bhat
        self._err_exp = 1.0 / (min(p, phat) + 1.0)
        p_ = model.params
        self._consts = (model.n, p_.r_o, p_.r_i, model.H, model.Sig, model.Omega, model.cap,
                        p_.lambda_p, p_.C10, p_.C20, p_.C30, p_.k_e, p_.l_e, p_.eta, p_.B_zn,
                        model.dof)
        self._mass_ab = np.ascontiguousarray(model.mass.ab)
        self._mass_W = np.empty((model.N, 10))
        self._mass_piv = np.empty(model.N, dtype=np.int64)
        band_lu(self._mass_ab, self._mass_W, self._mass_piv)
        N = model.N
        v0 = np.zeros(N) if v0 is None else np.asarray(v0, dtype=float)
        self.state = IntegratorState(float(t0), np.array(q0, dtype=float), v0.copy(), np.zeros(N),
                                     min(1e-6, self.h_max), np.zeros(5), np.zeros((N, 10)),
                                     np.zeros(N, dtype=np.int64), np.zeros((7, N)), np.zeros(2))

    def acceleration(self, q, v, V, F) -> np.ndarray:
        """``M^-1 f(q, v, V, F)`` [m/s^2]."""
        a = np.empty(self.model.N)
        c = self._consts
        force(np.asarray(q, dtype=float), np.asarray(v, dtype=float), float(V), float(F), *c, a)
        band_lu_solve(self._mass_W, self._mass_piv, a)
        return a

    def step(self, dt: float, V: float, F: float = 0.0) -> None:
        """Advance ``dt`` [s] at constant ``V`` [V], ``F`` [N]; raises :class:`IntegrationError`.

        On failure the state is left as it was before the call.
        """
        st = self.state
        q, v, a = st.q.copy(), st.v.copy(), st.a.copy()
        stats = st.stats.copy()
        # the reused factor may change even in a failed call; a stale one is only slower
        status, h, info = advance(q, v, a, dt, V, F, st.h, self.rtol, self.h_max,
                                  self._A, self._b, self._bhat, self._err_exp, *self._consts,
                                  self._mass_ab, self._mass_W, self._mass_piv, stats, st.W, st.piv,
                                  st.dfdq, st.jac_info)
        if status == OK and self.check_tension:
            least_stress(q, V, self.model.H, self.model.Sig, self._tension_consts, self._stress)
            if not self._stress[0] > 0.0:
                status, info = LOST_TENSION, self._stress[1]
        if status != OK:
            text = STATUS_TEXT[status].format(info=int(info))
            if status == LOST_TENSION:
                text = tension_message(self._stress[2], info, self._stress[0])
            raise IntegrationError(f"at t = {st.t + dt if status == LOST_TENSION else st.t:.9g} s, "
                                   f"V = {V:.6g} V, F_ext = {F:.6g} N: " + text, status, int(info))
        st.t += dt
        st.q, st.v, st.a, st.h, st.stats = q, v, a, h, stats

    def outputs(self) -> dict[str, np.ndarray]:
        """Per-element radiator inputs and node motion at the current state (see :func:`element_outputs`)."""
        n = self.model.n
        out = {k: np.empty(n) for k in ("normal_acceleration", "area", "r_mid", "z_mid")}
        nodes = {k: np.empty(n + 1) for k in ("r", "z", "vr", "vz")}
        p = self.model.params
        st = self.state
        element_outputs(st.q, st.v, st.a, n, p.r_o, p.r_i, out["normal_acceleration"], out["area"],
                        out["r_mid"], out["z_mid"], nodes["r"], nodes["z"], nodes["vr"], nodes["vz"])
        out.update(nodes)
        return out

    def plant_outputs(self, y: np.ndarray) -> None:
        """Fill ``y`` (length :func:`output_size`) with every output at the current state."""
        c = self._consts
        st = self.state
        plant_outputs(st.q, st.v, st.a, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], y)
