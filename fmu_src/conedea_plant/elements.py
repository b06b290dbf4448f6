r"""The per-element formulas of the cone DEA, each written once (Eqs. 1, 6, 8, 12, 14-16).

Every compiled caller (the band assembly of :mod:`conedea_plant.kernels`, the integrator's residual,
outputs and checks, the fused block, the streaming radiator) calls the scalar functions below, which
are inlined (``inline="always"``: no call in the compiled code); the NumPy paths (:mod:`model`,
:mod:`radiator`, :mod:`statics`, :mod:`periodic`) call the compiled array wrappers at the end of this
module, loops over the same scalar functions.

An element spans the edges ``a = (r_a, z_a)`` (outer) and ``b = (r_b, z_b)`` (inner); ``H = R_a - R_b``
and ``Sig = R_a + R_b`` are its reference (flat, pre-stretched) radii's difference and sum.

- Eq. 1 (misprint 1 of docs/model.md corrected): ``L = |b - a|``, ``lambda_1 = lambda_p L / H``,
  ``lambda_2 = lambda_p (r_a + r_b) / Sig``; :func:`element_stretches` also returns the unit tangent
  ``e = (b - a) / L`` that the stretch gradients need.
- Eq. 16 (Yeoh): ``I = l1^2 + l2^2 + (l1 l2)^-2``, ``Psi = C10 (I-3) + C20 (I-3)^2 + C30 (I-3)^3``;
  ``Psi_i = Psi' I_i`` and ``Psi_ij = Psi'' I_i I_j + Psi' I_ij`` with ``Psi' = C10 + 2 C20 (I-3) +
  3 C30 (I-3)^2``, ``Psi'' = 2 C20 + 6 C30 (I-3)``, ``I_1 = 2 l1 - 2 l1^-3 l2^-2``,
  ``I_11 = 2 + 6 l1^-4 l2^-2``, ``I_12 = 4 l1^-3 l2^-3`` (and 1 <-> 2).
- Eq. 6 (misprint 2 corrected): the lateral area ``S = pi (r_a + r_b) L`` and the capacitance
  ``C_e = cap_e (l1 l2)^2``, ``cap_e = eps Omega / t0^2``.
- True stresses: ``sigma_i = lambda_i Psi_i - eps E^2``, ``E = V lambda_1 lambda_2 / t0``; a membrane
  carries no compression: a stress <= 0 is a loss of tension (one message, :func:`tension_message`).
- The domain: every edge off the axis (``r_k > 0``) and every element running inwards
  (``r_k < r_{k-1}``).
- Eq. 12: the unit normal towards the listener ``n = (z_a - z_b, r_b - r_a) / L``; the element's
  normal acceleration is ``n . (acc_a + acc_b) / 2``.
- Eq. 14: the distances of the mid-point ``(rm, zm)`` from the receptor on the axis at ``h_r`` and from
  its image, ``d = sqrt(rm^2 + (h_r + zm)^2)``, ``d' = sqrt(rm^2 + (h_r - zm)^2)``; the sources of
  the on-axis pressure (Eqs. 11, 13) with their delays ``d / c0`` and gains ``rho0 S a / (4 pi d)``
  (:func:`source_list`), the rigid disc's exact piston pair optionally added.
- Eq. 15: ``SPL = 20 log10(p_rms / P_REF)``, ``p_rms = |p_hat| / sqrt 2`` for an amplitude.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: the reference sound pressure of Eq. 15 [Pa]
P_REF = 20e-6


# ----------------------------------------------------------------------------- Eq. 1
@njit(inline="always")
def element_stretches(ra, za, rb, zb, H, Sig, lam_p):
    """``(lambda_1, lambda_2, L, e_r, e_z)`` of the element from edge ``a`` to edge ``b`` (Eq. 1)."""
    dr = rb - ra
    dz = zb - za
    length = np.sqrt(dr * dr + dz * dz)
    return (lam_p / H) * length, (lam_p / Sig) * (ra + rb), length, dr / length, dz / length


# ----------------------------------------------------------------------------- Eq. 16
@njit(inline="always")
def yeoh_invariant(l1, l2):
    """``(I - 3, (l1 l2)^-2)`` of Eq. 16."""
    j = 1.0 / (l1 * l1 * l2 * l2)
    return l1 * l1 + l2 * l2 + j - 3.0, j


@njit(inline="always")
def yeoh_energy(l1, l2, C10, C20, C30):
    """``Psi(l1, l2)`` [Pa] (Eq. 16)."""
    x, _ = yeoh_invariant(l1, l2)
    return C10 * x + C20 * x * x + C30 * x * x * x


@njit(inline="always")
def yeoh_gradient(l1, l2, C10, C20, C30):
    """``(dPsi/dl1, dPsi/dl2)`` [Pa] (Eq. 16)."""
    x, j = yeoh_invariant(l1, l2)
    dpsi = C10 + 2.0 * C20 * x + 3.0 * C30 * x * x
    return dpsi * (2.0 * l1 - 2.0 * j / l1), dpsi * (2.0 * l2 - 2.0 * j / l2)


@njit(inline="always")
def yeoh_hessian(l1, l2, C10, C20, C30):
    """``(d2Psi/dl1^2, d2Psi/dl1 dl2, d2Psi/dl2^2)`` [Pa] (Eq. 16)."""
    x, j = yeoh_invariant(l1, l2)
    dpsi = C10 + 2.0 * C20 * x + 3.0 * C30 * x * x
    ddpsi = 2.0 * C20 + 6.0 * C30 * x
    i1 = 2.0 * l1 - 2.0 * j / l1
    i2 = 2.0 * l2 - 2.0 * j / l2
    return (ddpsi * i1 * i1 + dpsi * (2.0 + 6.0 * j / (l1 * l1)), ddpsi * i1 * i2 + dpsi * (4.0 * j / (l1 * l2)),
            ddpsi * i2 * i2 + dpsi * (2.0 + 6.0 * j / (l2 * l2)))


# ----------------------------------------------------------------------------- Eq. 6, stresses
@njit(inline="always")
def element_area(ra, rb, length):
    """The lateral area ``S = pi (r_a + r_b) L`` [m^2] of the frustum (Eq. 6)."""
    return np.pi * (ra + rb) * length


@njit(inline="always")
def element_capacitance(cap, l1, l2):
    """``C_e = cap_e (l1 l2)^2`` [F] (Eq. 6)."""
    return cap * (l1 * l2) ** 2


@njit(inline="always")
def electric_field(V, l1, l2, t0):
    """The field through an element [V/m]: ``V / t = V l1 l2 / t0`` (the incompressible thickness is
    ``t0 / (l1 l2)``); breakdown where it reaches the dielectric strength ``E_b``."""
    return V * l1 * l2 / t0


@njit(inline="always")
def true_stresses(l1, l2, V, C10, C20, C30, eps_over_t0_sq):
    """Meridian and circumferential true stresses [Pa], the Maxwell stress ``eps (V l1 l2 / t0)^2``
    included (``eps_over_t0_sq = eps / t0^2``)."""
    p1, p2 = yeoh_gradient(l1, l2, C10, C20, C30)
    maxwell = eps_over_t0_sq * (V * l1 * l2) ** 2
    return l1 * p1 - maxwell, l2 * p2 - maxwell


@njit(cache=True)
def least_stress(r, z, V, H, Sig, lam_p, C10, C20, C30, eps_over_t0_sq):
    """The smallest true stress over the elements of the edges ``r``, ``z`` (n + 1): ``(stress [Pa],
    element 1..n, direction 1 meridian | 2 circumferential)``; the meridian one first at a tie."""
    worst, element, direction = np.inf, 0, 0
    for e in range(H.shape[0]):
        l1, l2, _, _, _ = element_stretches(r[e], z[e], r[e + 1], z[e + 1], H[e], Sig[e], lam_p)
        s1, s2 = true_stresses(l1, l2, V, C10, C20, C30, eps_over_t0_sq)
        if s1 < worst:
            worst, element, direction = s1, e + 1, 1
        if s2 < worst:
            worst, element, direction = s2, e + 1, 2
    return worst, element, direction


DIRECTIONS = ("meridian", "circumferential")


def tension_message(direction: int, element: int, stress: float) -> str:
    """The one message of a lost tension (``direction`` 1 meridian, 2 circumferential)."""
    return (f"loss of tension: the {DIRECTIONS[int(direction) - 1]} stress of element {int(element)} "
            f"is {stress:.3g} Pa (a membrane needs > 0)")


# ----------------------------------------------------------------------------- the domain
@njit(inline="always")
def outside_domain(r_outer, r_inner):
    """True if an element's inner edge ``r_inner`` reached the axis or is not inside its outer edge
    ``r_outer`` (it folded over)."""
    return r_inner <= 0.0 or r_inner >= r_outer


@njit(cache=True)
def domain_code(r):
    """0 if the edges' radii ``r`` (n + 1) are in the model's domain, else the first element ``k``
    (1..n) whose inner edge reached the axis (``r_k <= 0``) or that folded over (``r_k >= r_{k-1}``);
    ``-1`` if a radius is not finite."""
    for k in range(r.shape[0]):
        if not np.isfinite(r[k]):
            return -1
    for k in range(1, r.shape[0]):
        if outside_domain(r[k - 1], r[k]):
            return k
    return 0


def domain_problem(r: np.ndarray, finite: bool = True) -> str | None:
    """Why edges with the radii ``r`` are outside the domain (``finite``: every coordinate is), or None."""
    r = np.ascontiguousarray(r, dtype=float)
    k = domain_code(r) if finite else -1
    if k < 0:
        return "a coordinate is not finite"
    if k == 0:
        return None
    if r[k] <= 0.0:
        return f"edge {k} reached the axis (r_{k} = {r[k]:.3e} m, bound r > 0)"
    return (f"element {k} folded over (its inner edge r_{k} = {r[k]:.4e} m is not inside "
            f"its outer edge r_{k-1} = {r[k-1]:.4e} m)")


# ----------------------------------------------------------------------------- Eq. 12
@njit(inline="always")
def element_normal(ra, za, rb, zb):
    """The unit normal ``(n_r, n_z)`` towards the listener (Eq. 12)."""
    dr = rb - ra
    dz = zb - za
    length = np.sqrt(dr * dr + dz * dz)
    return -dz / length, dr / length


@njit(inline="always")
def normal_acceleration(ra, za, rb, zb, ar_a, az_a, ar_b, az_b):
    """``n . (acc_a + acc_b) / 2`` [m/s^2]: the element's mean acceleration along its normal."""
    nr, nz = element_normal(ra, za, rb, zb)
    return 0.5 * (nr * (ar_a + ar_b) + nz * (az_a + az_b))


