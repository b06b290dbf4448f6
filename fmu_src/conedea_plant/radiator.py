r"""On-axis radiated pressure: the discretised Rayleigh integral with an image source (Eqs. 11-15).

Membrane elements (Eqs. 11-14, with the conventions of docs/model.md): element ``k`` has the
lateral area ``S_k`` (Eq. 6), the mid-point ``(rm_k, zm_k)`` = mean of its edges, the unit normal
``n_k = [z_{k-1} - z_k, r_k - r_{k-1}] / L_k`` (Eq. 12; it points towards the listener, ``-z`` for a
flat membrane) and the normal acceleration ``a_k = n_k . (a_{k-1} + a_k)/2`` (the mean of its edge
accelerations). The receptor is on the axis at ``h_r`` in front of the baffle (``z = -h_r``), so

    d_k = sqrt(rm_k^2 + (h_r + zm_k)^2),   d'_k = sqrt(rm_k^2 + (h_r - zm_k)^2)       (Eq. 14)
    p(t) = rho0 sum_k S_k [ a_k(t - d_k/c0) / (4 pi d_k) + a_k(t - d'_k/c0) / (4 pi d'_k) ]   (Eq. 11, 13)

Harmonic motion about the equilibrium geometry, ``dq(t) = Re(dq_hat e^{j w t})``:

    p_hat(w) = -w^2 rho0 sum_k S_k G_k(w) (A dq_hat)_k,   G_k = e^{-j w d_k/c0}/(4 pi d_k) + e^{-j w d'_k/c0}/(4 pi d'_k)

with ``A`` (n x N) the map from coordinate accelerations to element normal accelerations.

The disc (optional, off by default; Eq. 11 sums over the membrane only) is a rigid flat piston of
radius ``r_i`` at ``z_n`` with normal ``-z``: its exact on-axis integral ``int e^{-jkd}/(4 pi d) dS``
over a disc at axial distance ``h`` is ``(e^{-jkh} - e^{-jk sqrt(h^2 + r_i^2)}) / (2 j k)``, applied to
the direct (``h = h_r + z_n``) and image (``h = h_r - z_n``) disc. In the time domain this is
``(rho0 c0 / 2) [u(t - h/c0) - u(t - sqrt(h^2 + r_i^2)/c0)]`` per disc, ``u = -zdot_n``.

SPL (Eq. 15): ``20 log10(p_rms / 20 uPa)``; for a harmonic amplitude ``|p_hat|``, ``p_rms = |p_hat|/sqrt 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from . import elements
from .elements import P_REF  # noqa: F401  (Eq. 15, re-exported)
from .model import ConeDEA
from .options import OptionError


@dataclass(frozen=True)
class RadiatorGeometry:
    """Per-element quantities of the radiator at one configuration."""

    area: np.ndarray  # S_k [m^2]
    r_mid: np.ndarray  # rm_k [m]
    z_mid: np.ndarray  # zm_k [m]
    normal: np.ndarray  # (n, 2) unit normals (n_r, n_z), towards the listener
    z_disc: float  # [m]


def _fields(model: ConeDEA, r, z, ar=None, az=None) -> dict[str, np.ndarray]:
    """Element quantities (Eqs. 6, 12) from edge coordinates (..., n+1) (:mod:`conedea_plant.elements`)."""
    return elements.element_fields(r, z, model.H, model.Sig, model.params.lambda_p, ar, az)


def radiator_geometry(model: ConeDEA, q: np.ndarray) -> RadiatorGeometry:
    r, z = model.nodes(q)
    f = _fields(model, r, z)
    normal = np.column_stack([f["n_r"], f["n_z"]])  # Eq. 12
    return RadiatorGeometry(f["area"], f["r_mid"], f["z_mid"], normal, float(z[-1]))


@dataclass(frozen=True)
class ElementHistory:
    """The radiator's inputs along a motion, each (m, n): what the DEA hands to the radiator."""

    area: np.ndarray  # S_k [m^2]
    r_mid: np.ndarray  # [m]
    z_mid: np.ndarray  # [m]
    normal_acceleration: np.ndarray  # a_k [m/s^2], towards the listener
    z_disc: np.ndarray  # (m,) [m]


