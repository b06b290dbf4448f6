r"""Three-dimensional modes: the linearisation about the axisymmetric equilibrium for circumferential
order m (the paper's first item of future work, Sect. 5; issue 15 item 5).

The membrane as a surface
-------------------------
A material point of the flat pre-stretched annulus at polar coordinates ``(R, Theta)`` moves to
``x = (r + u) e_r + w e_theta + (z + v) e_z`` (``e_r, e_theta`` at ``Theta``), with the axisymmetric
equilibrium ``r(R), z(R)`` (:mod:`conedea_plant.statics`) and the displacements ``u`` (radial), ``v``
(axial) and ``w`` (tangential). Its tangents per unit of the pre-stretched reference, in the frame
``(e_r, e_theta, e_z)``, are

    a_1 = x_R     = (r' + u_R,           w_R,                 z' + v_R)
    a_2 = x_Th/R  = ((u_Th - w)/R,       (r + u + w_Th)/R,    v_Th/R)

and the right Cauchy-Green tensor from the stress-free state is ``C = lambda_p^2 G^T G`` with
``G = [a_1 a_2]``; for ``u = v = w = 0`` its eigenvalues are ``lambda_1^2, lambda_2^2`` of Eq. 1.
The energy per volume of the stress-free membrane (Eqs. 5, 6, 16, incompressible: the capacitance of
a piece is ``eps det(C) dOmega / t0^2``) is

    w(G) = Psi(I) - kappa J,   I = tr C + 1/J,   J = det C,   kappa = V0^2 eps / (2 t0^2)

The discretisation is the one of the paper's elements (Eqs. 1, 5, 6): linear in ``R`` over element
k, evaluated at the element's mid-radius ``R_m = Sigma/2`` (one-point quadrature in R; ``r_m`` the
mean of the edge radii, as in ``lambda_2``), exact in ``Theta``:
``U_k = Omega_k / (2 pi) int_0^{2 pi} w(G_k(Theta)) dTheta``. With ``u = v = w = 0`` it is Eq. 5's
``Omega_k Psi(lambda_1k, lambda_2k) - V^2 C_k / 2`` exactly.

Order m
-------
Each edge j carries the amplitudes ``u = U_j cos(m Theta)``, ``v = V_j cos(m Theta)``,
``w = W_j sin(m Theta)``. ``G`` is affine in them, so the second variation of ``U_k`` is exactly
``delta G^T (d^2 w / dG^2) delta G``: with ``(a_1r, a_1z, a_2theta)`` varying as ``cos`` and
``(a_1theta, a_2r, a_2z)`` as ``sin``,

    cos: a_1r = U_R,  a_1z = V_R,  a_2theta = (U + m W)/R_m
    sin: a_1theta = W_R,  a_2r = -(m U + W)/R_m,  a_2z = -m V/R_m

(``U = (U_a + U_b)/2``, ``U_R = (U_b - U_a)/(R_b - R_a)``, ...), the cross terms integrate to zero
and the element stiffness is ``Omega_k c_m / (2 pi) [L_c^T H_cc L_c + L_s^T H_ss L_s]`` with
``c_m = int cos^2 = pi`` (m >= 1; ``2 pi`` for m = 0, where the sine group vanishes). The Hessian
``H = d^2 w/dG^2`` follows from ``dI = d tr C - dJ/J^2`` and
``d^2 I = d^2 tr C + 2 dJ dJ^T/J^3 - d^2 J/J^2``, ``tr C = lambda_p^2 |G|^2``,
``J = lambda_p^4 (|a_1|^2 |a_2|^2 - (a_1.a_2)^2)``:
``H = Psi'' dI dI^T + Psi' d^2 I - kappa d^2 J``.
Kinetic energy (Eqs. 3-4): the consistent mass of each component times ``c_m / (2 pi)``.

The disc (rigid, radius ``r_i``): for m = 0 it moves axially (``z_n``, the spring ``k_e`` of Eq. 5);
for m >= 2 it cannot follow ``cos(m Theta)`` and the inner edge is held; for m = 1 it translates by
``X`` along ``e_x`` and tilts by ``beta`` about ``e_y``: the rim moves by ``U_n = X``, ``W_n = -X``,
``V_n = -r_i beta`` with the kinetic energy ``(M_e X'^2 + I_e beta'^2)/2`` (``I_e`` defaults to a
uniform disc, ``M_e r_i^2/4``). The tilt also moves the rim inwards at second order,
``delta r = -r_i beta^2 cos^2(Theta)/2``, against the membrane's pull ``g_r = dU/dr_n`` (the
axisymmetric energy gradient on the rim radius): ``K_beta beta += -g_r r_i/2``. The spring's force on
the disc's centre does no work under tilt or lateral motion (a dead load).

Modes: ``K phi = omega^2 M phi``, mass-normalised, classified as in :mod:`conedea_plant.linear`
(transverse if the membrane's motion normal to the profile carries more than half of its kinetic
energy, else radial: in the surface, meridional or tangential); for m = 1 a mode whose disc carries
more than half the kinetic energy is ``rocking`` (mostly tilt) or ``lateral``. Non-axisymmetric
modes radiate nothing on axis.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .errors import ConedeaError
from .linear import PUMPING, RADIAL, TRANSVERSE, Modes, profile_tangents
from .model import ConeDEA

ROCKING, LATERAL = "rocking", "lateral"
#: the entries of G = [a_1, a_2] (frame e_r, e_theta, e_z) that vary as cos and as sin
COS, SIN = (0, 2, 4), (1, 3, 5)


class OrderError(ConedeaError, ValueError):
    """A circumferential order outside m = 0, 1, 2, ..."""


def density_derivatives(G: np.ndarray, lam_p: float, C10: float, C20: float, C30: float,
                        kappa: float) -> tuple[float, np.ndarray, np.ndarray]:
    """``w(G)`` [J/m^3], its gradient (6) and Hessian (6 x 6) in ``G = [a_1, a_2]``."""
    a1, a2 = G[:3], G[3:]
    s, n1, n2 = a1 @ a2, a1 @ a1, a2 @ a2
    l2, l4 = lam_p**2, lam_p**4
    trC = l2 * (n1 + n2)
    J = l4 * (n1 * n2 - s * s)
    dJ = l4 * np.concatenate([2 * n2 * a1 - 2 * s * a2, 2 * n1 * a2 - 2 * s * a1])
    eye = np.eye(3)
    d2J = l4 * np.block([[2 * n2 * eye - 2 * np.outer(a2, a2), 4 * np.outer(a1, a2) - 2 * np.outer(a2, a1) - 2 * s * eye],
                         [4 * np.outer(a2, a1) - 2 * np.outer(a1, a2) - 2 * s * eye, 2 * n1 * eye - 2 * np.outer(a1, a1)]])
    x = trC + 1.0 / J - 3.0
    dI = 2 * l2 * G - dJ / J**2
    d2I = 2 * l2 * np.eye(6) + 2 * np.outer(dJ, dJ) / J**3 - d2J / J**2
    psi = C10 * x + C20 * x * x + C30 * x**3
    dpsi = C10 + 2 * C20 * x + 3 * C30 * x * x
    ddpsi = 2 * C20 + 6 * C30 * x
    return (psi - kappa * J, dpsi * dI - kappa * dJ,
            ddpsi * np.outer(dI, dI) + dpsi * d2I - kappa * d2J)


def _element_maps(model: ConeDEA, e: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``L_c``, ``L_s`` (3 x 6): the cos and sin entries of ``delta G`` of element e from its edge
    amplitudes ``[U_a, V_a, W_a, U_b, V_b, W_b]``."""
    dR = model.R[e + 1] - model.R[e]
    Rm = 0.5 * model.Sig[e]
    d = np.array([-1.0, 1.0]) / dR  # d/dR of the two edges' shape functions
    h = np.array([0.5, 0.5])  # their values at the mid-radius
    Lc, Ls = np.zeros((3, 6)), np.zeros((3, 6))
    for i in range(2):
        U, V, W = 3 * i, 3 * i + 1, 3 * i + 2
        Lc[0, U], Lc[1, V] = d[i], d[i]
        Lc[2, U], Lc[2, W] = h[i] / Rm, m * h[i] / Rm
        Ls[0, W] = d[i]
        Ls[1, U], Ls[1, W] = -m * h[i] / Rm, -h[i] / Rm
        Ls[2, V] = -m * h[i] / Rm
    return Lc, Ls