# ----------------------------------------------------------------------------- Eq. 14, 11, 13
@njit(inline="always")
def image_distances(rm, zm, h_r):
    """``(d, d')`` [m]: the mid-point's distances from the receptor and from its image (Eq. 14)."""
    return math.sqrt(rm * rm + (h_r + zm) ** 2), math.sqrt(rm * rm + (h_r - zm) ** 2)


@njit(inline="always")
def point_source_gain(rho0, S, d):
    """Pressure [Pa] per normal acceleration [m/s^2] of a baffled element at ``d``: ``rho0 S / (4 pi d)``."""
    return rho0 * S / (4.0 * math.pi * d)


@njit(cache=True)
def source_list(a, S, rm, zm, z_disc, v_disc, h_r, rho0, c0, disc, r_disc, dist, weight):
    """Distances [m] (delay ``dist / c0``) and contributions [Pa] of one sample of every source:
    per element the direct and the image source; with ``disc`` the rigid disc's piston pairs
    ``(rho0 c0 / 2) [u(t - h/c0) - u(t - sqrt(h^2 + r_disc^2)/c0)]``, ``u = -v_disc``,
    ``h = h_r +- z_disc``."""
    n = a.shape[0]
    for k in range(n):
        d1, d2 = image_distances(rm[k], zm[k], h_r)
        dist[2 * k] = d1
        dist[2 * k + 1] = d2
        weight[2 * k] = point_source_gain(rho0, S[k], d1) * a[k]
        weight[2 * k + 1] = point_source_gain(rho0, S[k], d2) * a[k]
    if disc:
        w = 0.5 * rho0 * c0 * -v_disc
        for side in range(2):
            h = h_r + z_disc if side == 0 else h_r - z_disc
            dist[2 * n + 2 * side] = h
            weight[2 * n + 2 * side] = w
            dist[2 * n + 2 * side + 1] = math.sqrt(h * h + r_disc * r_disc)
            weight[2 * n + 2 * side + 1] = -w


