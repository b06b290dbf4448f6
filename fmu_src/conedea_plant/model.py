r"""The n-element Lagrangian model of the cone DEA (Sect. 3.1, Eqs. 1-10).

Lagrange's equations (Eq. 7) with the Lagrangian of Eq. 2, the Kelvin-Voigt loads of Eq. 9, the disc
damping ``B_zn`` and an external axial force ``F`` on the disc (Sect. 4.1) give

    M qddot = f(q, qdot, V, F)
    f = -grad U_m(q) + (V^2/2) grad C(q) - J^T D(q) J qdot - B_zn zdot_n e_n + F e_n       (Eq. 10)

with the constant consistent mass matrix ``M`` (Eqs. 3-4) and ``e_n`` the unit vector of the disc
coordinate ``z_n`` (the last entry of q). ``F`` > 0 pushes the disc towards +z, away from the
listener; the spring pushes it towards ``z = l_e``.

First-order form for integrators: ``x = [q, v]`` with ``v = qdot``, input ``u = (V, F)``:

    xdot = rhs(t, x, u) = [v, M^-1 f(q, v, V, F)]
    d rhs / dx = [[0, I], [M^-1 df/dq, M^-1 df/dv]]
    df/dq = -(Hess U_m - (V^2/2) Hess C) - d(J^T D J v)/dq,   df/dv = -(J^T D J + B_zn e_n e_n^T)
    df/dV = V grad C,   df/dF = e_n

``df/dq`` and ``df/dv`` are band matrices; ``M^-1`` is not, so the Jacobian is returned in this
factored form (:class:`FirstOrderJacobian`), whose Newton solves ``(I - gamma J) y = b`` cost O(n)
through the band matrix ``M - gamma df/dv - gamma^2 df/dq``. Its dense form is there for
integrators that want an array (O(n^2)).

The coordinates are interleaved (see :mod:`conedea_plant.kernels`); :meth:`ConeDEA.paper_order`
gives the permutation to the paper's ``[r_1..r_{n-1}, z_1..z_n]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import elements, kernels
from .banded import Band, BandCholesky
from .errors import GeometryError
from .parameters import Parameters


@dataclass(frozen=True)
class FirstOrderJacobian:
    """``d rhs / dx`` of the first-order form, kept as ``M``, ``df/dq`` and ``df/dv`` (all banded)."""

    mass: Band
    mass_factor: BandCholesky
    dfdq: Band
    dfdv: Band
    dfdu: np.ndarray  # (N, 2): df/dV, df/dF

    @property
    def size(self) -> int:
        return 2 * self.mass.size

    def toarray(self) -> np.ndarray:
        """Dense ``d rhs/dx`` (2N x 2N): costs O(N^2), for integrators that want an array."""
        N = self.mass.size
        J = np.zeros((2 * N, 2 * N))
        J[:N, N:] = np.eye(N)
        J[N:, :N] = self.mass_factor.solve(self.dfdq.toarray())
        J[N:, N:] = self.mass_factor.solve(self.dfdv.toarray())
        return J

    def input_matrix(self) -> np.ndarray:
        """``d rhs / du`` (2N x 2)."""
        N = self.mass.size
        B = np.zeros((2 * N, 2))
        B[N:] = self.mass_factor.solve(self.dfdu)
        return B

    def solve_shifted(self, gamma: float, b: np.ndarray) -> np.ndarray:
        """Solve ``(I - gamma J) y = b`` in O(N) (the Newton step of an implicit integrator).

        With ``y = [y_q, y_v]``: ``y_q = b_q + gamma y_v`` and
        ``(M - gamma df/dv - gamma^2 df/dq) y_v = M b_v + gamma df/dq b_q``.
        """
        N = self.mass.size
        bq, bv = b[:N], b[N:]
        lhs = self.mass - gamma * self.dfdv - (gamma * gamma) * self.dfdq
        yv = lhs.solve(self.mass @ bv + gamma * (self.dfdq @ bq))
        return np.concatenate([bq + gamma * yv, yv])


class ConeDEA:
    """The cone DEA plant of one parameter set: geometry, energies, forces and their derivatives.

    All methods take the interleaved coordinates ``q`` [m] (length ``N = 2n - 1``) and rates ``v``
    [m/s]; voltages in V, forces in N.
    """

    def __init__(self, params: Parameters):
        self.params = p = params
        self.n = n = p.n
        self.N = 2 * n - 1
        self.disc = self.N - 1  # index of z_n in q
        #: reference (flat, pre-stretched) edge radii R_0 = r_o ... R_n = r_i [m]
        self.R = p.r_o - (p.r_o - p.r_i) * np.arange(n + 1) / n
        self.H = self.R[:-1] - self.R[1:]
        self.Sig = self.R[:-1] + self.R[1:]
        #: element volumes Omega_k [m^3] (Eq. 5)
        self.Omega = np.pi * (self.R[:-1] ** 2 - self.R[1:] ** 2) * p.t0 / p.lambda_p**2
        #: capacitance coefficients: C_k = cap_k (lambda_1 lambda_2)^2 [F]
        self.cap = p.epsilon * self.Omega / p.t0**2
        #: membrane mass per reference area [kg/m^2]
        self.mu = p.rho_e * p.t0 / p.lambda_p**2
        self.dof = kernels.dof_map(n)
        self.mass = Band(kernels.assemble_mass(self.R, self.mu, p.M_e, self.dof, self.N, self.disc))
        self.mass_factor = self.mass.cholesky()
        self._e_n = np.zeros(self.N)
        self._e_n[self.disc] = 1.0

    # ---------------------------------------------------------------- coordinates
    def nodes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Edge coordinates ``r[0..n]``, ``z[0..n]`` [m] with the fixed ones filled in."""
        return kernels.nodes_from_q(np.asarray(q, dtype=float), self.n, self.params.r_o, self.params.r_i)

    def nodes_many(self, Q: np.ndarray, fixed: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Edge coordinates (m, n+1) for m states ``Q`` (m, N); with ``fixed=False`` the fixed
        coordinates are zero (for rates and accelerations)."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        n = self.n
        r = np.zeros((Q.shape[0], n + 1))
        z = np.zeros((Q.shape[0], n + 1))
        if fixed:
            r[:, 0], r[:, n] = self.params.r_o, self.params.r_i
        r[:, 1:n] = Q[:, 0 : 2 * n - 2 : 2]
        z[:, 1:n] = Q[:, 1 : 2 * n - 2 : 2]
        z[:, n] = Q[:, self.disc]
        return r, z

    def edge_displacements(self, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Edge displacements ``dr[0..n]``, ``dz[0..n]`` of a perturbation ``dq`` (zero where fixed)."""
        return kernels.nodes_from_q(np.asarray(dq, dtype=float), self.n, 0.0, 0.0)

    def q_from_nodes(self, r: np.ndarray, z: np.ndarray) -> np.ndarray:
        q = np.empty(self.N)
        q[0 : 2 * self.n - 2 : 2] = r[1 : self.n]
        q[1 : 2 * self.n - 2 : 2] = z[1 : self.n]
        q[self.disc] = z[self.n]
        return q

    def flat_state(self) -> np.ndarray:
        """The flat pre-stretched configuration: ``r_j = R_j``, ``z_j = 0``."""
        return self.q_from_nodes(self.R, np.zeros(self.n + 1))

    def cone_state(self, z_disc: float) -> np.ndarray:
        """A straight truncated cone with the disc at ``z_disc`` [m] (an initial guess)."""
        return self.q_from_nodes(self.R, z_disc * np.arange(self.n + 1) / self.n)

    def paper_order(self) -> np.ndarray:
        """Index array ``p`` such that ``q[p]`` is ``[r_1..r_{n-1}, z_1..z_n]`` (the paper's order)."""
        return np.concatenate([np.arange(0, 2 * self.n - 2, 2), np.arange(1, 2 * self.n - 2, 2), [self.disc]])

    def state_names(self) -> list[str]:
        """Names of the coordinates of q, in storage order: ``r[1], z[1], ..., z[n]``."""
        names = []
        for j in range(1, self.n):
            names += [f"r[{j}]", f"z[{j}]"]
        return names + [f"z[{self.n}]"]

    # ---------------------------------------------------------------- geometry and checks
    def stretches(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Meridian and circumferential stretches ``lambda_1k``, ``lambda_2k`` (Eq. 1)."""
        r, z = self.nodes(q)
        return elements.stretches(r, z, self.H, self.Sig, self.params.lambda_p)

    def stretch_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J = d lambda / dq`` (2n x N) with ``lambda = [lambda_11..lambda_1n, lambda_21..lambda_2n]``
        (Eqs. 1, 8); dense, for analysis (the hot paths use the element-level gradients)."""
        p = self.params
        r, z = self.nodes(q)
        _, _, g1, g2, _ = kernels.element_kinematics(r, z, self.H, self.Sig, p.lambda_p)
        J = np.zeros((2 * self.n, self.N))
        for e in range(self.n):
            for i, g in enumerate(self.dof[e]):
                if g >= 0:
                    J[e, g] += g1[e, i]
                    J[self.n + e, g] += g2[e, i]
        return J

    def viscous_coefficients(self, q: np.ndarray) -> np.ndarray:
        """The diagonal of ``D`` (Eq. 8): ``eta [Omega_k / lambda_1k ..., Omega_k / lambda_2k ...]``."""
        lam1, lam2 = self.stretches(q)
        return self.params.eta * np.concatenate([self.Omega / lam1, self.Omega / lam2])

    def geometry_problem(self, q: np.ndarray) -> str | None:
        """Why ``q`` is outside the model's domain, or None.

        The domain: every coordinate finite, every edge off the axis (``r_j > 0``), and every
        element running inwards (``r_k < r_{k-1}``): an element whose meridian turns back outwards
        has folded over, and one of zero length has collapsed.
        """
        finite = bool(np.all(np.isfinite(q)))
        return elements.domain_problem(self.nodes(q)[0] if finite else np.zeros(0), finite)

    def check_geometry(self, q: np.ndarray) -> None:
        problem = self.geometry_problem(q)
        if problem is not None:
            raise GeometryError(problem)

    def element_fields(self, q: np.ndarray, V) -> np.ndarray:
        """Electric field through each element [V/m]: ``E = V / t = V lambda_1 lambda_2 / t0`` (``V``
        one voltage, or each element's: the RC line)
        (incompressible: the thickness is ``t0 / (lambda_1 lambda_2)``); breakdown where it reaches
        the dielectric strength ``E_b``."""
        lam1, lam2 = self.stretches(q)
        return elements.electric_field.py_func(np.asarray(V, dtype=float) if np.ndim(V) else float(V), lam1, lam2,
                                               self.params.t0)  # NumPy (inline only: it has no cache)

    def element_stresses(self, q: np.ndarray, V: float) -> tuple[np.ndarray, np.ndarray]:
        """True (Cauchy) meridian and circumferential stresses [Pa] incl. the Maxwell stress.

        ``sigma_i = lambda_i dPsi/dlambda_i - eps E^2`` with ``E = V lambda_1 lambda_2 / t0``;
        a membrane carries no compression, so either going to zero means loss of tension.
        """
        p = self.params
        r, z = self.nodes(q)
        return elements.stresses(r, z, V, self.H, self.Sig, p.lambda_p, p.C10, p.C20, p.C30,
                                 p.epsilon / p.t0**2)

    def least_stress(self, q: np.ndarray, V: float) -> tuple[float, int, int]:
        """``(stress [Pa], element 1..n, direction 1 meridian | 2 circumferential)`` of the smallest
        true stress (:func:`conedea_plant.elements.least_stress`)."""
        p = self.params
        r, z = self.nodes(q)
        return elements.least_stress(r, z, float(V), self.H, self.Sig, p.lambda_p, p.C10, p.C20, p.C30,
                                     p.epsilon / p.t0**2)

    def tension_problem(self, q: np.ndarray, V: float) -> str | None:
        """The loss-of-tension message (:func:`conedea_plant.elements.tension_message`) of the
        smallest stress if it is <= 0, else None."""
        s, element, direction = self.least_stress(q, V)
        return None if s > 0.0 else elements.tension_message(direction, element, s)

    def element_areas(self, q: np.ndarray) -> np.ndarray:
        """Lateral areas ``S_k = pi (r_{k-1} + r_k) L_k`` [m^2] (Eq. 6, misprint 2 corrected)."""
        r, z = self.nodes(q)
        return elements.element_fields(r, z, self.H, self.Sig, self.params.lambda_p)["area"]

    # ---------------------------------------------------------------- energies and forces
    def _energy(self, q, a_elastic, a_cap, want_hessian):
        p = self.params
        return kernels.assemble_energy(
            np.asarray(q, dtype=float), a_elastic, a_cap, want_hessian, self.n, p.r_o, p.r_i, self.H,
            self.Sig, self.Omega, self.cap, p.lambda_p, p.C10, p.C20, p.C30, p.k_e, p.l_e, self.dof)

    def elastic_energy(self, q: np.ndarray) -> float:
        """``U_m`` [J] (Eq. 5): Yeoh energy of the elements plus the biasing spring."""
        return self._energy(q, 1.0, 0.0, False)[0]

    def capacitance(self, q: np.ndarray) -> float:
        """``C`` [F] (Eq. 6)."""
        return self._energy(q, 0.0, 1.0, False)[0]

    def elastic_gradient(self, q):
        return self._energy(q, 1.0, 0.0, False)[1]

    def capacitance_gradient(self, q):
        return self._energy(q, 0.0, 1.0, False)[1]

    def elastic_hessian(self, q) -> Band:
        return Band(self._energy(q, 1.0, 0.0, True)[2])

    def capacitance_hessian(self, q) -> Band:
        return Band(self._energy(q, 0.0, 1.0, True)[2])

    def potential(self, q, V: float, F: float = 0.0, want_hessian: bool = True):
        """``Pi = U_m - V^2 C/2 - F z_n`` [J] with gradient (the static residual) and band Hessian."""
        value, grad, ab = self._energy(q, 1.0, -0.5 * V * V, want_hessian)
        grad = grad.copy()
        grad[self.disc] -= F
        return value - F * q[self.disc], grad, Band(ab)

    def viscous(self, q, v):
        """``J^T D J v`` [N], ``J^T D J`` and ``d(J^T D J v)/dq`` (Eqs. 8-9); no disc damping."""
        p = self.params
        f, b_ab, dq_ab = kernels.assemble_viscous(
            np.asarray(q, dtype=float), np.asarray(v, dtype=float), p.eta, self.n, p.r_o, p.r_i,
            self.H, self.Sig, self.Omega, p.lambda_p, self.dof)
        return f, Band(b_ab), Band(dq_ab)

    def damping_matrix(self, q) -> Band:
        """``B = J^T D J + B_zn e_n e_n^T`` (Eq. 18) at ``q``."""
        _, b, _ = self.viscous(q, np.zeros(self.N))
        b.ab[3, self.disc] += self.params.B_zn
        return b

    def generalized_force(self, q, v, V: float, F: float = 0.0) -> np.ndarray:
        """``f(q, v, V, F)`` [N], the right-hand side of ``M qddot = f`` (Eq. 10)."""
        _, grad, _ = self._energy(q, 1.0, -0.5 * V * V, False)
        fv, _, _ = self.viscous(q, v)
        f = -grad - fv
        f[self.disc] += F - self.params.B_zn * v[self.disc]
        return f

    def force_jacobians(self, q, v, V: float, F: float = 0.0):
        """``(df/dq, df/dv, df/du)`` of :meth:`generalized_force`: two bands and an (N, 2) array."""
        _, grad_c, _ = self._energy(q, 0.0, 1.0, False)
        _, _, hess = self._energy(q, 1.0, -0.5 * V * V, True)
        _, b, dq = self.viscous(q, v)
        dfdq = Band(-hess - dq.ab)
        b.ab[3, self.disc] += self.params.B_zn
        dfdv = Band(-b.ab)
        dfdu = np.zeros((self.N, 2))
        dfdu[:, 0] = V * grad_c
        dfdu[self.disc, 1] = 1.0
        return dfdq, dfdv, dfdu

    # ---------------------------------------------------------------- first-order form
    def rhs(self, t: float, x: np.ndarray, u) -> np.ndarray:
        """``xdot`` of the first-order form; ``x = [q, v]``, ``u = (V, F)``."""
        N = self.N
        q, v = x[:N], x[N:]
        acc = self.mass_factor.solve(self.generalized_force(q, v, u[0], u[1]))
        return np.concatenate([v, acc])

    def rhs_jacobian(self, t: float, x: np.ndarray, u) -> FirstOrderJacobian:
        """``d rhs / dx`` and ``d rhs / du`` in factored banded form (see the module docstring)."""
        N = self.N
        dfdq, dfdv, dfdu = self.force_jacobians(x[:N], x[N:], u[0], u[1])
        return FirstOrderJacobian(self.mass, self.mass_factor, dfdq, dfdv, dfdu)

    def kinetic_energy(self, v: np.ndarray) -> float:
        """``K = v^T M v / 2`` [J] (Eq. 3)."""
        return 0.5 * float(v @ (self.mass @ v))

    def energy(self, x: np.ndarray, V: float, F: float = 0.0) -> float:
        """``K + U_m - V^2 C/2 - F z_n`` [J]: conserved at constant (V, F) without damping."""
        N = self.N
        return self.kinetic_energy(x[N:]) + self.potential(x[:N], V, F, want_hessian=False)[0]

    def node_mass_matrix(self) -> np.ndarray:
        """Dense mass matrix over every edge coordinate ``[r_0, z_0, ..., r_n, z_n]``, fixed ones
        included (to check the kinetic energy of rigid motions)."""
        n = self.n
        node_dof = np.array([[2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3] for e in range(n)], dtype=np.int64)
        ab = kernels.assemble_mass(self.R, self.mu, self.params.M_e, node_dof, 2 * n + 2, 2 * n + 1)
        return Band(ab).toarray()