def element_histories(model: ConeDEA, Q: np.ndarray, Qddot: np.ndarray) -> ElementHistory:
    """Per-element radiator inputs for m states ``Q`` and accelerations ``Qddot`` (m, N), with the
    geometry of each state (the same formulas as :func:`radiator_geometry`, vectorised)."""
    r, z = model.nodes_many(Q)
    ar, az = model.nodes_many(Qddot, fixed=False)
    f = _fields(model, r, z, ar, az)
    return ElementHistory(f["area"], f["r_mid"], f["z_mid"], f["normal_acceleration"], z[:, -1])


def normal_projection(model: ConeDEA, q: np.ndarray) -> np.ndarray:
    """``A`` (n x N): element normal accelerations ``a = A qddot`` (mean of the edges along n_k)."""
    geo = radiator_geometry(model, q)
    A = np.zeros((model.n, model.N))
    for e in range(model.n):
        for i, c in enumerate((0, 1, 0, 1)):
            g = model.dof[e, i]
            if g >= 0:
                A[e, g] += 0.5 * geo.normal[e, c]
    return A


def distances(geo: RadiatorGeometry, h_r: float) -> tuple[np.ndarray, np.ndarray]:
    """Direct and image distances ``d_k``, ``d'_k`` [m] (Eq. 14)."""
    return elements.distances(geo.r_mid, geo.z_mid, h_r)


def disc_kernel(omega: np.ndarray, h: float, radius: float, c0: float) -> np.ndarray:
    """``int e^{-jkd}/(4 pi d) dS`` over a flat disc at axial distance ``h`` [m^-1 * m^2 = m]."""
    k = np.asarray(omega, dtype=float) / c0
    rim = np.hypot(h, radius)
    out = np.empty(k.shape, dtype=complex)
    small = np.abs(k) * rim < 1e-6
    ks = k[~small]
    out[~small] = (np.exp(-1j * ks * h) - np.exp(-1j * ks * rim)) / (2j * ks)
    out[small] = 0.5 * (rim - h)  # the k -> 0 limit
    return out


#: radiator levels, cheapest last: per-element retarded times (Eqs. 11-14), or one common far-field
#: delay for every source, ``p = rho0 e^{-j w h_r/c0} / (2 pi h_r) sum_k S_k a_k`` (a baffled point
#: source at the origin: what an engineer uses when the speaker is small against h_r and lambda)
LEVELS = ("retarded", "far-field")