@njit(inline="always")
def ring_distances(rm, zm, h_r, sin_theta, cos_theta, cos_phi):
    """``(d, d')`` [m] of the ring point ``(rm cos phi, rm sin phi, zm)`` from the receptor at ``h_r``
    and the angle theta from the axis, ``(h_r sin theta, 0, -h_r cos theta)``, and from its image
    (:mod:`conedea_plant.directivity`; ``theta = 0``: :func:`image_distances`)."""
    base = h_r * h_r + rm * rm + zm * zm - 2.0 * h_r * rm * sin_theta * cos_phi
    cross = 2.0 * h_r * zm * cos_theta
    return math.sqrt(base + cross), math.sqrt(base - cross)


@njit(cache=True)
def ring_distance_table(rm, zm, h_r, theta, n_phi, d, d_img):
    """:func:`ring_distances` (len(rm), n_phi) at the azimuth midpoints ``phi_j = (j + 1/2) pi / n_phi``."""
    st, ct = math.sin(theta), math.cos(theta)
    for k in range(rm.shape[0]):
        for j in range(n_phi):
            d[k, j], d_img[k, j] = ring_distances(rm[k], zm[k], h_r, st, ct, math.cos((j + 0.5) * math.pi / n_phi))


@njit(cache=True)
def ring_source_list(a, S, rm, zm, h_r, sin_theta, cos_theta, rho0, n_phi, dist, weight):
    """The sources of the pressure off the axis: every element's ring as ``n_phi`` azimuth sources
    (midpoint rule on [0, pi]), direct and image, each of area ``S / n_phi``."""
    for k in range(a.shape[0]):
        for j in range(n_phi):
            d1, d2 = ring_distances(rm[k], zm[k], h_r, sin_theta, cos_theta, math.cos((j + 0.5) * math.pi / n_phi))
            i = 2 * (k * n_phi + j)
            dist[i] = d1
            dist[i + 1] = d2
            weight[i] = point_source_gain(rho0, S[k] / n_phi, d1) * a[k]
            weight[i + 1] = point_source_gain(rho0, S[k] / n_phi, d2) * a[k]


