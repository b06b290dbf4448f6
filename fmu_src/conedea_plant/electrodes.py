r"""Electrode resistance and the amplifier's source resistance: the membrane as a distributed RC line
(beyond the paper, Sect. 5; issue 15 item 2).

The paper's model drives every element with the amplifier's voltage. With compliant electrodes of
sheet resistance ``R_sq`` [ohm per square] on both faces, fed at the frame, and an amplifier of
open-circuit voltage ``V_a`` behind its source resistance ``R_s``, element k has its own voltage
``V_k`` across its capacitance ``C_k(q) = cap_k (lambda_1k lambda_2k)^2`` (Eq. 6). The current runs
radially through both electrodes in series; the ring between the element mid-radii ``R_m,k-1`` and
``R_m,k`` (flat pre-stretched radii, ``R_m,0 = r_o`` the contact) has the resistance

    R_k = 2 R_sq ln(R_m,k-1 / R_m,k) / (2 pi)              (k = 2..n),   R_1 = R_s + 2 R_sq ln(r_o / R_m,1) / (2 pi)

(the resistance of a flat annulus, ``R_sq dr / (2 pi r)`` integrated, twice; the stretch's change of
``R_sq`` and the cone's slope are left out). With ``g_k = 1/R_k``, charge conservation at each element is

    d(C_k V_k)/dt = g_k (V_{k-1} - V_k) - g_{k+1} (V_k - V_{k+1}),   V_0 = V_a,  g_{n+1} = 0

and the electrostatic force of Eq. 10 becomes ``sum_k (V_k^2 / 2) grad C_k``. The current drawn from
the amplifier is ``i = g_1 (V_a - V_1) = sum_k d(C_k V_k)/dt``.

Linearised about a static equilibrium (no DC current: every ``V_k = V0``), with ``D = V0 [grad C_1 ...
grad C_n]`` (N x n; its row sum is the forcing ``d_V`` of Eq. 18), the diagonal ``C_d`` of the
``C_k0`` and the ladder's conductance matrix ``L_g`` (tridiagonal; ``(L_g)_11 = g_1 + g_2``):

    [ K - w^2 M + j w B    -D              ] [dq]   [ e_n dF        ]
    [ j w D^T              j w C_d + L_g   ] [dV] = [ g_1 e_1 dV_a  ]

solved per frequency by a banded LU (each element's voltage beside its outer edge's coordinates:
bandwidth 4, O(N)), or densely (the reference, and with the air load's dense impedance). As ``R_sq, R_s -> 0`` every ``dV_k -> dV_a`` and the paper's
plant returns; at exactly 0 the callers keep the paper's equations unchanged (no line is built).

Time domain (:func:`rc_rhs`, for scipy integrators; the compiled integrator and the FMUs keep the
ideal source): ``x = [q, v, V_1..V_n]``, ``M v' = f(q, v, 0, F) + sum_k (V_k^2/2) grad C_k``,
``V_k' = (ladder current_k - V_k grad C_k . v) / C_k(q)`` (the charge balance above, expanded).

Charging times: with the membrane held, ``C_d dV' = -L_g dV + g_1 e_1 dV_a``: the time constants
are ``1 / eig(C_d^-1 L_g)``, and the charge after a step is
``Q(t)/Q_inf = 1 - C^T exp(-C_d^-1 L_g t) 1 / sum_k C_k`` (the paper's estimate: 100 kOhm/sq charges
a speaker like Table 1's in about 0.1 ms).
Its continuum limit on a flat membrane of uniform areal capacitance ``c_A`` (``R_s = 0``) is
``c_A dV/dt = (1 / (2 R_sq)) (1/r) d/dr (r dV/dr)``, ``V(r_o) = 0``, ``dV/dr(r_i) = 0``:
``tau = 2 R_sq c_A / kappa^2`` with ``J_0(kappa r_o) Y_1(kappa r_i) - Y_0(kappa r_o) J_1(kappa r_i) = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from . import kernels
from .errors import ConedeaError
from .model import ConeDEA


class ElectrodeError(ConedeaError, ValueError):
    """An RC line asked for without resistance (R_sq = R_s = 0 is the paper's ideal source)."""


def has_resistance(params) -> bool:
    """Whether the parameter set asks for the RC line (``R_sq > 0`` or ``R_s > 0``)."""
    return params.R_sq > 0.0 or params.R_s > 0.0


def line_problem(params) -> str | None:
    """Why the parameters give no RC line (one line), or None: ``R_s > 0`` with ``R_sq = 0`` would join
    the elements by perfect conductors (a lumped ``R_s C``; a tiny ``R_sq`` gives it)."""
    if params.R_sq > 0.0:
        return None
    if params.R_s > 0.0:
        return (f"R_s = {params.R_s:g} ohm with R_sq = 0: the RC line needs R_sq > 0 (a tiny R_sq gives the "
                "lumped R_s C of an ideal electrode)")
    return "the RC line needs R_sq > 0 or R_s > 0 (no line when both are 0)"


def ring_resistances(model: ConeDEA) -> np.ndarray:
    """``R_1 .. R_n`` [ohm] of the ladder (module docstring); ``R_1`` includes ``R_s``."""
    p = model.params
    mid = np.concatenate([[p.r_o], 0.5 * model.Sig])
    R = 2.0 * p.R_sq * np.log(mid[:-1] / mid[1:]) / (2.0 * np.pi)
    R[0] += p.R_s
    return R


def element_capacitance_gradients(model: ConeDEA, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``C_k`` [F] (n) and ``grad C_k`` [F/m] (N x n) at ``q`` (Eq. 6 per element)."""
    p = model.params
    r, z = model.nodes(q)
    lam1, lam2, g1, g2, _ = kernels.element_kinematics(r, z, model.H, model.Sig, p.lambda_p)
    C = model.cap * (lam1 * lam2) ** 2
    grad = np.zeros((model.N, model.n))
    for e in range(model.n):
        local = 2.0 * model.cap[e] * lam1[e] * lam2[e] * (lam2[e] * g1[e] + lam1[e] * g2[e])
        for i, g in enumerate(model.dof[e]):
            if g >= 0:
                grad[g, e] += local[i]
    return C, grad


@dataclass(frozen=True)
class ElectrodeLine:
    """The linearised RC line at an equilibrium ``q0``, bias ``V0``."""

    conductances: np.ndarray  # g_1 .. g_n [S]
    capacitances: np.ndarray  # C_k0 [F]
    coupling: np.ndarray  # D = V0 grad C_k (N x n) [N/V]

    @classmethod
    def at(cls, model: ConeDEA, q0: np.ndarray, V0: float) -> "ElectrodeLine":
        R = ring_resistances(model)
        if np.any(R <= 0.0):
            raise ElectrodeError(line_problem(model.params))
        C, grad = element_capacitance_gradients(model, q0)
        return cls(1.0 / R, C, V0 * grad)

    @property
    def ladder(self) -> np.ndarray:
        """``L_g`` (n x n): the ladder's conductance matrix, the contact's ``g_1`` on the first row."""
        g = self.conductances
        n = g.size
        L = np.zeros((n, n))
        for k in range(n):
            L[k, k] += g[k]
            if k > 0:
                L[k, k - 1] -= g[k]
                L[k - 1, k] -= g[k]
                L[k - 1, k - 1] += g[k]
        return L

    def time_constants(self) -> np.ndarray:
        """Charging time constants [s] with the membrane held, slowest first."""
        lam = np.linalg.eigvals(self.ladder / self.capacitances[:, None])
        return np.sort(1.0 / lam.real)[::-1]

    def charging_time(self, fraction: float = 0.99) -> float:
        """The time [s] after a voltage step of the amplifier (membrane held) when the charge has
        reached ``fraction`` of its final value: ``Q(t)/Q_inf = 1 - C^T exp(-C_d^-1 L_g t) 1 / sum C``."""
        C = self.capacitances
        s = np.sqrt(C)
        lam, X = np.linalg.eigh(self.ladder / np.outer(s, s))  # symmetric form of C_d^-1 L_g
        weights = (X.T @ s) ** 2 / C.sum()  # sum of weights = 1
        missing = lambda t: float(weights @ np.exp(-lam * t)) - (1.0 - fraction)  # noqa: E731
        lo, hi = 0.0, 1.0 / lam.min()
        while missing(hi) > 0.0:
            hi *= 2.0
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if missing(mid) > 0.0 else (lo, mid)
        return 0.5 * (lo + hi)

    def order(self, N: int) -> np.ndarray:
        """Position of every unknown ``[dq (N), dV (n)]`` in the banded order ``[V_1, r_1, z_1, V_2, r_2,
        z_2, ..., V_n, z_n]`` (each element's voltage beside its outer edge): bandwidth 4."""
        n = self.capacitances.size
        pos = np.empty(N + n, dtype=np.int64)
        pos[N:] = 3 * np.arange(n)  # V_k (0-based k) at 3k
        pos[0 : N - 1 : 2] = 3 * np.arange(1, n) - 2  # r_j, j = 1..n-1
        pos[1 : N - 1 : 2] = 3 * np.arange(1, n) - 1  # z_j
        pos[N - 1] = 3 * n - 2  # z_n
        return pos

    def response(self, K, M, B, disc: int, omega: np.ndarray,
                 extra: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``dq`` (F, N, 2) and ``dV`` (F, n, 2) per unit ``dV_a`` and ``dF`` at ``omega`` [rad/s].

        ``K, M, B``: :class:`~conedea_plant.banded.Band` (a banded LU of bandwidth 4 per frequency in
        the order of :meth:`order`, O(N)) or dense arrays (a dense solve, the reference); ``extra``
        (F, N, N, dense only): a frequency-dependent stiffness added to the mechanics (the air load)."""
        if hasattr(K, "ab") and extra is None:
            return self._banded_response(K.ab, M.ab, B.ab, disc, omega)
        K, M, B = (x.toarray() if hasattr(x, "ab") else x for x in (K, M, B))
        N, n = K.shape[0], self.capacitances.size
        L, D, Cd = self.ladder, self.coupling, np.diag(self.capacitances)
        rhs = np.zeros((N + n, 2))
        rhs[N, 0] = self.conductances[0]
        rhs[disc, 1] = 1.0
        out = np.empty((omega.size, N + n, 2), dtype=complex)
        A = np.zeros((N + n, N + n), dtype=complex)
        for i, w in enumerate(omega):
            A[:N, :N] = K - w * w * M + 1j * w * B
            if extra is not None:
                A[:N, :N] += extra[i]
            A[:N, N:] = -D
            A[N:, :N] = 1j * w * D.T
            A[N:, N:] = 1j * w * Cd + L
            out[i] = np.linalg.solve(A, rhs)
        return out[:, :N], out[:, N:]

    def _banded_response(self, K_ab, M_ab, B_ab, disc, omega):
        N, n = K_ab.shape[1], self.capacitances.size
        pos = self.order(N)
        u = 4
        # the mechanical band entries (3 + i - j, j) -> (u + p(i) - p(j), p(j))
        rows, cols = np.nonzero(np.ones_like(K_ab, dtype=bool))
        i = rows - 3 + cols
        ok = (i >= 0) & (i < N)
        rows, cols, i = rows[ok], cols[ok], i[ok]
        ok = np.abs(pos[i] - pos[cols]) <= u  # the rest of the (3, 3) band is structurally zero
        rows, cols, i = rows[ok], cols[ok], i[ok]
        mech_r, mech_c = u + pos[i] - pos[cols], pos[cols]
        D = self.coupling
        di, dk = np.nonzero(D)
        L = self.ladder
        li, lk = np.nonzero(L)
        rhs = np.zeros((N + n, 2), dtype=complex)
        rhs[pos[N], 0] = self.conductances[0]
        rhs[pos[disc], 1] = 1.0
        out = np.empty((omega.size, N + n, 2), dtype=complex)
        ab = np.zeros((2 * u + 1, N + n), dtype=complex)
        for f, w in enumerate(omega):
            ab[:] = 0.0
            ab[mech_r, mech_c] = (K_ab - (w * w) * M_ab + (1j * w) * B_ab)[rows, cols]
            pq, pv = pos[di], pos[N + dk]
            ab[u + pq - pv, pv] = -D[di, dk]
            ab[u + pv - pq, pq] = 1j * w * D[di, dk]
            pa, pb = pos[N + li], pos[N + lk]
            ab[u + pa - pb, pb] += L[li, lk]
            ab[u, pos[N:]] += 1j * w * self.capacitances
            x = sla.solve_banded((u, u), ab, rhs)
            out[f] = x[pos]
        return out[:, :N], out[:, N:]

    def current(self, omega: np.ndarray, dq: np.ndarray, dV: np.ndarray) -> np.ndarray:
        """The amplifier's current per unit ``dV_a`` [S] from the dV-columns of :meth:`response`:
        ``g_1 (1 - dV_1)`` is the charge's rate, ``j w sum_k (C_k0 dV_k + D_k . dq)`` (used: it keeps its
        digits as ``R -> 0``, where ``1 - dV_1`` cancels)."""
        charge = dV[:, :, 0] @ self.capacitances + dq[:, :, 0] @ self.coupling.sum(axis=1)
        return 1j * omega * charge


def rc_rhs(model: ConeDEA, x: np.ndarray, V_a: float, F: float = 0.0) -> np.ndarray:
    """``x'`` of the plant with the RC line (module docstring) at the amplifier's open-circuit
    voltage ``V_a`` [V] and disc force ``F`` [N]; ``x = [q, v, V_1..V_n]``."""
    N, n = model.N, model.n
    q, v, V = x[:N], x[N:2 * N], x[2 * N:]
    C, grad = element_capacitance_gradients(model, q)
    g = 1.0 / ring_resistances(model)
    f = model.generalized_force(q, v, 0.0, F) + grad @ (0.5 * V * V)
    into = g * (np.concatenate([[V_a], V[:-1]]) - V)  # current into element k from outside
    net = into - np.append(into[1:], 0.0)
    return np.concatenate([v, model.mass_factor.solve(f), (net - V * (grad.T @ v)) / C])
