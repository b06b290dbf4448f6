r"""Air loading: the radiation impedance between the elements (fully coupled acoustics, issue 15).

The radiator (Eqs. 11-14, :mod:`conedea_plant.radiator`) evaluates the Rayleigh integral with an
image source at the receptor. Applied on the membrane itself it gives the pressure the motion
makes on the membrane's front face, and so the force of the air on the membrane.

**Surfaces.** Every radiating surface is a conical frustum (a straight segment of the meridian,
``x(s) = P + s U``, ``s in [0, 1]``, ``x = (r, z)``, length ``L = |U|``, area ``dS = L r(s) ds dphi``)
moving with the uniform normal velocity ``v_k`` of the radiator (the mean of its edges along
``n_k``, Eq. 12; the disc, when its radiation is on, is one more flat segment ``(r_i, z_n) -> (0, z_n)``
with velocity ``-zdot_n``). The pressure of Eq. 13 in ``e^{j w t}`` form on a point ``x`` is

    p(x) = j w rho0 sum_l v_l int_l G(x, y) dS_y,   G = e^{-jkd}/(4 pi d) + e^{-jkd'}/(4 pi d')

with ``d = |x - y|``, ``d' = |x - y*|`` (``y*`` mirrored in the baffle ``z = 0``), ``k = w/c0``.

**Impedance matrix.** The force on element ``k`` is ``-n_k int_k p dS``; its virtual work with the
radiator's normal map ``v = A qdot`` (:func:`radiator.normal_projection`) gives the generalised force
``-A^T Z A qdot`` with the (symmetric) radiation impedance matrix [N s/m]

    Z_kl(w) = j w rho0 D_kl(w),    D_kl(w) = int_k int_l G(x, y) dS_x dS_y   [m^3]

and in the linear analysis (``dq = Re(dq_hat e^{jwt})``)

    K - w^2 (M + M_a(w)) + j w (B + R_a(w)),   M_a = rho0 A^T Re(D) A,   R_a = -w rho0 A^T Im(D) A.

The power ``(1/2) Re(v^H Z v) >= 0`` is what the far field carries away (``Im D <= 0``).
Limits: ``w -> 0``: ``M_a(0) = rho0 A^T D(0) A`` (the added mass, frequency independent); a flat
disc of radius ``a`` in uniform motion (``d = d'``, ``G = e^{-jkd}/(2 pi d)``) has the baffled piston's

    Z = rho0 c0 S [1 - 2 J1(2ka)/(2ka) + j 2 H1(2ka)/(2ka)],   Z/(j w) -> 8 rho0 a^3 / 3   (w -> 0)

(``H1`` the Struve function), the references of the tests.

**Quadrature.** ``D = D0 + D1(w)`` with the static singular part ``G0 = 1/(4 pi d) + 1/(4 pi d')`` and
the bounded remainder ``G1 = G - G0`` (``(e^{-jkd} - 1)/(4 pi d) -> -jk/(4 pi)``).

*Static part* (once per geometry). The receiving element is cut into sub-rings at the nodes of an
``n_s``-point Gauss rule in a smoothed variable (``s = 3u^2 - 2u^3``, which tames the ``s ln s`` of the
potential at an element's ends). The ring of element ``l`` seen from a sub-ring point ``x``:

    int_0^{2pi} dphi / (4 pi d) = K(m) / (pi sqrt(Dp)),   Dp = (r_x + r_y)^2 + (z_x - z_y)^2,
    m = 4 r_x r_y / Dp,   1 - m = rho^2 / Dp   (rho: the meridian distance |x - y|)

and ``K(m) = Q(1-m) ln(1/(1-m)) + P(1-m)`` exactly, with ``Q(m1) = K(m1)/pi`` and ``P`` analytic in
``m1`` (the logarithmic singularity of a ring on itself, in closed form). Along the source segment
``y = C + x H`` (``x in [-1, 1]``) ``rho^2 = |H|^2 ((x - x0)^2 + eta^2)``, so the integral over ``x`` is
split into smooth parts (Gauss-Legendre) and ``int g(x) ln((x - x0)^2 + eta^2) dx``, integrated by
product weights that are exact for polynomials ``g`` of degree ``< n_t`` (moments by the recurrence
of :func:`_log_moments`). This is used where ``x`` lies within a half-length of the segment (self,
neighbour and image terms, the frame corner); farther away the plain Gauss rule is exact to
round-off (the log's singularity lies outside its Bernstein ellipse).

*Dynamic part* (per frequency): ``G1`` is bounded, so Gauss rules in ``s`` and ``t`` (some 64 sub-rings
in all, 4 to 16 a segment) and a Gauss rule in ``phi in [0, pi]`` (both rings' symmetry: ``2 int_0^pi``)
suffice. Its ring-ring kernel has a ``rho^2 ln rho`` kink where the rings meet, so the error falls as
about the third power of the sub-ring count (a one-ring piston at ka = 3: 6e-5 with 16 sub-rings;
eight rings: 1e-6; tests/test_air_loading.py).

The added mass is the limit ``rho0 A^T D0 A``; it is frequency independent and makes the mass matrix
dense (a time-domain integrator needs a dense solve; see :func:`added_mass`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg as sla
from scipy.special import ellipk, ellipkm1, j1, struve

from .errors import ConedeaError
from .model import ConeDEA
from .elements import element_area
from .radiator import normal_projection


class AirLoadingError(ConedeaError, ValueError):
    """A bad argument of the air-loading computation (quadrature orders, frequencies, segments)."""


# ---------------------------------------------------------------------------- references
def piston_impedance(omega, radius: float, rho0: float, c0: float) -> np.ndarray:
    """The baffled rigid piston's radiation impedance [N s/m] (one side), ``e^{j w t}`` convention."""
    x = 2.0 * np.asarray(omega, dtype=float) / c0 * radius
    S = np.pi * radius ** 2
    return rho0 * c0 * S * (1.0 - 2.0 * j1(x) / x + 2j * struve(1, x) / x)