def element_transfer(geo: RadiatorGeometry, omega: np.ndarray, h_r: float, rho0: float, c0: float,
                     level: str = "retarded") -> np.ndarray:
    """``T`` (len(omega) x n): pressure [Pa] per unit harmonic normal acceleration [m/s^2] of each
    element, ``rho0 S_k G_k(w)`` with the direct and image retarded Green functions (Eqs. 11, 13)."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if level == "far-field":
        return rho0 * np.outer(np.exp(-1j * omega * h_r / c0) / (2 * np.pi * h_r), geo.area)
    if level != "retarded":
        raise OptionError(f"unknown radiator level '{level}' (choose {', '.join(LEVELS)})")
    d, d_img = distances(geo, h_r)
    G = (np.exp(-1j * np.outer(omega, d) / c0) / (4 * np.pi * d)
         + np.exp(-1j * np.outer(omega, d_img) / c0) / (4 * np.pi * d_img))
    return rho0 * G * geo.area


def pressure_kernel(model: ConeDEA, q: np.ndarray, omega: np.ndarray, disc: bool = False,
                    level: str = "retarded") -> np.ndarray:
    """``P`` (len(omega) x N) with ``p_hat(w) = P(w) @ dq_hat(w)`` [Pa/m] about the geometry ``q``."""
    p = model.params
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    geo = radiator_geometry(model, q)
    P = element_transfer(geo, omega, p.h_r, p.rho0, p.c0, level) @ normal_projection(model, q)
    if disc:
        Gd = (disc_kernel(omega, p.h_r + geo.z_disc, p.r_i, p.c0)
              + disc_kernel(omega, p.h_r - geo.z_disc, p.r_i, p.c0))
        P[:, model.disc] -= p.rho0 * Gd  # the disc's normal acceleration is -zddot_n
    return -(omega**2)[:, None] * P


def spl(p_amplitude: np.ndarray) -> np.ndarray:
    """SPL [dB re 20 uPa] of harmonic pressure amplitudes (Eq. 15, rms over a period)."""
    return elements.spl_of_amplitude(p_amplitude)


def spl_of_signal(p: np.ndarray) -> float:
    """SPL [dB] of a sampled pressure signal [Pa] (Eq. 15 with the rms over the samples)."""
    return float(elements.spl_of_rms(np.sqrt(np.mean(np.square(p)))))


def _interpolate(t_eval, arrival, value, cubic):
    out = np.full(t_eval.shape, np.nan)
    before = t_eval < arrival[0]
    out[before] = 0.0  # the source is at rest before its first sample arrives
    inside = (~before) & (t_eval <= arrival[-1])
    if cubic and arrival.size >= 4:
        out[inside] = CubicSpline(arrival, value)(t_eval[inside])
    else:
        out[inside] = np.interp(t_eval[inside], arrival, value)
    return out


def retarded_pressure(times: np.ndarray, normal_acceleration: np.ndarray, area: np.ndarray,
                      r_mid: np.ndarray, z_mid: np.ndarray, t_eval: np.ndarray, h_r: float,
                      rho0: float, c0: float, cubic: bool = True,
                      disc_velocity: np.ndarray | None = None, z_disc: np.ndarray | None = None,
                      disc_radius: float | None = None) -> np.ndarray:
    """On-axis pressure [Pa] at the times ``t_eval`` from a sampled history (Eqs. 11-14).

    ``times`` (m,) are the sample times; ``normal_acceleration``, ``area``, ``r_mid``, ``z_mid`` are
    (m, n) histories of the elements (or (n,) for a fixed geometry). Each sample ``j`` of element
    ``k`` reaches the receptor at ``t_j + d_kj/c0`` (direct) and ``t_j + d'_kj/c0`` (image): the
    pressure is the sum over sources of their contributions ``rho0 S a / (4 pi d)`` interpolated
    (cubic spline or linear) at ``t_eval`` in arrival time, which is exact retardation for any
    motion slower than sound. Before a source's first arrival it contributes 0 (at rest); after its
    last arrival the pressure is unknown (NaN).

    With ``disc_velocity`` (the disc's normal velocity ``-zdot_n`` [m/s]), ``z_disc`` and
    ``disc_radius``, the rigid disc's exact piston pressure is added.
    """
    times = np.asarray(times, dtype=float)
    t_eval = np.asarray(t_eval, dtype=float)
    m = times.size
    a = np.asarray(normal_acceleration, dtype=float).reshape(m, -1)
    n = a.shape[1]
    S, rm, zm = (np.broadcast_to(np.asarray(x, dtype=float), (m, n)) for x in (area, r_mid, z_mid))
    p = np.zeros(t_eval.shape)
    for k in range(n):
        for dist in elements.distances(rm[:, k], zm[:, k], h_r):
            p += _interpolate(t_eval, times + dist / c0,
                             elements.point_source_gain.py_func(rho0, S[:, k], dist) * a[:, k], cubic)
    if disc_velocity is not None:
        u = np.asarray(disc_velocity, dtype=float)
        zd = np.broadcast_to(np.asarray(z_disc, dtype=float), (m,))
        for h in (h_r + zd, h_r - zd):
            p += _interpolate(t_eval, times + h / c0, 0.5 * rho0 * c0 * u, cubic)
            p -= _interpolate(t_eval, times + np.hypot(h, disc_radius) / c0, 0.5 * rho0 * c0 * u, cubic)
    return p
