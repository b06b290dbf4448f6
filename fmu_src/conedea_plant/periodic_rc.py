r"""Harmonic balance with the electrodes' RC line (issue 15 item 2; :mod:`conedea_plant.periodic`).

With ``R_sq > 0`` the element voltages ``U_k(t)`` are unknowns beside the coordinates (the DAE of
:mod:`conedea_plant.rc_line`): both as Fourier series on the basis ``E`` of
:mod:`conedea_plant.periodic`, ``q(t) = E(t) C`` (K x N), ``U(t) = E(t) C_U`` (K x n), collocated at
the ``m`` times ``t_j`` and projected by ``P``:

    R_m = D^2 C M - P F,                F_j = f(q_j, q'_j; U_j, F_disc)         (Eq. 10 per element)
    R_e = D P Q + C_U L_g - g_1 P[V_a] e_1^T,   Q_jk = C_k(q_j) U_jk              (charge balance)

(``L_g`` symmetric; ``P E = I`` turns the ladder's currents ``g_1 V_a e_1 - L_g U`` into ``C_U L_g``).
The charge ``C_k(q(t)) U_k(t)`` mixes the harmonics (the capacitance moves with the membrane), so the
voltages' harmonics are solved with the motion's, not eliminated per harmonic. Newton's matrix
(banded: each element's voltages beside its outer edge's coordinates, block bandwidth 4, O(n H^3)
per step as in :mod:`conedea_plant.periodic_newton`; or dense, the O(n^3 H^3) reference):

    dR_m/dC   = M (x) D^2 - sum_j P_:j (A_j E_j: + B_j E1_j:)       (A, B: df/dq at fixed U, df/dv)
    dR_m/dC_U = - sum_j P_:j G_j E_j:,            G_j[i, k] = U_jk grad C_k(q_j)_i
    dR_e/dC   = sum_j (D P)_:j G_j^T E_j:
    dR_e/dC_U = sum_j (D P)_:j diag C(q_j) E_j: + L_g (x) I

The electrical rows are scaled by ``F_ref / (w C_0 V_ref)`` (a relative voltage error weighs as a
relative force error in the Newton tolerance and line search). The path from the static state is the
homotopy of :func:`conedea_plant.periodic.periodic_steady_state` on the amplifier's voltage.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack as lapack
from numba import njit

from .dynamics import force as element_force, geometry_code
from .electrodes import ring_resistances
from .elements import element_stretches, true_stresses
from .model import ConeDEA
from .options import OptionError
from .periodic_newton import _BLAS, LINEAR_SOLVERS, force_jacobians
from .rc_line import element_capacitance_gradient, position


@njit(cache=True)
def _collocate_rc(Q, Qd, U, F, want_jac, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e,
                  eta, B_zn, dof, out, A, B, Cs, G):
    """Forces at every row of ``Q, Qd`` with the element voltages ``U`` (m, n), the capacitances
    ``Cs`` (m, n) and their local gradients ``G`` (m, n, 4) (with ``want_jac`` also ``df/dq``,
    ``df/dv`` in band storage); returns the first row outside the domain, or -1."""
    m = Q.shape[0]
    capv = np.empty(n)
    for j in range(m):
        if geometry_code(Q[j], n, r_o, r_i) != 0:
            return j
        for e in range(n):
            capv[e] = cap[e] * U[j, e] * U[j, e]
            Cs[j, e] = element_capacitance_gradient(e, Q[j], dof, r_o, r_i, H, Sig, lam_p, cap, G[j, e])
        element_force(Q[j], Qd[j], 1.0, F, n, r_o, r_i, H, Sig, Omega, capv, lam_p, C10, C20, C30, k_e, l_e,
                      eta, B_zn, dof, out[j])
        if want_jac:
            force_jacobians(Q[j], Qd[j], -0.5, n, r_o, r_i, H, Sig, Omega, capv, lam_p, C10, C20, C30, k_e, l_e,
                            eta, B_zn, dof, A[j], B[j])
    return -1


@njit(cache=True)
def _scatter(rows, cols, blocks, K, kl, out):
    """Add the K x K ``blocks`` at the block positions ``(rows, cols)`` into the LAPACK band storage
    ``out`` of ``dgbsv`` (``out[2 kl + row - col, col]``)."""
    for b in range(rows.shape[0]):
        r0, c0 = rows[b] * K, cols[b] * K
        for i in range(K):
            for j in range(K):
                out[2 * kl + r0 + i - c0 - j, c0 + j] += blocks[b, i, j]


def _dense(ab: np.ndarray) -> np.ndarray:
    """(m, 7, N) band storage -> (m, N, N) dense."""
    m, _, N = ab.shape
    out = np.zeros((m, N, N))
    for d in range(-3, 4):
        i = np.arange(max(0, -d), min(N, N - d))
        out[:, i, i + d] = ab[:, 3 - d, i + d]
    return out


class LineCollocation:
    """Residual and Newton steps of the balance with the RC line on ``X = [C | C_U]`` (K x (N + n));
    ``volts``: the amplifier's open-circuit voltage at the collocation times."""

    def __init__(self, model: ConeDEA, E0, E1, P, D, force: float, omega: float, V_ref: float,
                 F_ref: float, C0: float, linear_solver: str = "banded"):
        if linear_solver not in LINEAR_SOLVERS:
            raise OptionError(f"unknown linear solver '{linear_solver}' (choose {', '.join(LINEAR_SOLVERS)})")
        self.linear_solver = linear_solver
        p = model.params
        self.model, self.E0, self.E1, self.P, self.D, self.force = model, E0, E1, P, D, float(force)
        self.D2, self.DP = D @ D, D @ P
        self.g = 1.0 / ring_resistances(model)
        n = model.n
        L = np.zeros((n, n))
        for k in range(n):
            L[k, k] += self.g[k]
            if k > 0:
                L[k, k - 1] -= self.g[k]
                L[k - 1, k] -= self.g[k]
                L[k - 1, k - 1] += self.g[k]
        self.L = L
        self.scale_e = F_ref / (omega * C0 * max(V_ref, 1.0))
        self._M, self._Mab = model.mass.toarray(), model.mass.ab
        m, K = E0.shape
        DP = self.DP
        # G[t, a, b] = P[a, t] E[t, b] (G01 also with E1 for t >= m), (D P)[a, t] E[t, b]: the blocks' bases
        self._G0 = np.einsum("at,tb->tab", P, E0).reshape(m, K * K)
        self._G01 = np.concatenate([self._G0, np.einsum("at,tb->tab", P, E1).reshape(m, K * K)])
        self._G2 = np.einsum("at,tb->tab", DP, E0).reshape(m, K * K)
        self._consts = (n, p.r_o, p.r_i, model.H, model.Sig, model.Omega, model.cap, p.lambda_p, p.C10,
                        p.C20, p.C30, p.k_e, p.l_e, p.eta, p.B_zn, model.dof)

    def _split(self, X):
        N = self.model.N
        return X[:, :N], X[:, N:]

    def _evaluate(self, X, want_jac):
        C, CU = self._split(X)
        m, N, n = self.E0.shape[0], self.model.N, self.model.n
        Q, Qd, U = self.E0 @ C, self.E1 @ C, self.E0 @ CU
        out, Cs, G = np.empty((m, N)), np.empty((m, n)), np.empty((m, n, 4))
        A = np.empty((m, 7, N)) if want_jac else np.empty((0, 7, N))
        B = np.empty_like(A)
        bad = _collocate_rc(np.ascontiguousarray(Q), np.ascontiguousarray(Qd), np.ascontiguousarray(U),
                            self.force, want_jac, *self._consts, out, A, B, Cs, G)
        return (None if bad >= 0 else (out, Cs, G, U, A, B))

    def residual(self, X, volts):
        ev = self._evaluate(X, False)
        if ev is None:
            return None
        F, Cs, _, U, _, _ = ev
        C, CU = self._split(X)
        Rm = self.D2 @ C @ self._M - self.P @ F
        Re = self.DP @ (Cs * U) + CU @ self.L
        Re[:, 0] -= self.g[0] * (self.P @ volts)
        return np.concatenate([Rm, self.scale_e * Re], axis=1)

    def _couplings(self, Cs, G, U):
        """``G_j`` (m, N, n) [N/V] = U_jk grad C_k(q_j) on the coordinates."""
        m, N, n = U.shape[0], self.model.N, self.model.n
        Gd = np.zeros((m, N, n))
        dof = self.model.dof
        for e in range(n):
            for i in range(4):
                if dof[e, i] >= 0:
                    Gd[:, dof[e, i], e] += U[:, e] * G[:, e, i]
        return Gd

    def newton_step(self, X, volts, R):
        ev = self._evaluate(X, True)
        if ev is None:
            return None
        _, Cs, G, U, A, B = ev
        if self.linear_solver == "banded":
            with _BLAS.limit(limits=1, user_api="blas"):
                return self._banded_solve(Cs, G, U, A, B, R)
        K, N, n = X.shape[0], self.model.N, self.model.n
        P, E0, E1, DP, s = self.P, self.E0, self.E1, self.DP, self.scale_e
        Gd = self._couplings(Cs, G, U)
        J = np.zeros((K, N + n, K, N + n))
        J[:, :N, :, :N] = np.einsum("ij,ab->aibj", self._M, self.D2)
        J[:, :N, :, :N] -= np.einsum("am,mij,mb->aibj", P, _dense(A), E0, optimize=True)
        J[:, :N, :, :N] -= np.einsum("am,mij,mb->aibj", P, _dense(B), E1, optimize=True)
        J[:, :N, :, N:] = -np.einsum("am,mik,mb->aibk", P, Gd, E0, optimize=True)
        J[:, N:, :, :N] = s * np.einsum("am,mjk,mb->akbj", DP, Gd, E0, optimize=True)
        J[:, N:, :, N:] = s * np.einsum("am,mk,kl,mb->akbl", DP, Cs, np.eye(n), E0, optimize=True)
        J[:, N:, :, N:] += s * np.einsum("ab,kl->akbl", np.eye(K), self.L)
        size = K * (N + n)
        try:
            return np.linalg.solve(J.reshape(size, size), R.ravel()).reshape(K, N + n)
        except np.linalg.LinAlgError:
            return None

    def _banded_solve(self, Cs, G, U, A, B, R):
        """The Newton step by a banded LU: unknowns node-major in the order of
        :meth:`~conedea_plant.electrodes.ElectrodeLine.order` (``x[p K + a]``, ``p`` the position of a
        coordinate or of an element's voltage, bandwidth 4), so ``kl = ku = 5 K - 1``; the K x K blocks
        are sums over the collocation times of the coefficients times ``P_:t E_t:``, ``P_:t E1_t:``
        and ``(D P)_:t E_t:`` (one matrix product per kind)."""
        K, N, n, m = R.shape[0], self.model.N, self.model.n, self.E0.shape[0]
        s, dof = self.scale_e, self.model.dof
        pos = np.concatenate([[position(j) for j in range(N)], 3 * np.arange(n)]).astype(np.int64)
        X = (np.concatenate([A, B]).reshape(2 * m, 7 * N).T @ self._G01).reshape(7, N, K, K)
        c = (U[:, :, None] * G).reshape(m, 4 * n)  # U_k grad C_k on element k's local coordinates
        Y = (c.T @ self._G0).reshape(n, 4, K, K)
        Z = (c.T @ self._G2).reshape(n, 4, K, K)
        Wc = (Cs.T @ self._G2).reshape(n, K, K)
        rows, cols, blocks = [], [], []
        for r in range(7):  # the mechanics: M D^2 - sum (A G0 + B G1), where structurally non-zero
            for j in range(max(0, 3 - r), min(N, N + 3 - r)):
                i = j + r - 3
                if abs(pos[i] - pos[j]) <= 4:
                    rows.append(pos[i]), cols.append(pos[j]), blocks.append(self._Mab[r, j] * self.D2 - X[r, j])
        eye = np.eye(K)
        for k in range(n):
            pv = 3 * k
            for l_ in range(4):
                if dof[k, l_] >= 0:
                    pd = pos[dof[k, l_]]
                    rows.extend((pd, pv)), cols.extend((pv, pd)), blocks.extend((-Y[k, l_], s * Z[k, l_]))
            rows.append(pv), cols.append(pv), blocks.append(s * (Wc[k] + self.L[k, k] * eye))
            if k + 1 < n:
                rows.extend((pv, pv + 3)), cols.extend((pv + 3, pv)), blocks.extend([s * self.L[k, k + 1] * eye] * 2)
        kl = 5 * K - 1
        size = K * (N + n)
        ab = np.zeros((3 * kl + 1, size), order="F")
        _scatter(np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64), np.array(blocks), K, kl, ab)
        rhs = np.empty(size)
        for j in range(N + n):
            rhs[pos[j] * K:(pos[j] + 1) * K] = R[:, j]
        _, _, x, info = lapack.dgbsv(kl, kl, ab, rhs, overwrite_ab=1, overwrite_b=1)
        if info != 0:
            return None
        out = np.empty_like(R)
        for j in range(N + n):
            out[:, j] = x[pos[j] * K:(pos[j] + 1) * K]
        return out

    def least_stress(self, Q, U):
        """(stress, element, direction, row) of the least true stress over the states ``Q`` at the
        element voltages ``U`` (rows)."""
        model, p = self.model, self.model.params
        worst = (np.inf, 0, 0, 0)
        for j in range(Q.shape[0]):
            r, z = model.nodes(Q[j])
            for e in range(model.n):
                l1, l2, _, _, _ = element_stretches(r[e], z[e], r[e + 1], z[e + 1], model.H[e], model.Sig[e],
                                                    p.lambda_p)
                for d, sigma in enumerate(true_stresses(l1, l2, U[j, e], p.C10, p.C20, p.C30,
                                                        p.epsilon / p.t0**2), start=1):
                    if sigma < worst[0]:
                        worst = (float(sigma), e + 1, d, j)
        return worst