def piston_added_mass(radius: float, rho0: float) -> float:
    """``8 rho0 a^3 / 3`` [kg]: the low-frequency limit of ``Im Z / w`` of a baffled piston."""
    return 8.0 * rho0 * radius ** 3 / 3.0


# ---------------------------------------------------------------------------- quadrature rules
@lru_cache(maxsize=32)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1]."""
    return np.polynomial.legendre.leggauss(n)


@lru_cache(maxsize=32)
def _smoothed_gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights on [0, 1] of Gauss-Legendre in ``u`` with ``s = 3u^2 - 2u^3``."""
    x, w = _gauss(n)
    u, wu = 0.5 * (x + 1.0), 0.5 * w
    return 3 * u ** 2 - 2 * u ** 3, wu * 6 * u * (1 - u)


def _log_moments(x0: np.ndarray, eta: np.ndarray, count: int) -> np.ndarray:
    """``mu_j = int_{-1}^{1} x^j ln((x - x0)^2 + eta^2) dx``, j < count, for arrays ``x0``, ``eta`` (p,).

    With ``tau = x - x0`` on ``[a, b] = [-1 - x0, 1 - x0]``: ``nu_i = int tau^i ln(tau^2 + eta^2)`` by
    parts, ``nu_i = [tau^{i+1} ln(tau^2 + eta^2)]/(i+1) - 2/(i+1) I_{i+2}``, ``I_m = int tau^m/(tau^2 +
    eta^2)`` from ``I_m = p_{m-2} - J_{m-2}``, ``J_m = eta^2 I_m`` (``J_0 = eta (atan(b/eta) - atan(a/eta))``,
    ``J_1 = eta^2/2 ln((b^2+eta^2)/(a^2+eta^2))``), then ``x^j = sum_i C(j,i) x0^{j-i} tau^i``.
    """
    a, b = -1.0 - x0, 1.0 - x0
    e2 = eta ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        J0 = np.where(eta > 0, eta * (np.arctan2(b, eta) - np.arctan2(a, eta)), 0.0)
        J1 = np.where(eta > 0, 0.5 * e2 * np.log((b * b + e2) / (a * a + e2)), 0.0)

        def boundary(tau, i):
            q = tau * tau + e2
            return np.where(q > 0, tau ** (i + 1) * np.log(np.where(q > 0, q, 1.0)), 0.0)

    def power_integral(k):  # p_k = int tau^k
        return (b ** (k + 1) - a ** (k + 1)) / (k + 1)

    J = [J0, J1]
    I = {}
    for m in range(2, count + 2):
        I[m] = power_integral(m - 2) - J[m - 2]
        J.append(e2 * I[m])
    nu = [(boundary(b, i) - boundary(a, i)) / (i + 1) - 2.0 / (i + 1) * I[i + 2] for i in range(count)]
    mu = np.zeros((count,) + np.shape(x0))
    binom = np.ones(1)
    for j in range(count):
        if j > 0:
            binom = np.concatenate([[1.0], binom[:-1] + binom[1:], [1.0]])
        mu[j] = sum(binom[i] * x0 ** (j - i) * nu[i] for i in range(j + 1))
    return mu