@njit(cache=True)
def disc_edge_sources(z_disc, h_r, sin_theta, cos_theta, r_disc, n_rim, dist, gain):
    """The rigid disc's radiation at the angle theta (:mod:`conedea_plant.directivity`, the edge-wave
    form): per side (direct disc at ``z_disc``, then the image at ``-z_disc``) ``1 + n_rim`` sources,
    their distances [m] and dimensionless gains ``g``, with ``int_disc e^{-jkd}/(4 pi d) dS =
    (1/2jk) sum g e^{-jk dist}`` and the time-domain pressure ``(rho0 c0 / 2) sum g u(t - dist/c0)``
    for the disc's normal velocity ``u``. ``dist``, ``gain``: (2 (1 + n_rim),), written in place."""
    x = h_r * sin_theta
    ratio = x / r_disc
    inside = ratio <= 1.0  # the receptor's foot on the disc: the direct wave arrives
    rr = ratio if inside else 1.0 / ratio
    sign = 1.0 if inside else -1.0
    for j in range(n_rim):
        beta = (j + 0.5) * math.pi / n_rim
        c = math.cos(beta)
        # the Poisson kernel's Fourier sum 1 + 2 sum_m (-rr)^m cos(m beta), m < n_rim (Chebyshev recurrence)
        total, power, cos_prev, cos_m = 1.0, 1.0, 1.0, c
        for _ in range(1, n_rim):
            power *= -rr
            total += 2.0 * power * cos_m
            cos_prev, cos_m = cos_m, 2.0 * c * cos_m - cos_prev
        w = 0.5 * (1.0 + sign * total) / n_rim
        for side in range(2):
            dz = h_r * cos_theta + z_disc if side == 0 else h_r * cos_theta - z_disc
            i = side * (n_rim + 1)
            # the direct wave; without it (gain 0) at the rim's mean distance, not at |dz| (which can be
            # shorter than any step: the receptor in the disc's plane)
            dist[i] = abs(dz) if inside else math.sqrt(dz * dz + x * x + r_disc * r_disc)
            gain[i] = 1.0 if inside else 0.0
            dist[i + 1 + j] = math.sqrt(dz * dz + x * x + r_disc * r_disc + 2.0 * r_disc * x * c)
            gain[i + 1 + j] = -w


