r"""Directivity: the pressure at distance ``h_r`` and angle ``theta`` from the axis (issue 15).

The receptor sits at ``x_R = (h_r sin theta, 0, -h_r cos theta)`` (``theta = 0``: on the axis at
``h_r`` in front of the baffle, the radiator's receptor). Each membrane element is the ring of the
radiator (mid-point radius ``rm_k``, axial position ``zm_k``, area ``S_k``, Eqs. 11-14) and the
Rayleigh integral with the image source is taken over the ring instead of at its one on-axis
distance: the points ``(rm cos phi, rm sin phi, zm)`` are at

    d_k(phi)^2  = h_r^2 + rm_k^2 + zm_k^2 + 2 h_r zm_k cos(theta) - 2 h_r rm_k sin(theta) cos(phi)
    d'_k(phi)^2 = the same with zm_k -> -zm_k                                   (image source)

    p_hat = -w^2 rho0 sum_k S_k G_k (A dq_hat)_k,
    G_k(w, theta) = (1/2pi) int_0^{2pi} [e^{-jw d_k/c0}/(4 pi d_k) + e^{-jw d'_k/c0}/(4 pi d'_k)] dphi

The integrand is even and smooth in ``phi``: the midpoint rule on ``[0, pi]`` with ``n_phi`` points is
the periodic trapezoidal rule, exponentially convergent (error ~ ``J_{2 n_phi}(k rm sin theta)``). At
``theta = 0`` the distances do not depend on ``phi`` and ``G_k`` is the radiator's on-axis kernel
exactly. The disc (when its radiation is on) is a flat rigid piston of radius ``r_i`` at ``z_n``: the
same ring kernel over Gauss-Legendre radii ``rho in [0, r_i]`` (area ``2 pi rho d rho``); on the axis
this integrates the radiator's closed form ``disc_kernel`` to round-off.

Time domain (retarded times): every azimuth node is a source of weight ``S_k / n_phi`` and
delay ``d_k(phi)/c0`` (:func:`azimuth_sources`, used by the streaming radiator).

Directivity index over the half space in front of the baffle (the field behind it is zero):

    DI = 10 log10( I(0) / I_avg ),   I_avg = W / (4 pi h_r^2) = (1/2) int_0^{pi/2} I(theta) sin(theta) d theta

(``I = |p|^2 / (2 rho0 c0)``, Gauss-Legendre in ``theta``); a small baffled source has ``DI = 3 dB``,
the rigid baffled piston ``DI = 10 log10((ka)^2 / (1 - J1(2ka)/(ka)))`` and the far field
``2 J1(ka sin theta)/(ka sin theta)`` (the tests' references).
"""

from __future__ import annotations

import numpy as np

from .elements import ring_distance_table
from .errors import ConedeaError
from .model import ConeDEA
from .radiator import normal_projection, radiator_geometry

#: azimuth points on [0, pi] (the trapezoidal rule of the full ring has twice as many)
N_PHI = 32
#: Gauss radii of the disc's piston integral
N_DISC = 24


class DirectivityError(ConedeaError, ValueError):
    """A bad angle, distance or quadrature order of the directivity."""


def check_angles(theta: np.ndarray) -> np.ndarray:
    theta = np.atleast_1d(np.asarray(theta, dtype=float))
    if theta.ndim != 1 or theta.size == 0 or not np.all(np.isfinite(theta)) or np.any(theta < 0) or np.any(
            theta > 0.5 * np.pi + 1e-12):
        raise DirectivityError("angles theta must be finite and within 0 <= theta <= 90 deg (the baffle's front)")
    return theta


def ring_distances(r: np.ndarray, z: np.ndarray, distance: float, theta: float, n_phi: int = N_PHI):
    """Direct and image distances (len(r), n_phi) [m] of the azimuth midpoints of rings ``(r, z)``."""
    if int(n_phi) != n_phi or n_phi < 1:
        raise DirectivityError(f"n_phi = {n_phi} must be an integer >= 1")
    r, z = np.atleast_1d(np.asarray(r, dtype=float)), np.atleast_1d(np.asarray(z, dtype=float))
    d, d_img = np.empty((r.size, int(n_phi))), np.empty((r.size, int(n_phi)))
    ring_distance_table(r, z, float(distance), float(theta), int(n_phi), d, d_img)
    return d, d_img


def ring_kernel(r, z, omega, distance: float, theta: float, c0: float, n_phi: int = N_PHI) -> np.ndarray:
    """``G`` (F, len(r)) [1/m]: the azimuthal mean of the direct and image Green functions."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    d, d_img = ring_distances(r, z, distance, theta, n_phi)
    out = np.zeros((omega.size, d.shape[0]), dtype=complex)
    for dist in (d, d_img):
        out += np.mean(np.exp(-1j * (omega[:, None, None] / c0) * dist[None]) / (4 * np.pi * dist[None]), axis=2)
    return out


def disc_kernel_at(omega, z_disc: float, radius: float, distance: float, theta: float, c0: float,
                   n_phi: int = N_PHI, n_r: int = N_DISC) -> np.ndarray:
    """``int_disc G dS`` (F,) [m] of a flat disc at ``z_disc`` (direct and image), Gauss in the radius."""
    x, w = np.polynomial.legendre.leggauss(n_r)
    rho = 0.5 * radius * (x + 1)
    area = 2 * np.pi * rho * 0.5 * radius * w
    return ring_kernel(rho, np.full(n_r, z_disc), omega, distance, theta, c0, n_phi) @ area


def pressure_kernel_at(model: ConeDEA, q: np.ndarray, omega, theta: float, disc: bool = False,
                       n_phi: int = N_PHI) -> np.ndarray:
    """``P`` (F, N) [Pa/m] with ``p_hat(w, theta) = P dq_hat`` at ``h_r`` and ``theta`` [rad]."""
    p = model.params
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    theta = float(check_angles(theta)[0])
    geo = radiator_geometry(model, q)
    T = p.rho0 * ring_kernel(geo.r_mid, geo.z_mid, omega, p.h_r, theta, p.c0, n_phi) * geo.area
    P = T @ normal_projection(model, q)
    if disc:
        P[:, model.disc] -= p.rho0 * disc_kernel_at(omega, geo.z_disc, p.r_i, p.h_r, theta, p.c0, n_phi)
    return -(omega ** 2)[:, None] * P


def directivity_index(pressure_of_theta, n_theta: int = 48) -> np.ndarray:
    """DI [dB] (F,) from ``pressure_of_theta(theta) -> p_hat (F,)`` by Gauss-Legendre in theta."""
    x, w = np.polynomial.legendre.leggauss(n_theta)
    th, wt = 0.25 * np.pi * (x + 1), 0.25 * np.pi * w
    mean = sum(wi * np.sin(ti) * np.abs(pressure_of_theta(ti)) ** 2 for ti, wi in zip(th, wt))
    return 10 * np.log10(2 * np.abs(pressure_of_theta(0.0)) ** 2 / mean)


def azimuth_sources(r_mid, z_mid, area, distance: float, theta: float, n_phi: int = N_PHI):
    """Time-domain sources of the rings: (delays' distances (n, 2 n_phi), weights (n, 2 n_phi)) with
    ``p(t) = rho0 sum a_k(t - d/c0) w / (4 pi d)``: direct then image, each ``S_k / n_phi``."""
    d, d_img = ring_distances(r_mid, z_mid, distance, theta, n_phi)
    weight = np.repeat(np.asarray(area, dtype=float)[:, None] / n_phi, 2 * n_phi, axis=1)
    return np.hstack([d, d_img]), weight