def edge_map(model: ConeDEA, m: int) -> tuple[np.ndarray, list[str]]:
    """``T`` (3(n+1) x N_m): the amplitudes ``(U_j, V_j, W_j)`` of every edge from the order-m
    coordinates, and the coordinates' names. For m = 0 the coordinates are those of q."""
    n = model.n
    cols: list[tuple[str, list[tuple[int, float]]]] = []
    for j in range(1, n):
        cols += [(f"r[{j}]", [(3 * j, 1.0)]), (f"z[{j}]", [(3 * j + 1, 1.0)])]
        if m >= 1:
            cols.append((f"theta[{j}]", [(3 * j + 2, 1.0)]))
    if m == 0:
        cols.append((f"z[{n}]", [(3 * n + 1, 1.0)]))
    elif m == 1:  # the disc's lateral motion X and tilt beta [rad]
        cols += [("x_disc", [(3 * n, 1.0), (3 * n + 2, -1.0)]),
                 ("tilt", [(3 * n + 1, -model.params.r_i)])]
    T = np.zeros((3 * (n + 1), len(cols)))
    for c, (_, entries) in enumerate(cols):
        for row, value in entries:
            T[row, c] = value
    return T, [name for name, _ in cols]


def _edge_matrices(model: ConeDEA, q0: np.ndarray, V0: float, m: int):
    """Stiffness and mass over every edge amplitude ``(U_j, V_j, W_j)``, j = 0..n (membrane only),
    and ``g_r = dU/dr_n`` of the axisymmetric energy."""
    p, n = model.params, model.n
    r, z = model.nodes(q0)
    kappa = V0 * V0 * p.epsilon / (2.0 * p.t0**2)
    c_m = 2.0 * np.pi if m == 0 else np.pi
    K = np.zeros((3 * (n + 1), 3 * (n + 1)))
    M = np.zeros_like(K)
    g_rim = 0.0
    for e in range(n):
        dR = model.R[e + 1] - model.R[e]
        G = np.array([(r[e + 1] - r[e]) / dR, 0.0, (z[e + 1] - z[e]) / dR,
                      0.0, 0.5 * (r[e] + r[e + 1]) / (0.5 * model.Sig[e]), 0.0])
        _, grad, hess = density_derivatives(G, p.lambda_p, p.C10, p.C20, p.C30, kappa)
        Lc, Ls = _element_maps(model, e, m)
        k = Lc.T @ hess[np.ix_(COS, COS)] @ Lc
        if m >= 1:
            k += Ls.T @ hess[np.ix_(SIN, SIN)] @ Ls
        sl = slice(3 * e, 3 * e + 6)
        K[sl, sl] += model.Omega[e] * c_m / (2.0 * np.pi) * k
        if e == n - 1:
            g_rim = model.Omega[e] * float(grad[list(COS)] @ _element_maps(model, e, 0)[0][:, 3])
        ra, rb = model.R[e], model.R[e + 1]
        s = model.mu * np.pi * (ra - rb) / 6.0 * c_m / (2.0 * np.pi)
        block = s * np.array([[3 * ra + rb, ra + rb], [ra + rb, ra + 3 * rb]])
        for c in range(3):
            idx = [3 * e + c, 3 * e + 3 + c]
            M[np.ix_(idx, idx)] += block
    return K, M, g_rim