def longest_sound_delay(r_o: float, h_r: float, l_e: float, c0: float) -> float:
    """A bound [s] on the delay of every source (Eq. 14): from the farthest point the membrane can
    reach, ``r <= r_o`` and ``|z| <= |l_e| + r_o``, to the receptor or its image."""
    return math.hypot(r_o, h_r + abs(l_e) + r_o) / c0


# ----------------------------------------------------------------------------- Eq. 15
def spl_of_rms(p_rms):
    """SPL [dB re P_REF] of an rms pressure [Pa] (Eq. 15); a zero pressure is -inf dB (no warning)."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(p_rms / P_REF)


def spl_of_amplitude(p_amplitude):
    """SPL [dB re P_REF] of harmonic pressure amplitudes [Pa] (Eq. 15, rms over a period)."""
    return spl_of_rms(np.abs(p_amplitude) / np.sqrt(2.0))


# ----------------------------------------------------------------------------- the band mat-vec
@njit(inline="always")
def band_matvec_into(ab, x, out):
    """``out = A x`` for ``A`` in (3, 3) band storage ``ab[3 + i - j, j] = A[i, j]``."""
    N = x.shape[0]
    for i in range(N):
        out[i] = 0.0
    for j in range(N):
        for i in range(max(0, j - 3), min(N, j + 4)):
            out[i] += ab[3 + i - j, j] * x[j]


# ----------------------------------------------------------------------------- array wrappers
@njit(cache=True)
def _element_fields(r, z, ar, az, H, Sig, lam_p):
    """Per element of m configurations (rows of ``r``, ``z``, (m, n+1)): the stretches, the length,
    the area, the mid-point, the normal and the normal acceleration of the rows of ``ar``, ``az``."""
    m, n = r.shape[0], r.shape[1] - 1
    out = np.empty((9, m, n))
    for i in range(m):
        for e in range(n):
            l1, l2, length, _, _ = element_stretches(r[i, e], z[i, e], r[i, e + 1], z[i, e + 1], H[e],
                                                     Sig[e], lam_p)
            nr, nz = element_normal(r[i, e], z[i, e], r[i, e + 1], z[i, e + 1])
            out[0, i, e], out[1, i, e], out[2, i, e] = l1, l2, length
            out[3, i, e] = element_area(r[i, e], r[i, e + 1], length)
            out[4, i, e] = 0.5 * (r[i, e] + r[i, e + 1])
            out[5, i, e] = 0.5 * (z[i, e] + z[i, e + 1])
            out[6, i, e], out[7, i, e] = nr, nz
            out[8, i, e] = normal_acceleration(r[i, e], z[i, e], r[i, e + 1], z[i, e + 1], ar[i, e],
                                               az[i, e], ar[i, e + 1], az[i, e + 1])
    return out


FIELDS = ("lambda_1", "lambda_2", "length", "area", "r_mid", "z_mid", "n_r", "n_z", "normal_acceleration")


def element_fields(r, z, H, Sig, lam_p, ar=None, az=None) -> dict[str, np.ndarray]:
    """:data:`FIELDS` of the elements of edges ``r``, ``z`` ((n + 1,) or (m, n + 1)), each of the
    leading shape with n columns; ``normal_acceleration`` from the edge accelerations ``ar``, ``az``
    (zero if not given)."""
    r = np.asarray(r, dtype=float)
    shape = r.shape[:-1] + (r.shape[-1] - 1,)
    r2 = np.ascontiguousarray(r.reshape(-1, r.shape[-1]))
    z2 = np.ascontiguousarray(np.asarray(z, dtype=float).reshape(r2.shape))
    ar2 = np.zeros_like(r2) if ar is None else np.ascontiguousarray(np.asarray(ar, dtype=float).reshape(r2.shape))
    az2 = np.zeros_like(r2) if az is None else np.ascontiguousarray(np.asarray(az, dtype=float).reshape(r2.shape))
    H = np.ascontiguousarray(np.broadcast_to(np.asarray(H, dtype=float), (shape[-1],)))
    Sig = np.ascontiguousarray(np.broadcast_to(np.asarray(Sig, dtype=float), (shape[-1],)))
    out = _element_fields(r2, z2, ar2, az2, H, Sig, float(lam_p))
    return {name: out[i].reshape(shape) for i, name in enumerate(FIELDS)}


@njit(cache=True)
def stretches(r, z, H, Sig, lam_p):
    """``(lambda_1, lambda_2)`` (n,) of every element of the edges ``r``, ``z`` (n + 1,) (Eq. 1;
    compiled: called at every communication step by the breakdown check)."""
    n = H.shape[0]
    l1 = np.empty(n)
    l2 = np.empty(n)
    for e in range(n):
        l1[e], l2[e], _, _, _ = element_stretches(r[e], z[e], r[e + 1], z[e + 1], H[e], Sig[e], lam_p)
    return l1, l2


@njit(cache=True)
def _stresses(r, z, V, H, Sig, lam_p, C10, C20, C30, eps_over_t0_sq):
    n = H.shape[0]
    s1 = np.empty(n)
    s2 = np.empty(n)
    for e in range(n):
        l1, l2, _, _, _ = element_stretches(r[e], z[e], r[e + 1], z[e + 1], H[e], Sig[e], lam_p)
        s1[e], s2[e] = true_stresses(l1, l2, V, C10, C20, C30, eps_over_t0_sq)
    return s1, s2


def stresses(r, z, V, H, Sig, lam_p, C10, C20, C30, eps_over_t0_sq) -> tuple[np.ndarray, np.ndarray]:
    """Meridian and circumferential true stresses [Pa] of every element (:func:`true_stresses`)."""
    return _stresses(np.ascontiguousarray(r, dtype=float), np.ascontiguousarray(z, dtype=float),
                     float(V), H, Sig, float(lam_p), float(C10), float(C20), float(C30),
                     float(eps_over_t0_sq))


@njit(cache=True)
def _yeoh_arrays(l1, l2, C10, C20, C30):
    m = l1.shape[0]
    out = np.empty((6, m))
    for e in range(m):
        out[0, e] = yeoh_energy(l1[e], l2[e], C10, C20, C30)
        out[1, e], out[2, e] = yeoh_gradient(l1[e], l2[e], C10, C20, C30)
        out[3, e], out[4, e], out[5, e] = yeoh_hessian(l1[e], l2[e], C10, C20, C30)
    return out


def yeoh(l1, l2, C10, C20, C30) -> np.ndarray:
    """``[Psi, Psi_1, Psi_2, Psi_11, Psi_12, Psi_22]`` (6, ...) at the stretches ``l1``, ``l2`` (Eq. 16)."""
    l1, l2 = np.broadcast_arrays(np.asarray(l1, dtype=float), np.asarray(l2, dtype=float))
    out = _yeoh_arrays(np.ascontiguousarray(l1.ravel()), np.ascontiguousarray(l2.ravel()),
                       float(C10), float(C20), float(C30))
    return out.reshape((6,) + l1.shape)


@njit(cache=True)
def _distances(rm, zm, h_r):
    d = np.empty(rm.shape[0])
    d_img = np.empty(rm.shape[0])
    for k in range(rm.shape[0]):
        d[k], d_img[k] = image_distances(rm[k], zm[k], h_r)
    return d, d_img


def distances(r_mid, z_mid, h_r) -> tuple[np.ndarray, np.ndarray]:
    """Direct and image distances [m] (Eq. 14) of mid-points of any (common) shape."""
    rm, zm = np.broadcast_arrays(np.asarray(r_mid, dtype=float), np.asarray(z_mid, dtype=float))
    d, d_img = _distances(np.ascontiguousarray(rm.ravel()), np.ascontiguousarray(zm.ravel()), float(h_r))
    return d.reshape(rm.shape), d_img.reshape(rm.shape)
