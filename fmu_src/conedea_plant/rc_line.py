r"""The electrodes' RC line in the compiled integrator (issue 15 item 2, time domain).

The plant with electrode resistance (:mod:`conedea_plant.electrodes`: ``R_sq`` per electrode, both
in series, fed at the frame; the amplifier's open-circuit voltage ``V_a`` behind ``R_s``) is the DAE

    M q'' = f_m(q, q', F) + sum_k (V_k^2 / 2) grad C_k(q)                  (Eq. 10, per element)
    Q_k'  = g_k (V_{k-1} - V_k) - g_{k+1} (V_k - V_{k+1}),   V_0 = V_a,  g_{n+1} = 0
    0     = C_k(q) V_k - Q_k                                               (k = 1..n)

with the element charges ``Q_k`` the differential states and the element voltages ``V_k`` algebraic
(index 1: ``C_k > 0``). ``f_m`` is Eq. 10's force without the electrostatic part; the force at a
given ``V_k`` is :func:`conedea_plant.dynamics.force` with ``V = 1`` and the capacitance coefficients
``cap_k V_k^2`` (the electrostatic term of element k is ``-(V^2/2) cap_k (l1 l2)^2`` differentiated: one
implementation of Eq. 10 for both paths).

Which state: the charges. ``Q_k' = I_k(V)`` is linear in ``V`` and free of ``q'``; Kirchhoff's
charge balance holds to round-off in the discretisation (the charge drawn over a step is ``sum_k
Q_k`` at its end minus at its start, so the FMU's mean current is the exact mean of ``g_1 (V_a -
V_1)``); and with ``V_k`` (not ``Q_k``) as the stage unknowns the Newton matrix stays banded: row k
of the line couples ``V_{k-1}, V_k, V_{k+1}`` and element k's four coordinates only, whereas
eliminating ``V = Q / C(q)`` would couple ``Q_k'`` to the coordinates of elements k-1 .. k+1
(bandwidth 5 in the order below, and a ``1/C^2`` in the Jacobian). The voltage form (``C_k V_k' =
I_k - V_k grad C_k . q'``) has the same bandwidth but couples to the velocities and conserves charge
only to the tolerance.

Stages (the ESDIRK of :mod:`conedea_plant.integrator`, run by the same driver,
:func:`conedea_plant.esdirk.advance`, with this module's stage problem :class:`RcWork`: the same
tableau, step control, factor reuse and Newton predictor, which extrapolates the stage voltages as
the accelerations): the stage unknowns are the acceleration ``A`` (N) and the element voltages ``U`` (n);
``Yq = Zq + h g Zv + (h g)^2 A``, ``Yv = Zv + h g A``, ``YQ = ZQ + h g I(U)`` and

    R_m = M A - f(Yq, Yv; U, F) = 0,      R_e = C(Yq) U - ZQ - h g I(U) = 0

    d(R_m, R_e)/d(A, U) = [ M - hg f_v - hg^2 f_q|_U      -U_k grad C_k       ]
                          [ hg^2 U_k grad C_k^T           diag C + hg L_g     ]

(``L_g`` the ladder's conductance matrix of :class:`~conedea_plant.electrodes.ElectrodeLine`). In the
order ``[V_1, r_1, z_1, V_2, r_2, z_2, ..., V_n, z_n]`` (:meth:`ElectrodeLine.order`) it has bandwidth
4: one banded LU with partial pivoting of size ``3n - 1`` (the mechanics alone: ``2n - 1``,
bandwidth 3), formed at a step's start and reused like the mechanics' (simplified Newton).
The RC time constants (about 0.1 ms at 100 kOhm/sq for Table 1, the fastest ladder mode far
shorter) are stiff against an audio step; the L-stable methods damp them and the error filter
below keeps them from forcing small steps.

Error estimate: ``e = h sum (b_i - bhat_i) k_i`` on ``(q, v, Q)`` filtered by ``(I - h g J)^-1``
(Hosea & Shampine) with ``J`` the ODE's Jacobian after ``V = Q / C(q)``; with ``eV = V_q eq' + V_Q eQ'``
the filtered errors solve the Newton matrix's system

    [ev'; hg eV'] = W^-1 [M ev + hg f_q eq;  hg (eQ - V grad C^T eq)],   eq' = eq + hg ev',
    eQ' = C eV' + V grad C^T eq'

and enter the weighted RMS norm with the weights ``atol_Q + rtol max(|Q_n|, |Q_n+1|)``,
``atol_Q,k = rtol cap_k 1 V``. Newton's corrections of ``U`` are weighted by ``rtol (1 V + |U|)``.

With ``R_sq = R_s = 0`` none of this runs: :class:`~conedea_plant.integrator.DeaIntegrator` and the
fused block call the paper's :func:`conedea_plant.integrator.step` (bit-identical results).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from . import esdirk
from . import layout as lay
from .banded import band_lu_solve
from .dynamics import force, geometry_code, output_acceleration, plant_outputs
from .elements import band_matvec_into, element_capacitance, element_stretches, true_stresses
from .esdirk import (AI, FOLDED, NEWTON_FAILED, NEWTON_KAPPA, NEWTON_MAX, NOT_FINITE, OK, YQ, YV, committed,
                     plant_constants, predict_stage)
from .errors import ParameterError
from .kernels import assemble_energy, assemble_viscous
from .layout import keep_stages, matrix_view, state_views

#: the coupled Newton matrix's bandwidth (each element's voltage beside its outer edge)
BW = 4
#: [V]: the voltage scale of the line's absolute tolerances (rtol times this)
ATOL_VOLTAGE = 1.0


# ----------------------------------------------------------------------------- pieces
@njit(inline="always")
def position(j):
    """Position of the coordinate ``q[j]`` in the coupled order (``V_k``, 0-based k, is at ``3 k``):
    node ``j // 2 + 1``'s r (even j; z_n, the last, too) or z at ``3 node - 2 + j % 2``."""
    return 3 * (j // 2 + 1) - 2 + (j % 2)


@njit(inline="always")
def element_capacitance_gradient(e, q, dof, r_o, r_i, H, Sig, lam_p, cap, grad):
    """``C_e`` [F] (Eq. 6) of element ``e`` at ``q``, and its gradient on the local coordinates
    ``(r_a, z_a, r_b, z_b)`` into ``grad`` [F/m]: ``2 cap l1 l2 (l2 grad l1 + l1 grad l2)``."""
    d0, d1, d2, d3 = dof[e, 0], dof[e, 1], dof[e, 2], dof[e, 3]
    ra = q[d0] if d0 >= 0 else r_o
    za = q[d1] if d1 >= 0 else 0.0
    rb = q[d2] if d2 >= 0 else r_i
    zb = q[d3] if d3 >= 0 else 0.0
    l1, l2, _, er, ez = element_stretches(ra, za, rb, zb, H[e], Sig[e], lam_p)
    c1 = lam_p / H[e]
    c2 = lam_p / Sig[e]
    s = 2.0 * cap[e] * l1 * l2
    grad[0] = s * (-l2 * c1 * er + l1 * c2)
    grad[1] = -s * l2 * c1 * ez
    grad[2] = s * (l2 * c1 * er + l1 * c2)
    grad[3] = s * l2 * c1 * ez
    return element_capacitance(cap[e], l1, l2)


@njit(inline="always")
def ladder_currents(g, V_a, U, out):
    """``I_k = g_k (U_{k-1} - U_k) - g_{k+1} (U_k - U_{k+1})`` [A] into ``out`` (``U_0 = V_a``)."""
    n = U.shape[0]
    into = g[0] * (V_a - U[0])
    for k in range(n):
        nxt = g[k + 1] * (U[k] - U[k + 1]) if k + 1 < n else 0.0
        out[k] = into - nxt
        into = nxt


@njit(inline="always")
def rc_force(c, q, v, U, F, capv, out):
    """``f(q, v; U, F)`` into ``out``: :func:`conedea_plant.dynamics.force` with the per-element
    voltages as the capacitance coefficients ``cap_k U_k^2`` at ``V = 1`` (``c``: ``plant_constants``)."""
    cap = c[6]
    for e in range(U.shape[0]):
        capv[e] = cap[e] * U[e] * U[e]
    force(q, v, 1.0, F, c[0], c[1], c[2], c[3], c[4], c[5], capv, c[7], c[8], c[9], c[10], c[11], c[12],
          c[13], c[14], c[15], out)


@njit(inline="always")
def _lu_solve(W, piv, b):
    """Solve in place with the factors of :func:`band_lu_rows` (bandwidth :data:`BW`)."""
    M, l = b.shape[0], BW
    for k in range(M):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
        for i in range(k + 1, min(M, k + l + 1)):
            b[i] -= W[i, k - i + l] * b[k]
    for k in range(M - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, min(M, k + 2 * l + 1)):
            s -= W[k, j - k + l] * b[j]
        b[k] = s / W[k, l]


@njit(cache=True)
def band_lu_rows(W, piv):
    """LU with partial pivoting, in place, of the band matrix held by rows in ``W`` (M, 3 BW + 1):
    ``W[i, j - i + BW]`` is row i, column j (``j`` in ``i - BW .. i + 2 BW``: pivoting fills BW more
    super-diagonals; those columns are zero on entry). Returns False if a pivot is zero."""
    M, l = W.shape[0], BW
    for k in range(M):
        last = min(M - 1, k + l)
        p = k
        best = abs(W[k, l])
        for i in range(k + 1, last + 1):
            a = abs(W[i, k - i + l])
            if a > best:
                best = a
                p = i
        piv[k] = p
        if best == 0.0 or not np.isfinite(best):
            return False
        jend = min(M - 1, k + 2 * l)
        if p != k:
            for j in range(k, jend + 1):
                t = W[k, j - k + l]
                W[k, j - k + l] = W[p, j - p + l]
                W[p, j - p + l] = t
        pivot = W[k, l]
        for i in range(k + 1, last + 1):
            m = W[i, k - i + l] / pivot
            W[i, k - i + l] = m
            if m != 0.0:
                for j in range(k + 1, jend + 1):
                    W[i, j - i + l] -= m * W[k, j - k + l]
    return True


# ----------------------------------------------------------------------------- the Newton matrix
@njit(cache=True)
def rc_newton_matrix(c, q, v, U, g, hg, mass_ab, W, piv, dfdq, jac_info, stats, capv, grad):
    """Form the coupled Newton matrix (module docstring) at ``(q, v, U)`` into ``W`` and factor it;
    keeps ``f_q|_U`` in ``dfdq`` for the error filter. Returns False if a pivot is zero."""
    n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn, dof = c
    N, l = q.shape[0], BW
    for e in range(n):
        capv[e] = cap[e] * U[e] * U[e]
    _, _, hess = assemble_energy(q, 1.0, -0.5, True, n, r_o, r_i, H, Sig, Omega, capv, lam_p, C10, C20, C30,
                                 k_e, l_e, dof)
    _, b_ab, dq_ab = assemble_viscous(q, v, eta, n, r_o, r_i, H, Sig, Omega, lam_p, dof)
    stats[3] += 1
    W[:, :] = 0.0
    for r in range(7):
        for j in range(N):
            dfdq[r, j] = -(hess[r, j] + dq_ab[r, j])
            i = j + r - 3
            if 0 <= i < N:
                pi, pj = position(i), position(j)
                if abs(pi - pj) <= l:  # the rest of the (3, 3) band is structurally zero
                    W[pi, pj - pi + l] += mass_ab[r, j] + hg * b_ab[r, j] - hg * hg * dfdq[r, j]
    W[position(N - 1), l] += hg * B_zn
    for e in range(n):
        pv = 3 * e
        C = element_capacitance_gradient(e, q, dof, r_o, r_i, H, Sig, lam_p, cap, grad)
        for i in range(4):
            d = dof[e, i]
            if d >= 0:
                pd = position(d)
                W[pd, pv - pd + l] -= U[e] * grad[i]
                W[pv, pd - pv + l] += hg * hg * U[e] * grad[i]
        W[pv, l] += C + hg * g[e]
        if e + 1 < n:
            W[pv, l] += hg * g[e + 1]
            W[pv, 3 + l] -= hg * g[e + 1]
            W[pv + 3, l - 3] -= hg * g[e + 1]
    ok = band_lu_rows(W, piv)
    jac_info[0] = 1.0 if ok else 0.0
    jac_info[1] = hg
    return ok


# ----------------------------------------------------------------------------- one stage, one step
#: rows of the line's work array ``we``: ZQ, the stage voltages U, currents I, capacitances, cap U^2,
#: the step-start voltages' error terms
_ZQ, _U, _I, _CS, _CAPV, _EQ = range(6)

#: the line's stage problem for :func:`conedea_plant.esdirk.advance` (its ``line``): the work arrays,
#: views of the state's ``work_rc`` segment (:func:`rc_work_arrays`): the stage currents ``kQ`` and
#: voltages ``kU`` (s x n each, ``kU`` kept for the predictor), the rows ``we`` (6 x n), the new charges
#: ``YQ`` (n), the charges' absolute tolerances ``atol_Q`` (n), the coupled right-hand side ``x`` (3n - 1)
#: and one element's capacitance gradient ``grad`` (4)
RcWork = namedtuple("RcWork", ["kQ", "kU", "we", "YQ", "atol_Q", "x", "grad"])


@njit(inline="always")
def rc_work_arrays(st):
    """:class:`RcWork` in the state's ``work_rc`` segment (no allocation per interval)."""
    n, s, w = st.n, st.A.shape[0], st.work_rc
    o = 2 * s * n
    x0 = o + 8 * n
    return RcWork(matrix_view(w[:s * n], s, n), matrix_view(w[s * n:o], s, n), matrix_view(w[o:o + 6 * n], 6, n),
                  w[o + 6 * n:o + 7 * n], w[o + 7 * n:x0], w[x0:x0 + 3 * n - 1], w[x0 + 3 * n - 1:x0 + 3 * n + 3])


@njit(cache=True)
def _rc_newton(c, g, V_a, F, hg, mass_ab, W, piv, stats, work, we, x, grad, eta_newton, atol_q, atol_v,
               atol_V, rtol):
    """The simplified Newton iteration of one stage: ``work[4]`` (A) and ``we[_U]`` (U); returns
    ``(converged, eta_newton)``. Unlike the mechanics' it accepts no first correction, however small:
    the factor, reused over many intervals, is that of other element voltages (the electrostatic
    stiffness goes with ``U^2``, which swings by tens of percent over a period of the drive), so the
    contraction carried from earlier stages may be stale; the second iteration measures it (and a
    slow one refreshes the factor). Accepting the first (with the predictor's small corrections)
    left a drift of the disc's mean position 5 times that of the second (tests/benchmarks/rc_accuracy.py)."""
    Zq, Zv, Yq, Yv, Ai, res, tmp = work[0], work[1], work[2], work[3], work[4], work[5], work[6]
    ZQ, U, I, Cs, capv = we[_ZQ], we[_U], we[_I], we[_CS], we[_CAPV]
    n, r_o, r_i, H, Sig, lam_p, cap, dof = c[0], c[1], c[2], c[3], c[4], c[7], c[6], c[15]
    N = Yq.shape[0]
    prev = 0.0
    for it in range(NEWTON_MAX):
        stats[2] += 1
        for j in range(N):
            Yv[j] = Zv[j] + hg * Ai[j]
            Yq[j] = Zq[j] + hg * Zv[j] + hg * hg * Ai[j]
        rc_force(c, Yq, Yv, U, F, capv, tmp)
        band_matvec_into(mass_ab, Ai, res)
        ladder_currents(g, V_a, U, I)
        for j in range(N):
            x[position(j)] = tmp[j] - res[j]  # -R_m
        for e in range(n):
            Cs[e] = element_capacitance_gradient(e, Yq, dof, r_o, r_i, H, Sig, lam_p, cap, grad)
            x[3 * e] = ZQ[e] + hg * I[e] - Cs[e] * U[e]  # -R_e
        _lu_solve(W, piv, x)
        norm = 0.0
        finite = True
        for j in range(N):
            d = x[position(j)]
            Ai[j] += d
            dq = hg * hg * d / (atol_q + rtol * abs(Zq[j]))
            dv = hg * d / (atol_v + rtol * abs(Zv[j]))
            norm += dq * dq + dv * dv
            finite = finite and np.isfinite(d)
        for e in range(n):
            d = x[3 * e]
            du = d / (atol_V + rtol * abs(U[e]))
            U[e] += d
            norm += du * du
            finite = finite and np.isfinite(d)
        if not finite:
            return False, eta_newton
        norm = np.sqrt(norm / (2 * N + n))
        if it > 0:
            rate = norm / prev
            if rate >= 1.0:
                return False, eta_newton
            eta_newton = max(rate / (1.0 - rate), 1e-2)
        if it > 0 and eta_newton * norm <= NEWTON_KAPPA:  # (no first correction: the docstring)
            return True, eta_newton
        prev = norm
    return False, eta_newton


@njit(cache=True)
def rc_stage_solve(st, line, c, V_a, F, h, hg, kq, ka, work, eta_newton, atol_q, atol_v, rtol, extrapolate):
    """Every implicit stage of one step of size ``h`` (``line``: :class:`RcWork`): the last stage, the
    new state, is left in ``work``'s rows ``YQ, YV, AI`` (q, v, a), ``line.YQ`` and ``line.we[_U]``.
    Newton starts each stage from the previous stage's unknowns, or with ``extrapolate`` from
    :func:`conedea_plant.esdirk.predict_stage` (accelerations and voltages). Returns ``(status,
    element that folded, eta_newton)``."""
    q, v, a, Q, Vel, g, A = st.q, st.v, st.a, st.Q_el, st.V_el, st.g_el, st.A
    kQ, kU, we, YQ_el = line.kQ, line.kU, line.we, line.YQ
    Zq, Zv, Yq, Yv, Ai = work[0], work[1], work[YQ], work[YV], work[AI]
    ZQ, U, I = we[_ZQ], we[_U], we[_I]
    N, n, s = q.shape[0], Q.shape[0], A.shape[0]
    for j in range(N):
        kq[0, j] = v[j]
        ka[0, j] = a[j]
        Ai[j] = a[j]
    ladder_currents(g, V_a, Vel, I)
    for e in range(n):
        kQ[0, e] = I[e]
        U[e] = Vel[e]
        kU[0, e] = Vel[e]
    for i in range(1, s):
        for j in range(N):
            sq = 0.0
            sv = 0.0
            for m in range(i):
                sq += A[i, m] * kq[m, j]
                sv += A[i, m] * ka[m, j]
            Zq[j] = q[j] + h * sq
            Zv[j] = v[j] + h * sv
        for e in range(n):
            sQ = 0.0
            for m in range(i):
                sQ += A[i, m] * kQ[m, e]
            ZQ[e] = Q[e] + h * sQ
        if extrapolate:
            predict_stage(i, st.pred, Ai)
            predict_stage(i, st.pred_rc, U)
        converged, eta_newton = _rc_newton(c, g, V_a, F, hg, st.mass_ab, st.W_rc, st.piv_rc, st.stats, work, we,
                                           line.x, line.grad, eta_newton, atol_q, atol_v, rtol * ATOL_VOLTAGE, rtol)
        if not converged:
            return NEWTON_FAILED, 0, eta_newton
        for j in range(N):
            Yv[j] = Zv[j] + hg * Ai[j]
            Yq[j] = Zq[j] + hg * Zv[j] + hg * hg * Ai[j]
            kq[i, j] = Yv[j]
            ka[i, j] = Ai[j]
        ladder_currents(g, V_a, U, I)
        for e in range(n):
            kQ[i, e] = I[e]
            kU[i, e] = U[e]
            YQ_el[e] = ZQ[e] + hg * I[e]
        fold = geometry_code(Yq, c[0], c[1], c[2])
        if fold != 0:
            return (FOLDED if fold > 0 else NOT_FINITE), fold, eta_newton
    return OK, 0, eta_newton


@njit(cache=True)
def rc_error_norm(st, line, c, h, hg, kq, ka, work, atol_q, atol_v, rtol):
    """The weighted RMS norm of the filtered local error estimate of ``(q, v, Q)`` (module docstring)."""
    q, v, Q, Vel, b, bhat, mass_ab, dfdq, W, piv = st.q, st.v, st.Q_el, st.V_el, st.b, st.bhat, st.mass_ab, \
        st.dfdq, st.W_rc, st.piv_rc
    kQ, we, x, grad, atol_Q, YQ = line.kQ, line.we, line.x, line.grad, line.atol_Q, line.YQ
    eq, ev, tmp, res, Yq, Yv = work[7], work[8], work[6], work[5], work[2], work[3]
    eQ = we[_EQ]
    n, r_o, r_i, H, Sig, lam_p, cap, dof = c[0], c[1], c[2], c[3], c[4], c[7], c[6], c[15]
    N, s = q.shape[0], b.shape[0]
    for j in range(N):
        sq = 0.0
        sv = 0.0
        for m in range(s):
            sq += (b[m] - bhat[m]) * kq[m, j]
            sv += (b[m] - bhat[m]) * ka[m, j]
        eq[j] = h * sq
        ev[j] = h * sv
    band_matvec_into(mass_ab, ev, tmp)
    band_matvec_into(dfdq, eq, res)
    for j in range(N):
        x[position(j)] = tmp[j] + hg * res[j]
    Cs = we[_CS]
    for e in range(n):
        sQ = 0.0
        for m in range(s):
            sQ += (b[m] - bhat[m]) * kQ[m, e]
        Cs[e] = element_capacitance_gradient(e, q, dof, r_o, r_i, H, Sig, lam_p, cap, grad)
        ge = 0.0
        for i in range(4):
            if dof[e, i] >= 0:
                ge += grad[i] * eq[dof[e, i]]
        eQ[e] = Vel[e] * ge  # V grad C^T eq (the charge a position error carries at fixed V)
        x[3 * e] = hg * (h * sQ - eQ[e])
    _lu_solve(W, piv, x)
    err = 0.0
    for j in range(N):
        e_v = x[position(j)]
        e_q = eq[j] + hg * e_v
        eq[j] = e_q
        wq = atol_q + rtol * max(abs(q[j]), abs(Yq[j]))
        wv = atol_v + rtol * max(abs(v[j]), abs(Yv[j]))
        err += (e_q / wq) ** 2 + (e_v / wv) ** 2
    for e in range(n):
        Cs[e] = element_capacitance_gradient(e, q, dof, r_o, r_i, H, Sig, lam_p, cap, grad)
        ge = 0.0
        for i in range(4):
            if dof[e, i] >= 0:
                ge += grad[i] * eq[dof[e, i]]
        e_Q = Cs[e] * x[3 * e] / hg + Vel[e] * ge
        wQ = atol_Q[e] + rtol * max(abs(Q[e]), abs(YQ[e]))
        err += (e_Q / wQ) ** 2
    return np.sqrt(err / (2 * N + n))


@njit(cache=True)
def _acceleration(c, q, v, U, F, capv, mass_W, mass_piv, a):
    """``a = M^-1 f(q, v; U, F)``."""
    rc_force(c, q, v, U, F, capv, a)
    band_lu_solve(mass_W, mass_piv, a)


# ----------------------------------------------------------------------------- the line's stage problem
# (conedea_plant.esdirk's hooks for line = RcWork: the element voltages join the accelerations)
def _line(line):
    return isinstance(line, types.BaseNamedTuple) and line.instance_class is RcWork


@overload(esdirk.start, jit_options={"cache": True})
def _start(line, st, c, V, F):
    if _line(line):
        def impl(line, st, c, V, F):
            atol_V = st.sc[lay.RTOL] * ATOL_VOLTAGE
            for e in range(st.n):
                line.atol_Q[e] = atol_V * st.cap[e]
            _acceleration(c, st.q, st.v, st.V_el, F, line.we[_CAPV], st.mass_W, st.mass_piv, st.a)
        return impl


@overload(esdirk.factor, jit_options={"cache": True})
def _factor(line, st, c, V, hg, newton_ab):
    if _line(line):
        return lambda line, st, c, V, hg, newton_ab: rc_newton_matrix(
            c, st.q, st.v, st.V_el, st.g_el, hg, st.mass_ab, st.W_rc, st.piv_rc, st.dfdq, st.jac_info, st.stats,
            line.we[_CAPV], line.grad)


@overload(esdirk.stages, jit_options={"cache": True})
def _stages(line, st, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate):
    if _line(line):
        def impl(line, st, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate):
            return rc_stage_solve(st, line, c, V, F, h, hg, kq, ka, work, eta, atol_q, atol_v, rtol, extrapolate)
        return impl


@overload(esdirk.error, jit_options={"cache": True})
def _error(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol):
    if _line(line):
        def impl(line, st, h, hg, kq, ka, work, atol_q, atol_v, rtol):
            return rc_error_norm(st, line, plant_constants(st), h, hg, kq, ka, work, atol_q, atol_v, rtol)
        return impl


@overload(esdirk.accept, jit_options={"cache": True})
def _accept(line, st, h, whole):
    if _line(line):
        def impl(line, st, h, whole):
            st.Q_el[:] = line.YQ
            st.V_el[:] = line.we[_U]
            keep_stages(st.pred_rc, h, line.kU, whole)
        return impl


@njit(cache=True)
def _least_stress_rc(q, Vel, st, out):
    """The least true stress over the elements at their own voltages into ``out`` (as
    :func:`conedea_plant.elements.least_stress`)."""
    sc, dof = st.sc, st.dof
    worst, element, direction = np.inf, 0, 0
    for e in range(st.n):
        d0, d1, d2, d3 = dof[e, 0], dof[e, 1], dof[e, 2], dof[e, 3]
        ra = q[d0] if d0 >= 0 else sc[lay.R_O]
        za = q[d1] if d1 >= 0 else 0.0
        rb = q[d2] if d2 >= 0 else sc[lay.R_I]
        zb = q[d3] if d3 >= 0 else 0.0
        l1, l2, _, _, _ = element_stretches(ra, za, rb, zb, st.H[e], st.Sig[e], sc[lay.LAMBDA_P])
        s1, s2 = true_stresses(l1, l2, Vel[e], sc[lay.C10], sc[lay.C20], sc[lay.C30], sc[lay.EPS_T0])
        if s1 < worst:
            worst, element, direction = s1, e + 1, 1
        if s2 < worst:
            worst, element, direction = s2, e + 1, 2
    out[0], out[1], out[2] = worst, element, direction


@overload(esdirk.keep, jit_options={"cache": True})
def _keep(line, st):
    if _line(line):
        def impl(line, st):
            n = st.n
            for e in range(n):
                st.saved_rc[e], st.saved_rc[n + e] = st.Q_el[e], st.V_el[e]
        return impl


@overload(esdirk.restore, jit_options={"cache": True})
def _restore(line, st):
    if _line(line):
        def impl(line, st):
            n = st.n
            for e in range(n):
                st.Q_el[e], st.V_el[e] = st.saved_rc[e], st.saved_rc[n + e]
            st.pred_rc[:] = 0.0
        return impl


@overload(esdirk.least_stress, jit_options={"cache": True})
def _least_stress(line, st, V):
    if _line(line):
        return lambda line, st, V: _least_stress_rc(st.q, st.V_el, st, st.stress)  # at the element voltages


@njit(cache=True)
def step_rc(fb, ib, dt, V_a, F):
    """:func:`conedea_plant.integrator.step` with the RC line (``V_a``: the amplifier's open-circuit
    voltage [V]): :func:`conedea_plant.esdirk.committed` with the line's stage problem, the tension
    checked at the element voltages, ``Q_el`` and ``V_el`` rolled back with the mechanics."""
    st = state_views(fb, ib)
    return committed(st, rc_work_arrays(st), dt, V_a, F)


@njit(cache=True)
def charge_outputs_rc(y, n, Q, dt):
    """The charge ``sum_k Q_k`` [C] into ``y`` and the mean current drawn from the amplifier over the
    last ``dt``, ``(Q - Q_before) / dt`` [A] (exact: the line conserves charge; 0 if ``dt`` is 0)."""
    iQ = lay.y_offset(lay.Q, n)
    total = 0.0
    for e in range(n):
        total += Q[e]
    y[lay.y_offset(lay.I, n)] = (total - y[iQ]) / dt if dt > 0.0 else 0.0
    y[iQ] = total


@njit(cache=True)
def update_outputs_rc(fb, ib, dt):
    """:func:`conedea_plant.integrator.update_outputs` with the RC line's charge."""
    st = state_views(fb, ib)
    sc = st.sc
    plant_outputs(st.q, st.v, output_acceleration(st.v, st.saved, st.a, dt), st.n, sc[lay.R_O], sc[lay.R_I],
                  st.H, st.Sig, st.Omega, st.cap, sc[lay.LAMBDA_P], st.y)
    charge_outputs_rc(st.y, st.n, st.Q_el, dt)


def start_line(integ, V0: float):
    """Switch the RC line on in the packed state of ``integ`` (a
    :class:`~conedea_plant.integrator.DeaIntegrator` whose parameters have ``R_sq`` or ``R_s`` > 0):
    the conductances, and the element voltages ``V0`` [V] with their charges ``C_k(q) V0`` (the
    static equilibrium at ``V0`` carries no current). Returns the step to use, :func:`step_rc`."""
    from .electrodes import element_capacitance_gradients, line_problem, ring_resistances

    if integ.air_loading:
        raise ParameterError("air_loading with R_sq, R_s > 0: the time domain has the air's added mass or "
                             "the electrodes' RC line, not both together (the linear analysis has both)")
    R = ring_resistances(integ.model)
    if not np.all(R > 0.0):
        raise ParameterError(line_problem(integ.model.params))
    views = integ._views
    views.sc[lay.RC] = 1.0
    views.g_el[:] = 1.0 / R
    C, _ = element_capacitance_gradients(integ.model, views.q)
    views.V_el[:] = float(V0)
    views.Q_el[:] = C * float(V0)
    return step_rc
