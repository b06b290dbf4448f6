r"""Compiled per-element kernels of the n-element cone DEA (Eqs. 1-9, 16), assembled into bands.

Nodes and elements
------------------
Edges ``j = 0..n`` from the outer frame (``r_0 = r_o``, ``z_0 = 0``, fixed) to the disc
(``r_n = r_i`` fixed, ``z_n`` free); element ``k = 1..n`` spans edges ``k-1`` (outer, "a") and ``k``
(inner, "b"). In code elements are 0-based: element ``e`` spans nodes ``e`` and ``e+1``. Reference
(flat, pre-stretched) radii ``R_j = r_o - j (r_o - r_i)/n``; per element
``H = R_a - R_b``, ``Sig = R_a + R_b``, volume ``Omega = pi (R_a^2 - R_b^2) t0 / lambda_p^2`` (Eq. 5).

Generalised coordinates are stored interleaved so that every matrix is banded with three sub- and
three super-diagonals: ``q = [r_1, z_1, r_2, z_2, ..., r_{n-1}, z_{n-1}, z_n]`` (length
``N = 2n - 1``). The paper's order ``[r_1..r_{n-1}, z_1..z_n]`` is a permutation of it
(:meth:`conedea_plant.model.ConeDEA.paper_order`). An element's local coordinates are
``(r_a, z_a, r_b, z_b)``; ``dof[e, i]`` maps them to ``q`` (``-1``: fixed).

Stretches (Eq. 1, with misprint 1 of docs/model.md corrected)
-----------------------------------------------------------
    L = sqrt((r_b - r_a)^2 + (z_b - z_a)^2)
    lambda_1 = lambda_p L / H,            grad lambda_1 = (lambda_p/H) [-e, e],  e = (dr, dz)/L
    lambda_2 = lambda_p (r_a + r_b)/Sig,  grad lambda_2 = (lambda_p/Sig) [1, 0, 1, 0]
    Hess lambda_1 = lambda_p/(H L) [[P, -P], [-P, P]],   P = I - e e^T,      Hess lambda_2 = 0

Per-element energies as functions of (lambda_1, lambda_2)
---------------------------------------------------------
Yeoh (Eq. 16), ``I = l1^2 + l2^2 + (l1 l2)^-2``, ``Psi = C10 (I-3) + C20 (I-3)^2 + C30 (I-3)^3``:
    Psi_i  = Psi' I_i,    Psi_ij = Psi'' I_i I_j + Psi' I_ij
    Psi' = C10 + 2 C20 (I-3) + 3 C30 (I-3)^2,  Psi'' = 2 C20 + 6 C30 (I-3)
    I_1 = 2 l1 - 2 l1^-3 l2^-2,  I_11 = 2 + 6 l1^-4 l2^-2,  I_12 = 4 l1^-3 l2^-3   (and 1 <-> 2)
Capacitance (Eq. 6 with misprint 2 corrected): ``S = pi (r_a + r_b) L = A l1 l2 / lambda_p^2`` with
``A = pi (R_a^2 - R_b^2)``, hence ``C_e = eps S^2 / Omega = cap_e (l1 l2)^2`` with
``cap_e = eps Omega / t0^2`` (the parallel-plate capacitance of the deformed element).

A scalar ``W(q) = sum_e w_e(l1, l2)`` has, by the chain rule,
    grad W  = sum_e  w_1 g1 + w_2 g2
    Hess W  = sum_e  w_11 g1 g1^T + w_12 (g1 g2^T + g2 g1^T) + w_22 g2 g2^T + w_1 Hess lambda_1

Viscosity (Eqs. 8-9): ``D = eta diag(Omega/l1, Omega/l2)`` per element,
    f_v = J^T D J qdot = sum_e eta Omega (ldot1/l1 g1 + ldot2/l2 g2),   ldot_i = g_i . qdot_e
    d f_v / d qdot = J^T D J
    d f_v / d q    = sum_e eta Omega [ g1 (Hess l1 qdot_e / l1 - ldot1 g1 / l1^2)^T
                                      + (ldot1/l1) Hess l1 - (ldot2 / l2^2) g2 g2^T ]

Kinetic energy (Eqs. 3-4, misprint 4 corrected): linear interpolation of the edge velocities over
``R`` with weight ``2 pi R``, mass per reference area ``mu = rho_e t0 / lambda_p^2``; the element's
consistent mass matrix on (a, b), the same for the r and z components, is
    mu pi H / 6 * [[3 R_a + R_b, R_a + R_b], [R_a + R_b, R_a + 3 R_b]]
and ``M_e`` is added on ``z_n``.

Band storage: a matrix ``A`` (N x N, at most 3 diagonals either side) is held as ``ab`` (7 x N) with
``ab[3 + i - j, j] = A[i, j]`` (LAPACK general band storage as read by ``scipy.linalg.solve_banded``
with ``(l, u) = (3, 3)``; its rows 0..3 are the upper symmetric band storage of ``cholesky_banded``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .elements import band_matvec_into, element_stretches, yeoh_energy, yeoh_gradient, yeoh_hessian

BANDWIDTH = 3
BAND_ROWS = 2 * BANDWIDTH + 1


def dof_map(n: int) -> np.ndarray:
    """``dof[e, i]``: index in q of the local coordinate i = (r_a, z_a, r_b, z_b) of element e."""

    def node_dof(j: int, c: int) -> int:
        if 1 <= j <= n - 1:
            return 2 * (j - 1) + c
        if j == n and c == 1:
            return 2 * n - 2
        return -1

    return np.array(
        [[node_dof(e, 0), node_dof(e, 1), node_dof(e + 1, 0), node_dof(e + 1, 1)] for e in range(n)],
        dtype=np.int64,
    )


@njit(inline="always")
def node_rz(q, j, n, r_o, r_i):
    """``(r_j, z_j)`` of edge ``j`` (0..n) from q, the fixed ones filled in (``r_0 = r_o``, ``z_0 = 0``,
    ``r_n = r_i``)."""
    if j == 0:
        return r_o, 0.0
    if j == n:
        return r_i, q[2 * n - 2]
    return q[2 * (j - 1)], q[2 * (j - 1) + 1]


@njit(inline="always")
def nodes_into(q, n, r_o, r_i, r, z):
    """Edge coordinates ``r[0..n]``, ``z[0..n]`` from q into ``r``, ``z`` (:func:`node_rz`)."""
    for j in range(n + 1):
        r[j], z[j] = node_rz(q, j, n, r_o, r_i)


@njit(cache=True)
def nodes_from_q(q, n, r_o, r_i):
    """Edge coordinates r[0..n], z[0..n] from q, the fixed ones filled in (new arrays)."""
    r = np.empty(n + 1)
    z = np.empty(n + 1)
    nodes_into(q, n, r_o, r_i, r, z)
    return r, z


@njit(cache=True)
def element_kinematics(r, z, H, Sig, lam_p):
    """Stretches (Eq. 1, :func:`conedea_plant.elements.element_stretches`), their local gradients
    and the Hessian of lambda_1 for every element."""
    n = H.shape[0]
    lam1 = np.empty(n)
    lam2 = np.empty(n)
    g1 = np.zeros((n, 4))
    g2 = np.zeros((n, 4))
    h1 = np.zeros((n, 4, 4))
    for e in range(n):
        lam1[e], lam2[e], length, er, ez = element_stretches(r[e], z[e], r[e + 1], z[e + 1], H[e],
                                                             Sig[e], lam_p)
        c1 = lam_p / H[e]
        c2 = lam_p / Sig[e]
        g1[e, 0] = -c1 * er
        g1[e, 1] = -c1 * ez
        g1[e, 2] = c1 * er
        g1[e, 3] = c1 * ez
        g2[e, 0] = c2
        g2[e, 2] = c2
        s = c1 / length
        p00 = s * (1.0 - er * er)
        p01 = -s * er * ez
        p11 = s * (1.0 - ez * ez)
        for a in range(2):
            for b in range(2):
                sign = 1.0 if a == b else -1.0
                h1[e, 2 * a, 2 * b] = sign * p00
                h1[e, 2 * a, 2 * b + 1] = sign * p01
                h1[e, 2 * a + 1, 2 * b] = sign * p01
                h1[e, 2 * a + 1, 2 * b + 1] = sign * p11
    return lam1, lam2, g1, g2, h1


@njit(cache=True)
def yeoh_terms(lam1, lam2, C10, C20, C30):
    """Yeoh strain energy Psi (Eq. 16) per element with its first and second stretch derivatives
    (:mod:`conedea_plant.elements`)."""
    n = lam1.shape[0]
    psi = np.empty(n)
    d1 = np.empty((n, 2))
    d2 = np.empty((n, 2, 2))
    for e in range(n):
        l1 = lam1[e]
        l2 = lam2[e]
        psi[e] = yeoh_energy(l1, l2, C10, C20, C30)
        d1[e, 0], d1[e, 1] = yeoh_gradient(l1, l2, C10, C20, C30)
        d2[e, 0, 0], d2[e, 0, 1], d2[e, 1, 1] = yeoh_hessian(l1, l2, C10, C20, C30)
        d2[e, 1, 0] = d2[e, 0, 1]
    return psi, d1, d2


@njit(cache=True)
def _add_vec(out, dofs, vec):
    for i in range(4):
        if dofs[i] >= 0:
            out[dofs[i]] += vec[i]


@njit(cache=True)
def _add_band(ab, dofs, mat):
    for i in range(4):
        gi = dofs[i]
        if gi < 0:
            continue
        for j in range(4):
            gj = dofs[j]
            if gj >= 0:
                ab[3 + gi - gj, gj] += mat[i, j]


@njit(cache=True)
def assemble_energy(q, a_elastic, a_cap, want_hessian, n, r_o, r_i, H, Sig, Omega, cap, lam_p,
                    C10, C20, C30, k_e, l_e, dof):
    """Value, gradient and band Hessian of ``a_elastic * U_m(q) + a_cap * C(q)`` (Eqs. 5, 6, 16).

    ``U_m`` includes the biasing spring ``k_e (l_e - z_n)^2 / 2``. With ``a_elastic = 1`` and
    ``a_cap = -V^2/2`` this is the potential ``U_m - V^2 C / 2`` whose gradient is the static
    residual; with (0, 1) it is the capacitance alone.
    """
    N = q.shape[0]
    r, z = nodes_from_q(q, n, r_o, r_i)
    lam1, lam2, g1, g2, h1 = element_kinematics(r, z, H, Sig, lam_p)
    psi, dpsi, ddpsi = yeoh_terms(lam1, lam2, C10, C20, C30)
    value = 0.0
    grad = np.zeros(N)
    ab = np.zeros((7, N))
    loc = np.empty(4)
    mat = np.empty((4, 4))
    for e in range(n):
        l1 = lam1[e]
        l2 = lam2[e]
        c = cap[e]
        value += a_elastic * Omega[e] * psi[e] + a_cap * c * (l1 * l2) ** 2
        w1 = a_elastic * Omega[e] * dpsi[e, 0] + a_cap * 2.0 * c * l1 * l2 * l2
        w2 = a_elastic * Omega[e] * dpsi[e, 1] + a_cap * 2.0 * c * l1 * l1 * l2
        for i in range(4):
            loc[i] = w1 * g1[e, i] + w2 * g2[e, i]
        _add_vec(grad, dof[e], loc)
        if want_hessian:
            w11 = a_elastic * Omega[e] * ddpsi[e, 0, 0] + a_cap * 2.0 * c * l2 * l2
            w22 = a_elastic * Omega[e] * ddpsi[e, 1, 1] + a_cap * 2.0 * c * l1 * l1
            w12 = a_elastic * Omega[e] * ddpsi[e, 0, 1] + a_cap * 4.0 * c * l1 * l2
            for i in range(4):
                for j in range(4):
                    mat[i, j] = (w11 * g1[e, i] * g1[e, j] + w22 * g2[e, i] * g2[e, j]
                                 + w12 * (g1[e, i] * g2[e, j] + g2[e, i] * g1[e, j])
                                 + w1 * h1[e, i, j])
            _add_band(ab, dof[e], mat)
    # biasing spring on z_n (Eq. 5)
    stretch = l_e - q[N - 1]
    value += a_elastic * 0.5 * k_e * stretch * stretch
    grad[N - 1] -= a_elastic * k_e * stretch
    ab[3, N - 1] += a_elastic * k_e
    return value, grad, ab


@njit(cache=True)
def assemble_viscous(q, qdot, eta, n, r_o, r_i, H, Sig, Omega, lam_p, dof):
    """Viscous force ``J^T D J qdot``, its matrix ``J^T D J`` and its q-Jacobian (Eqs. 8-9), banded."""
    N = q.shape[0]
    r, z = nodes_from_q(q, n, r_o, r_i)
    lam1, lam2, g1, g2, h1 = element_kinematics(r, z, H, Sig, lam_p)
    force = np.zeros(N)
    b_ab = np.zeros((7, N))
    dq_ab = np.zeros((7, N))
    vloc = np.zeros(4)
    loc = np.empty(4)
    mat = np.empty((4, 4))
    hv = np.empty(4)
    for e in range(n):
        for i in range(4):
            vloc[i] = qdot[dof[e, i]] if dof[e, i] >= 0 else 0.0
        l1 = lam1[e]
        l2 = lam2[e]
        ld1 = 0.0
        ld2 = 0.0
        for i in range(4):
            ld1 += g1[e, i] * vloc[i]
            ld2 += g2[e, i] * vloc[i]
        c = eta * Omega[e]
        for i in range(4):
            loc[i] = c * (ld1 / l1 * g1[e, i] + ld2 / l2 * g2[e, i])
        _add_vec(force, dof[e], loc)
        for i in range(4):
            for j in range(4):
                mat[i, j] = c * (g1[e, i] * g1[e, j] / l1 + g2[e, i] * g2[e, j] / l2)
        _add_band(b_ab, dof[e], mat)
        for i in range(4):
            s = 0.0
            for j in range(4):
                s += h1[e, i, j] * vloc[j]
            hv[i] = s
        for i in range(4):
            for j in range(4):
                mat[i, j] = c * (g1[e, i] * (hv[j] / l1 - ld1 * g1[e, j] / (l1 * l1))
                                 + ld1 / l1 * h1[e, i, j]
                                 - ld2 / (l2 * l2) * g2[e, i] * g2[e, j])
        _add_band(dq_ab, dof[e], mat)
    return force, b_ab, dq_ab


@njit(cache=True)
def assemble_mass(R, mu, M_e, dof, N, disc):
    """Constant consistent mass matrix (Eqs. 3-4, misprint 4 corrected), banded.

    ``dof`` maps element-local coordinates to rows (``N`` of them); ``M_e`` is added on row ``disc``.
    """
    n = R.shape[0] - 1
    ab = np.zeros((7, N))
    mat = np.zeros((4, 4))
    for e in range(n):
        ra = R[e]
        rb = R[e + 1]
        s = mu * np.pi * (ra - rb) / 6.0
        m_aa = s * (3.0 * ra + rb)
        m_ab = s * (ra + rb)
        m_bb = s * (ra + 3.0 * rb)
        for c in range(2):  # the same for the r and the z component
            mat[c, c] = m_aa
            mat[c, 2 + c] = m_ab
            mat[2 + c, c] = m_ab
            mat[2 + c, 2 + c] = m_bb
        _add_band(ab, dof[e], mat)
    ab[3, disc] += M_e
    return ab


@njit(cache=True)
def band_matvec(ab, x):
    """``A @ x`` for a matrix in (3, 3) band storage (:func:`conedea_plant.elements.band_matvec_into`)."""
    y = np.empty(x.shape[0])
    band_matvec_into(ab, x, y)
    return y