def highest_order(params) -> int:
    """The largest circumferential order a membrane model describes: the wavelength
    ``2 pi r_i / m`` at the disc's rim (the smallest radius) no shorter than the thickness ``t0``;
    beyond it bending, which a membrane has not, would govern."""
    return int(2.0 * np.pi * params.r_i / params.t0)


def check_order(m, params=None) -> int:
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 0:
        raise OrderError(f"circumferential order m = {m} must be an integer >= 0")
    if params is not None and m > highest_order(params):
        raise OrderError(f"circumferential order m = {m} violates m <= 2 pi r_i / t0 = {highest_order(params)} "
                         "(a shorter wavelength at the disc's rim than the membrane's thickness: bending, which "
                         "the membrane model has not, would govern)")
    return int(m)


def order_matrices(model: ConeDEA, q0: np.ndarray, V0: float, m: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Stiffness ``K``, mass ``M`` (dense, N_m x N_m) and coordinate names of order ``m`` about the
    axisymmetric equilibrium ``q0`` at the bias ``V0`` [V] (see the module docstring)."""
    m = check_order(m, model.params)
    p = model.params
    K_edges, M_edges, g_rim = _edge_matrices(model, q0, V0, m)
    T, names = edge_map(model, m)
    K, M = T.T @ K_edges @ T, T.T @ M_edges @ T
    if m == 0:
        K[-1, -1] += p.k_e
        M[-1, -1] += p.M_e
    elif m == 1:
        K[-1, -1] += -g_rim * p.r_i / 2.0
        M[-2, -2] += p.M_e
        M[-1, -1] += p.disc_inertia
    return K, M, names


def order_modes(model: ConeDEA, q0: np.ndarray, V0: float, m: int, count: int | None = None) -> Modes:
    """Undamped modes of circumferential order ``m`` (ascending), classified (module docstring);
    ``shapes`` are in the coordinates of :func:`edge_map` (for m = 0: those of q)."""
    K, M, names = order_matrices(model, q0, V0, m)
    if count is not None and int(count) < 1:
        raise ConedeaError(f"mode count = {count} must be >= 1")
    subset = None if count is None else [0, min(int(count), K.shape[0]) - 1]
    w2, phi = sla.eigh(K, M, subset_by_index=subset)
    if w2[0] <= 0.0:
        raise ConedeaError(f"the linearised plant of order m = {m} is unstable (omega^2 = {w2[0]:.3g} rad^2/s^2)")
    cols = np.arange(phi.shape[1])
    phi *= np.sign(phi[np.argmax(np.abs(phi), axis=0), cols])
    p, n = model.params, model.n
    T, _ = edge_map(model, m)
    edges = (T @ phi).reshape(n + 1, 3, -1)
    edges[n] = 0.0  # the rim moves with the disc: its motion counts as the disc's
    if m == 0:
        disc = p.M_e * phi[-1] ** 2
        tilt = np.zeros_like(disc)
    elif m == 1:
        disc = p.M_e * phi[-2] ** 2 + p.disc_inertia * phi[-1] ** 2
        tilt = p.disc_inertia * phi[-1] ** 2
    else:
        disc = tilt = np.zeros(phi.shape[1])
    # the membrane's motion normal to the profile against the rest (meridional and tangential)
    t = profile_tangents(model, q0)
    along = t[:, 0:1] * edges[:, 0] + t[:, 1:2] * edges[:, 1]
    rest = edges.copy()
    rest[:, 0], rest[:, 1] = t[:, 0:1] * along, t[:, 1:2] * along
    norm = (edges - rest).reshape(3 * (n + 1), -1)
    rest = rest.reshape(3 * (n + 1), -1)
    M_edges = _edge_matrices(model, q0, V0, m)[1]
    e_n = np.einsum("ik,ik->k", norm, M_edges @ norm)
    e_t = np.einsum("ik,ik->k", rest, M_edges @ rest)
    total = e_n + e_t
    frac = np.divide(e_n, total, out=np.zeros_like(total), where=total > 0)
    kinds = []
    for d, tl, s in zip(disc, tilt, frac):
        if d > 0.5:
            kinds.append(PUMPING if m == 0 else (ROCKING if tl > d - tl else LATERAL))
        else:
            kinds.append(TRANSVERSE if s > 0.5 else RADIAL)
    return Modes(np.sqrt(w2) / (2.0 * np.pi), phi, tuple(kinds), disc, frac)
