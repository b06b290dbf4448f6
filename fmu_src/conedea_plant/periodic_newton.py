r"""The harmonic balance's residual and Newton matrix at O(n) cost: collocated forces, block bands.

With the Fourier basis ``E`` (m x K, ``K = 2H+1``), its derivatives ``E1 = E D``, ``E2 = E D^2`` and
the projection ``P = (E^T E)^-1 E^T`` (:mod:`conedea_plant.periodic`), the residual of Eq. 10 on
the coefficients ``C`` (K x N) is

    R = D^2 C M^T - P F,        F_j = f(E_j C, E1_j C, V_j, F_disc)   (row j: collocation time t_j)

(``P E2 = D^2`` since ``P E = I``), and Newton's matrix couples coordinate ``i`` to ``j`` only where
``M``, ``df/dq`` and ``df/dv`` do, i.e. ``|i - j| <= 3`` (the interleaved coordinates,
:mod:`conedea_plant.kernels`):

    J_(i a),(j b) = M_ij D2_ab - sum_t P_at (A_t,ij E_tb + B_t,ij E1_tb),   A_t = df/dq, B_t = df/dv at t

Ordering the unknowns node-major (``x[i K + a] = C[a, i]``: the harmonics of one coordinate side by
side) makes ``J`` a band matrix with ``kl = ku = 4K - 1`` (three K x K blocks either side of the
diagonal block, plus the block's own width): stored in LAPACK band form ((3 kl + 1) x K N, memory
O(n H^2)) and solved by banded LU with partial pivoting (``dgbsv``), O(n H^3) per Newton step.

The blocks are ``M_ab[r, j] D2 - sum_t (A_t ab[r, j] G0_t + B_t ab[r, j] G1_t)`` with
``G0_t = P[:, t] E[t, :]`` and ``G1_t = P[:, t] E1[t, :]``, one matrix product (7N x 2m) @ (2m x K^2)
for all blocks (``ab[3 + i - j, j]``: the model's band storage).

The forces and their Jacobians at all collocation times come from one compiled loop over the
plant's per-element kernels (:func:`conedea_plant.dynamics.force`, the energy and viscous
assemblies of :mod:`conedea_plant.kernels`): the same equations as ``ConeDEA.generalized_force``
and ``ConeDEA.force_jacobians`` (tested equal). The dense Newton matrix (harmonic-major, assembled
from ``ConeDEA.force_jacobians`` time by time, O(n^2 H^2) memory) is kept as the reference.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack as lapack
from numba import njit
from threadpoolctl import ThreadpoolController

from .dynamics import force as element_force, geometry_code, least_stress
from .kernels import BANDWIDTH, assemble_energy, assemble_viscous
from .model import ConeDEA
from .options import OptionError

LINEAR_SOLVERS = ("banded", "dense")
#: BLAS threads for the block products and the banded LU: one (a threaded OpenBLAS spins on these
#: small bands; 6x slower on a loaded 2-core machine)
_BLAS = ThreadpoolController()


@njit(cache=True)
def _collocate(Q, Qd, volts, F, want_jac, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e,
               l_e, eta, B_zn, dof, out, A, B):
    """Forces (and ``df/dq``, ``df/dv`` in band storage) at every row of ``Q``, ``Qd``; returns the
    first row outside the model's domain, or -1."""
    m = Q.shape[0]
    for j in range(m):
        if geometry_code(Q[j], n, r_o, r_i) != 0:
            return j
        element_force(Q[j], Qd[j], volts[j], F, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30,
                      k_e, l_e, eta, B_zn, dof, out[j])
        if want_jac:
            V = volts[j]
            force_jacobians(Q[j], Qd[j], -0.5 * V * V, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30,
                            k_e, l_e, eta, B_zn, dof, A[j], B[j])
    return -1


@njit(cache=True)
def force_jacobians(q, qd, electric, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta,
                    B_zn, dof, A, B):
    """``A = df/dq``, ``B = df/dv`` in band storage at one time, ``electric`` the factor of the
    capacitances ``cap`` in the energy (``-V^2/2``; the RC line's ``-1/2`` with ``cap`` times its
    element voltages squared)."""
    N = A.shape[1]
    _, _, hess = assemble_energy(q, 1.0, electric, True, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20,
                                 C30, k_e, l_e, dof)
    _, b_ab, dq_ab = assemble_viscous(q, qd, eta, n, r_o, r_i, H, Sig, Omega, lam_p, dof)
    for r in range(7):
        for c in range(N):
            A[r, c] = -(hess[r, c] + dq_ab[r, c])
            B[r, c] = -b_ab[r, c]
    B[3, N - 1] -= B_zn


