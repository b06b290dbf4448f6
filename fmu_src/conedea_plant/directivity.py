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
exactly.

The disc (when its radiation is on) is a flat rigid piston of radius ``R = r_i`` at ``z_n`` with the
normal velocity ``u = -zdot_n`` (and its image at ``-z_n``), the Rayleigh integral of the radiator
``Phi(t) = int u(t - d/c0) / (4 pi d) dS``, ``p = rho0 dPhi/dt``, taken exactly in its edge-wave form
(Schoch; Stepanishen's impulse response). Per side, ``dz = h_r cos(theta) +- z_n`` is the receptor's
height over the disc's plane and ``X = h_r sin(theta)`` the distance of its foot ``F`` from the axis.
Polar coordinates ``(s, alpha)`` about ``F`` give ``dS = s ds d alpha = d dd d alpha``
(``d^2 = dz^2 + s^2``), so ``Phi = (1/4pi) int Omega(d) u(t - d/c0) dd``, with ``Omega(d)`` the angle of
the arc at that distance that lies on the disc. Integrating by parts in ``d``
(``u(t - d/c0)`` has ``d/dd = -(1/c0) d/dt``):

    p(t) = (rho0 c0 / 4 pi) [ Omega(|dz|) u(t - |dz|/c0) + int u(t - d/c0) dOmega(d) ]
         = (rho0 c0 / 2) [ H(R - X) u(t - |dz|/c0) - (1/2pi) int_0^{2pi} u(t - d_e(beta)/c0) w(beta) d beta ]

the direct wave (only if ``F`` is on the disc, ``Omega(|dz|) = 2 pi``) and the edge wave from the rim
points ``beta`` (polar angle about the disc's centre, ``beta = 0`` farthest from ``F``):
``d_e^2 = dz^2 + X^2 + R^2 + 2 R X cos(beta)`` and ``w = d alpha / d beta = (R^2 + R X cos beta) /
(X^2 + R^2 + 2 R X cos beta) = (1 + P_rho(beta)) / 2``, ``P_rho = (1 - rho^2) / (1 + rho^2 + 2 rho cos beta)``
the Poisson kernel of ``rho = X / R`` (mean 1 for ``rho < 1``; for ``rho > 1`` ``P_rho = -P_{1/rho}``,
mean -1: the weights sum to ``H(R - X)``, so a steady velocity radiates nothing). On the axis
(``X = 0``, ``w = 1``) this is the radiator's exact piston pair. In the frequency domain (``u ->
a / (j w)``) ``int_disc G dS = (1/2jk) [H e^{-jk|dz|} - (1/2pi) int e^{-jk d_e} w d beta]``, the
radiator's ``disc_kernel`` on the axis. Quadrature: ``P_rho`` peaks sharply as ``F`` nears the rim
(``rho -> 1``), so it is integrated exactly against the trigonometric interpolant of the smooth
``u(t - d_e/c0)`` at ``n_rim`` midpoints on ``[0, pi]`` (product integration, weights
``(1/2 n_rim) [1 +- (1 + 2 sum_{m < n_rim} (-rho')^m cos m beta_j)]``, ``rho' = min(rho, 1/rho)``); the
error is the interpolant's, ~ ``J_{2 n_rim}(k R)`` as for the rings, uniformly in ``rho``
(:func:`conedea_plant.elements.disc_edge_sources`, shared by both domains; the tests check it against
the area integral by Gauss-Legendre radii and the far-field ``2 J1(ka sin theta)/(ka sin theta)``).

Time domain (retarded times): every azimuth node is a source of weight ``S_k / n_phi`` and
delay ``d_k(phi)/c0`` (:func:`azimuth_sources`, used by the streaming radiator), the disc's
sources those of :func:`disc_sources` with the velocity ``u``.

Directivity index over the half space in front of the baffle (the field behind it is zero):

    DI = 10 log10( I(0) / I_avg ),   I_avg = W / (4 pi h_r^2) = (1/2) int_0^{pi/2} I(theta) sin(theta) d theta

(``I = |p|^2 / (2 rho0 c0)``, Gauss-Legendre in ``theta``); a small baffled source has ``DI = 3 dB``,
the rigid baffled piston ``DI = 10 log10((ka)^2 / (1 - J1(2ka)/(ka)))`` and the far field
``2 J1(ka sin theta)/(ka sin theta)`` (the tests' references).
"""

from __future__ import annotations

import math

import numpy as np

from .elements import disc_edge_sources, ring_distance_table
from .errors import ConedeaError
from .model import ConeDEA
from .radiator import normal_projection, radiator_geometry

#: azimuth points on [0, pi] (the trapezoidal rule of the full ring has twice as many)
N_PHI = 32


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


def disc_sources(z_disc: float, radius: float, distance: float, theta: float, n_rim: int = N_PHI):
    """The disc's edge-wave sources (direct disc then image, ``1 + n_rim`` each): distances [m] and
    dimensionless gains (module docstring; :func:`conedea_plant.elements.disc_edge_sources`)."""
    if int(n_rim) != n_rim or n_rim < 1:
        raise DirectivityError(f"n_rim = {n_rim} must be an integer >= 1")
    if not (np.isfinite(radius) and radius > 0):
        raise DirectivityError(f"disc radius = {radius} m must be > 0")
    dist, gain = np.empty(2 * (int(n_rim) + 1)), np.empty(2 * (int(n_rim) + 1))
    disc_edge_sources(float(z_disc), float(distance), math.sin(theta), math.cos(theta), float(radius), int(n_rim),
                      dist, gain)
    return dist, gain


def _expm1j(x: np.ndarray) -> np.ndarray:
    """``e^{jx} - 1`` without cancellation at small ``x``."""
    return -2.0 * np.sin(0.5 * x) ** 2 + 1j * np.sin(x)


def disc_kernel_at(omega, z_disc: float, radius: float, distance: float, theta: float, c0: float,
                   n_phi: int = N_PHI) -> np.ndarray:
    """``int_disc G dS`` (F,) [m] of a flat disc at ``z_disc`` (direct and image), edge-wave form.

    The phases are taken from the rim's mean distance ``d_m = sqrt(dz^2 + X^2 + R^2)``, the
    differences ``d - d_m`` formed without cancellation and the gains' zero sum taken out
    (``(1/2jk) e^{-jk d_m} [H (e^{jk(d_m - |dz|)} - 1) - sum W (e^{-jk(d - d_m)} - 1)]``): the far
    field, where the direct and edge waves nearly cancel, keeps its digits, and ``k -> 0`` is finite."""
    k = np.atleast_1d(np.asarray(omega, dtype=float)) / c0
    dist, gain = disc_sources(z_disc, radius, distance, theta, n_phi)
    n = int(n_phi)
    x = distance * math.sin(theta)
    cos_beta = np.cos((np.arange(n) + 0.5) * math.pi / n)
    out = np.zeros(k.shape, dtype=complex)
    safe = np.where(k == 0.0, 1.0, k)
    for side in range(2):
        i = side * (n + 1)
        direct = abs(distance * math.cos(theta) + (z_disc if side == 0 else -z_disc))  # |dz|
        H, rim, w = gain[i], dist[i + 1:i + 1 + n], -gain[i + 1:i + 1 + n]
        mean = math.sqrt(direct * direct + x * x + radius * radius)
        ahead = (x * x + radius * radius) / (mean + direct)  # d_m - |dz|
        behind = 2.0 * radius * x * cos_beta / (rim + mean)  # d - d_m
        bracket = H * _expm1j(k * ahead) - _expm1j(-np.outer(k, behind)) @ w
        limit = 0.5 * (H * ahead + w @ behind)  # the k -> 0 value
        out += np.where(k == 0.0, limit, np.exp(-1j * k * mean) * bracket / (2j * safe))
    return out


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