@lru_cache(maxsize=32)
def _vandermonde_inverse_t(n: int) -> np.ndarray:
    """``(V^T)^-1``-free solve helper: ``V[j, i] = x_i^j`` at the Gauss nodes (n x n)."""
    x, _ = _gauss(n)
    return np.vander(x, n, increasing=True).T


def _log_weights(x0: np.ndarray, eta: np.ndarray, n: int) -> np.ndarray:
    """Product weights (p, n): ``sum_i W_i g(x_i) = int_{-1}^1 g ln((x-x0)^2 + eta^2)`` for deg g < n."""
    V = _vandermonde_inverse_t(n)
    mu = _log_moments(x0, eta, n)  # (n, p)
    return np.linalg.solve(V, mu).T


# ---------------------------------------------------------------------------- segments
@dataclass(frozen=True)
class Segments:
    """Straight meridian segments from ``(ra, za)`` to ``(rb, zb)`` (each (M,)), radii >= 0, z >= 0 or not."""

    ra: np.ndarray
    za: np.ndarray
    rb: np.ndarray
    zb: np.ndarray

    @classmethod
    def polyline(cls, r, z) -> "Segments":
        r, z = np.asarray(r, dtype=float), np.asarray(z, dtype=float)
        return cls(r[:-1], z[:-1], r[1:], z[1:])

    @property
    def size(self) -> int:
        return self.ra.size

    @property
    def length(self) -> np.ndarray:
        return np.hypot(self.rb - self.ra, self.zb - self.za)

    @property
    def area(self) -> np.ndarray:
        return element_area(self.ra, self.rb, self.length)  # Eq. 6

    def points(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M, len(s)) meridian points at the parameters ``s`` in [0, 1]."""
        return (self.ra[:, None] + np.outer(self.rb - self.ra, s), self.za[:, None] + np.outer(self.zb - self.za, s))

    def mirrored(self) -> "Segments":
        return Segments(self.ra, -self.za, self.rb, -self.zb)


def _static_block(seg: Segments, src: Segments, ns: int, nt: int) -> np.ndarray:
    """``int_k int_l dS dS / (4 pi |x - y|)`` (M x M) for receivers on ``seg`` and sources on ``src``."""
    M = seg.size
    s, ws = _smoothed_gauss(ns)
    xr, xz = seg.points(s)  # (M, ns)
    wr = 2 * np.pi * seg.length[:, None] * xr * ws  # receiver ring weights (M, ns)
    xg, wg = _gauss(nt)
    tr = 0.5 * (src.ra + src.rb)[:, None] + 0.5 * np.outer(src.rb - src.ra, xg)  # (M, nt)
    tz = 0.5 * (src.za + src.zb)[:, None] + 0.5 * np.outer(src.zb - src.za, xg)
    Ls = src.length
    # f(x) dx: L r_y / (pi sqrt(Dp)) dt with dt = dx/2
    R, Z = xr.reshape(-1)[:, None, None], xz.reshape(-1)[:, None, None]  # (P, 1, 1)
    Dp = (R + tr[None]) ** 2 + (Z - tz[None]) ** 2  # (P, M, nt)
    rho2 = (R - tr[None]) ** 2 + (Z - tz[None]) ** 2
    f = 0.5 * Ls[None, :, None] * tr[None] / (np.pi * np.sqrt(Dp))
    m1 = rho2 / Dp
    # near test: the receiver within a half-length of the segment (projection parameter x0, offset eta)
    Hr, Hz = 0.5 * (src.rb - src.ra), 0.5 * (src.zb - src.za)
    H2 = Hr ** 2 + Hz ** 2
    Cr, Cz = 0.5 * (src.ra + src.rb), 0.5 * (src.za + src.zb)
    dr, dz = R[:, :, 0] - Cr[None], Z[:, :, 0] - Cz[None]  # (P, M)
    x0 = (dr * Hr + dz * Hz) / H2
    eta2 = np.maximum((dr ** 2 + dz ** 2) / H2 - x0 ** 2, 0.0)
    outside = np.maximum(np.abs(x0) - 1.0, 0.0)
    near = outside ** 2 + eta2 < 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        K = ellipkm1(m1)  # K(m) with m = 1 - m1, accurate for small m1
        val = np.einsum("pmt,t->pm", f * K, wg)
    if np.any(near):
        p_idx, m_idx = np.nonzero(near)
        m1n, fn, Dn = m1[p_idx, m_idx], f[p_idx, m_idx], Dp[p_idx, m_idx]
        Q = ellipk(m1n) / np.pi
        with np.errstate(divide="ignore"):
            lninv = np.log(Dn) - np.log(H2[m_idx])[:, None] - np.log((xg[None] - x0[p_idx, m_idx, None]) ** 2
                                                                  + eta2[p_idx, m_idx, None])
        Pm = np.where(m1n > 0, ellipkm1(np.where(m1n > 0, m1n, 1.0)) - Q * np.where(m1n > 0, lninv, 0.0), np.log(4.0))
        smooth = fn * (Pm + Q * (np.log(Dn) - np.log(H2[m_idx])[:, None]))
        W = _log_weights(x0[p_idx, m_idx], np.sqrt(eta2[p_idx, m_idx]), nt)  # (p, nt)
        val[p_idx, m_idx] = smooth @ wg - np.einsum("pt,pt->p", fn * Q, W)
    return (wr.reshape(-1, 1) * val).reshape(M, ns, M).sum(axis=1)


def static_matrix(seg: Segments, image: bool = True, ns: int = 16, nt: int = 11) -> np.ndarray:
    """``D0`` (M x M) [m^3]: ``int_k int_l (1/(4 pi d) + 1/(4 pi d')) dS dS`` (symmetrised)."""
    if ns < 2 or nt < 2 or nt > 20:
        raise AirLoadingError(f"quadrature orders ns = {ns} >= 2 and 2 <= nt = {nt} <= 20 are required")
    D = _static_block(seg, seg, ns, nt)
    if image:
        D = D + _static_block(seg, seg.mirrored(), ns, nt)
    return 0.5 * (D + D.T)


def dynamic_matrix(seg: Segments, omega: np.ndarray, c0: float, image: bool = True, ns: int | None = None,
                   nphi: int = 24) -> np.ndarray:
    """``D1(w)`` (F, M, M) [m^3]: ``int int (e^{-jkd} - 1)/(4 pi d) (+ image) dS dS`` (bounded kernel)."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    M = seg.size
    ns = int(ns or max(4, min(16, -(-64 // M))))  # sub-rings per segment: some 64 in all, 4 to 16 each
    xg, wg = _gauss(ns)
    s, ws = 0.5 * (xg + 1), 0.5 * wg
    pr, pz = seg.points(s)
    w = (2 * np.pi * seg.length[:, None] * pr * ws).reshape(-1)  # (P,)
    pr, pz = pr.reshape(-1), pz.reshape(-1)
    xp, wp = _gauss(nphi)
    phi, wphi = 0.5 * np.pi * (xp + 1), 0.5 * np.pi * wp
    # ring of y seen from x: (1/(4 pi)) 2 int_0^pi (e^{-jkd} - 1)/d dphi, times the ring area of y
    cos = np.cos(phi)
    dists = []
    for sign in ((1.0, -1.0) if image else (1.0,)):
        dz = pz[:, None] - sign * pz[None, :]
        d2 = pr[:, None] ** 2 + pr[None, :] ** 2 + dz ** 2
        d = np.sqrt(np.maximum(d2[..., None] - 2 * np.outer(pr, pr)[..., None] * cos, 0.0))
        dists.append(np.maximum(d, 1e-300))
    d = np.stack(dists)  # (kernels, P, P, nphi)
    scale = (w[:, None] * w[None, :]) * (2.0 / (4 * np.pi) / (2 * np.pi))  # ring areas, (1/2pi) 2 int_0^pi
    out = np.empty((omega.size, M, M), dtype=complex)
    for i, wi in enumerate(omega):
        kd = (wi / c0) * d
        # (e^{-jkd} - 1)/d with cos(kd) - 1 = -2 sin^2(kd/2) (no cancellation as kd -> 0)
        re = (-2.0 * np.sin(0.5 * kd) ** 2 / d).sum(axis=0) @ wphi
        im = (-np.sin(kd) / d).sum(axis=0) @ wphi
        out[i] = ((re + 1j * im) * scale).reshape(M, ns, M, ns).sum(axis=(1, 3))
    return 0.5 * (out + np.transpose(out, (0, 2, 1)))


def impedance_sum(seg: Segments, omega, rho0: float, c0: float, image: bool = True) -> np.ndarray:
    """``Z(w)`` (F, M, M) [N s/m] = ``j w rho0 (D0 + D1(w))`` of the segments."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    D = static_matrix(seg, image)[None] + dynamic_matrix(seg, omega, c0, image)
    return 1j * omega[:, None, None] * rho0 * D


def _chebyshev_nodes(count: int, top: float) -> np.ndarray:
    return 0.5 * top * (1.0 - np.cos(np.pi * (np.arange(count) + 0.5) / count))


def _barycentric(nodes: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Interpolate ``values`` (len(nodes), ...) at ``x`` through Chebyshev points of the first kind."""
    count = nodes.size
    j = np.arange(count)
    wts = (-1.0) ** j * np.sin(np.pi * (j + 0.5) / count)
    diff = x[:, None] - nodes[None, :]
    exact = diff == 0
    diff[exact] = 1.0
    c = wts[None, :] / diff
    c[np.any(exact, axis=1)] = exact[np.any(exact, axis=1)].astype(float)
    c /= c.sum(axis=1, keepdims=True)
    return np.tensordot(c, values, axes=(1, 0))


#: above this many frequencies ``D1(w)`` is interpolated through Chebyshev points in ``w`` (it is an
#: entire function of ``w``; the node count follows ``k_max d_max``, see :meth:`AirLoad.dynamic`)
DIRECT_FREQUENCIES = 48


@dataclass(frozen=True)
class AirLoad:
    """The air on the membrane's (and the disc's) front face at one configuration of the plant.

    ``projection`` (M x N) maps coordinate rates to the surfaces' normal velocities (the radiator's
    ``A`` for the n elements, then ``-e_n`` for the disc); ``static`` is ``D0`` (M x M) [m^3].
    """

    segments: Segments
    projection: np.ndarray
    static: np.ndarray
    rho0: float
    c0: float

    def added_mass(self) -> np.ndarray:
        """``M_a(0) = rho0 A^T D0 A`` (N x N) [kg]: the low-frequency (added-mass) limit."""
        A = self.projection
        return self.rho0 * A.T @ self.static @ A

    def dynamic(self, omega) -> np.ndarray:
        """``D1(w)`` (F, M, M): direct up to :data:`DIRECT_FREQUENCIES` frequencies, else Chebyshev
        interpolation on ``[0, max w]`` with ``k_max d_max + 24`` nodes (its error is tested)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if omega.size <= DIRECT_FREQUENCIES:
            return dynamic_matrix(self.segments, omega, self.c0)
        top = float(np.max(omega))
        span = 2.0 * float(np.max(np.hypot(self.segments.ra, self.segments.za)))
        count = int(np.ceil(top / self.c0 * span)) + 24
        nodes = _chebyshev_nodes(count, top)
        return _barycentric(nodes, dynamic_matrix(self.segments, nodes, self.c0), omega)

    def dynamic_stiffness(self, omega) -> np.ndarray:
        """``j w A^T Z(w) A = -w^2 rho0 A^T D(w) A`` (F, N, N): what the air adds to ``K - w^2 M + j w B``."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        D = self.static[None] + self.dynamic(omega)
        A = self.projection
        DA = (A.T @ D.real @ A) + 1j * (A.T @ D.imag @ A)
        return -(omega ** 2)[:, None, None] * self.rho0 * DA

    def mass_and_resistance(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """``M_a(w) = rho0 A^T Re D A`` [kg] and ``R_a(w) = -w rho0 A^T Im D A`` [kg/s], each (F, N, N)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        D = self.static[None] + self.dynamic(omega)
        A = self.projection
        return self.rho0 * (A.T @ D.real @ A), -omega[:, None, None] * self.rho0 * (A.T @ D.imag @ A)


def air_load(model: ConeDEA, q: np.ndarray, ns: int = 16, nt: int = 11) -> AirLoad:
    """The air load about the configuration ``q``: the membrane's n elements and the disc."""
    p = model.params
    r, z = model.nodes(q)
    r_all, z_all = np.append(r, 0.0), np.append(z, z[-1])  # the disc: (r_i, z_n) -> (0, z_n)
    seg = Segments.polyline(r_all, z_all)
    A = np.zeros((model.n + 1, model.N))
    A[: model.n] = normal_projection(model, q)
    A[model.n, model.disc] = -1.0  # the disc's normal (towards the listener) is -z
    return AirLoad(seg, A, static_matrix(seg, True, ns, nt), float(p.rho0), float(p.c0))


def modes_in_air(lin: "LinearModel", air: AirLoad, count: int | None = None, fmax: float | None = None,
                 rtol: float = 1e-10, max_iter: int = 50) -> "Modes":
    """The natural frequencies in air: ``K phi = w^2 (M + M_a(w)) phi`` for each mode at its own
    frequency (the radiation resistance, a damping, left out as Eq. 19 leaves out ``B``).

    Start from the added-mass problem ``M + M_a(0)``; then for every mode ``i`` the fixed point
    ``w_i <- i-th eigenvalue of (K, M + M_a(w_i))`` (all modes at once per sweep; ``M_a`` changes
    slowly with ``w``, so a few sweeps reach ``rtol``). Shapes are normalised with ``M + M_a(w_i)``.
    With ``fmax`` [Hz] only the modes below it (the added-mass limit bounds their number: ``M_a(w)``
    falls with ``w``, as the piston's reactance ``X1(2ka)/w`` does).
    """
    from .linear import _classified

    model = lin.model
    K, M = lin.stiffness.toarray(), lin.mass.toarray()
    top = model.N if count is None else min(int(count), model.N)
    if fmax is not None:
        below = sla.eigh(K, M + air.added_mass(), eigvals_only=True, subset_by_value=[-np.inf, (2 * np.pi * fmax) ** 2])
        top = max(1, min(top, below.size))
    w2, phi = sla.eigh(K, M + air.added_mass(), subset_by_index=[0, top - 1])
    if w2[0] <= 0.0:
        raise AirLoadingError(f"the linearised plant in air is unstable (omega^2 = {w2[0]:.3g} rad^2/s^2)")
    for _ in range(max_iter):
        Ma, _ = air.mass_and_resistance(np.sqrt(w2))
        new = np.empty_like(w2)
        for i in range(top):
            val, vec = sla.eigh(K, M + Ma[i], subset_by_index=[i, i])
            new[i], phi[:, i] = val[0], vec[:, 0]
        done = np.max(np.abs(new - w2) / w2) <= rtol
        w2 = new
        if done:
            break
    else:
        raise AirLoadingError(f"the frequencies in air did not settle to rtol = {rtol:g} in {max_iter} sweeps")
    if fmax is not None:
        keep = np.sqrt(w2) / (2 * np.pi) < fmax
        w2, phi = w2[keep], phi[:, keep]
    return _classified(lin, w2, phi)