@njit(cache=True)
def _scatter_blocks(M_ab, D2, X, K, N, kl, out):
    """Blocks ``M_ab[r, j] D2 - X[r, j]`` (K x K, coupling coordinate ``i = j + r - 3`` to ``j``)
    into the LAPACK band storage ``out`` of ``dgbsv`` (``out[2 kl + row - col, col]``), node-major
    unknowns."""
    for r in range(7):
        d = r - BANDWIDTH  # i - j
        for j in range(N):
            i = j + d
            if i < 0 or i >= N:
                continue
            for a in range(K):
                for b in range(K):
                    out[2 * kl + d * K + a - b, j * K + b] = M_ab[r, j] * D2[a, b] - X[r, j, a, b]


@njit(cache=True)
def _least_stress_over(Q, volts, H, Sig, c, worst):
    """The least membrane stress over the states ``Q`` into ``worst = [stress, element, direction,
    row]`` (see :func:`conedea_plant.dynamics.least_stress`)."""
    out = np.empty(3)
    worst[0] = np.inf
    for j in range(Q.shape[0]):
        least_stress(Q[j], volts[j], H, Sig, c, out)
        if out[0] < worst[0]:
            worst[0], worst[1], worst[2], worst[3] = out[0], out[1], out[2], j


class Collocation:
    """Residual and Newton steps of the harmonic balance of ``model`` on the basis matrices
    ``E0, E1`` (m x K), the projection ``P`` (K x m) and ``D^2`` (K x K); ``force`` [N] on the disc."""

    def __init__(self, model: ConeDEA, E0: np.ndarray, E1: np.ndarray, P: np.ndarray, D2: np.ndarray,
                 force: float = 0.0, linear_solver: str = "banded", air: np.ndarray | None = None):
        if linear_solver not in LINEAR_SOLVERS:
            raise OptionError(f"unknown linear solver '{linear_solver}' (choose {', '.join(LINEAR_SOLVERS)})")
        if air is not None and linear_solver != "dense":
            raise OptionError("the air load couples every coordinate: it needs linear_solver='dense'")
        #: the air load per harmonic h = 1..H: S_h = j h w A^T Z(h w) A (H, N, N) (conedea_plant.air_loading)
        self.air = air
        self.model, self.E0, self.E1, self.P, self.D2 = model, E0, E1, P, D2
        self.force = float(force)
        self.linear_solver = linear_solver
        p = model.params
        self._consts = (model.n, p.r_o, p.r_i, model.H, model.Sig, model.Omega, model.cap, p.lambda_p,
                        p.C10, p.C20, p.C30, p.k_e, p.l_e, p.eta, p.B_zn, model.dof)
        self._tension = np.array([model.n, p.r_o, p.r_i, p.lambda_p, p.C10, p.C20, p.C30, p.epsilon / p.t0**2])
        m, K = E0.shape
        # G[t, a, b] = P[a, t] E[t, b] (t < m) and P[a, t] E1[t, b] (t >= m): one product gives all blocks
        self._G = np.concatenate([np.einsum("at,tb->tab", P, E0), np.einsum("at,tb->tab", P, E1)]).reshape(2 * m, K * K)
        self._M = model.mass.ab
        self._MT = None if linear_solver == "banded" else model.mass.toarray().T

    @property
    def size(self) -> int:
        return self.E0.shape[1] * self.model.N

    def _forces(self, C: np.ndarray, volts: np.ndarray, want_jac: bool):
        m, N = self.E0.shape[0], self.model.N
        Q, Qd = self.E0 @ C, self.E1 @ C
        out = np.empty((m, N))
        A = np.empty((m, 7, N)) if want_jac else np.empty((0, 7, N))
        B = np.empty_like(A)
        bad = _collocate(np.ascontiguousarray(Q), np.ascontiguousarray(Qd), np.ascontiguousarray(volts),
                         self.force, want_jac, *self._consts, out, A, B)
        return (None if bad >= 0 else out), A, B

    def residual(self, C: np.ndarray, volts: np.ndarray) -> np.ndarray | None:
        """``R(C)`` (K x N) [N], or None if a collocated state leaves the model's domain."""
        if self.linear_solver == "dense":
            return self._dense_residual(C, volts)
        F, _, _ = self._forces(C, volts, False)
        if F is None:
            return None
        MC = np.empty_like(C)
        for a in range(C.shape[0]):  # M C^T, row by row of C (M is symmetric)
            MC[a] = self.model.mass @ C[a]
        return self.D2 @ MC - self.P @ F

    def newton_step(self, C: np.ndarray, volts: np.ndarray, R: np.ndarray) -> np.ndarray | None:
        """``J(C)^-1 R`` (K x N), or None if a collocated state leaves the domain or J is singular."""
        if self.linear_solver == "dense":
            return self._dense_step(C, volts, R)
        _, A, B = self._forces(C, volts, True)
        if A.shape[0] == 0:
            return None
        with _BLAS.limit(limits=1, user_api="blas"):
            return self._banded_solve(A, B, R)

    def _banded_solve(self, A: np.ndarray, B: np.ndarray, R: np.ndarray) -> np.ndarray | None:
        K, N = R.shape
        m = self.E0.shape[0]
        X = np.concatenate([A, B]).reshape(2 * m, 7 * N).T @ self._G  # sum_t of the force terms
        kl = 4 * K - 1
        ab = np.zeros((3 * kl + 1, K * N), order="F")
        _scatter_blocks(self._M, self.D2, X.reshape(7, N, K, K), K, N, kl, ab)
        del X
        _, _, x, info = lapack.dgbsv(kl, kl, ab, np.ascontiguousarray(R.T).ravel(), overwrite_ab=1, overwrite_b=1)
        if info != 0:
            return None
        return x.reshape(N, K).T

    def least_stress(self, Q: np.ndarray, volts: np.ndarray) -> tuple[float, int, int, int]:
        """(stress [Pa], element 1..n, direction 1 meridian / 2 circumferential, row of Q) of the least
        membrane stress over the states ``Q`` at the voltages ``volts``."""
        worst = np.empty(4)
        _least_stress_over(np.ascontiguousarray(Q), np.ascontiguousarray(volts, dtype=float), self.model.H,
                           self.model.Sig, self._tension, worst)
        return float(worst[0]), int(worst[1]), int(worst[2]), int(worst[3])

    # ------------------------------------------------------------------ the dense reference
    def _dense_residual(self, C, volts):
        model = self.model
        Q, Qd = self.E0 @ C, self.E1 @ C
        F = np.empty_like(Q)
        for j in range(Q.shape[0]):
            if model.geometry_problem(Q[j]) is not None:
                return None
            F[j] = model.generalized_force(Q[j], Qd[j], volts[j], self.force)
        R = self.D2 @ C @ self._MT - self.P @ F
        if self.air is not None:
            R += self._air_term(C)
        return R

    def _air_term(self, C: np.ndarray) -> np.ndarray:
        """The air's reaction on the series: harmonic ``h`` of ``q`` is ``Re((a_h - j b_h) e^{jhwt})``,
        the air force ``-Re(S_h (a_h - j b_h) e^{jhwt})``; on the residual (``M q'' - f``) rows
        ``a_h: Sr a + Si b`` and ``b_h: Sr b - Si a`` (``S_h = Sr + j Si``, symmetric)."""
        out = np.zeros_like(C)
        for h, S in enumerate(self.air, start=1):
            a, b = C[2 * h - 1], C[2 * h]
            out[2 * h - 1] = S.real @ a + S.imag @ b
            out[2 * h] = S.real @ b - S.imag @ a
        return out

    def _air_jacobian(self, J: np.ndarray) -> None:
        """Add the (linear) air term to the dense Newton matrix ``J`` (K, N, K, N) in place."""
        for h, S in enumerate(self.air, start=1):
            ia, ib = 2 * h - 1, 2 * h
            J[ia, :, ia, :] += S.real
            J[ia, :, ib, :] += S.imag
            J[ib, :, ia, :] -= S.imag
            J[ib, :, ib, :] += S.real

    def _dense_step(self, C, volts, R):
        model, N, K, m = self.model, self.model.N, C.shape[0], self.E0.shape[0]
        Q, Qd = self.E0 @ C, self.E1 @ C
        A = np.empty((m, N, N))
        B = np.empty((m, N, N))
        for j in range(m):
            if model.geometry_problem(Q[j]) is not None:
                return None
            dfdq, dfdv, _ = model.force_jacobians(Q[j], Qd[j], volts[j], self.force)
            A[j], B[j] = dfdq.toarray(), dfdv.toarray()
        J = np.einsum("ij,ab->aibj", self._MT.T, self.D2)
        J -= np.einsum("am,mij,mb->aibj", self.P, A, self.E0, optimize=True)
        J -= np.einsum("am,mij,mb->aibj", self.P, B, self.E1, optimize=True)
        if self.air is not None:
            self._air_jacobian(J)
        try:
            return np.linalg.solve(J.reshape(K * N, K * N), R.ravel()).reshape(K, N)
        except np.linalg.LinAlgError:
            return None
