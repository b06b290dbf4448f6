r"""Eq. 10's right-hand side and the plant's outputs, compiled and allocation-free (the per-stage
residual of :mod:`conedea_plant.integrator`, and what a communication step hands on).

- :func:`force`: ``f(q, v, V, F) = -grad(U_m - V^2 C/2) - J^T D J v - B_zn zdot_n e_n + F e_n``
  (Eqs. 5-10) element by element with the formulas of :mod:`conedea_plant.elements`;
- :func:`geometry_code`, :func:`least_stress`: the domain check and the least true stress;
- :func:`element_outputs`, :func:`plant_outputs`, :func:`charge_outputs`: the output array of
  :data:`conedea_plant.layout.OUTPUTS` (Eqs. 6, 11-14, the capacitance, ``Q = C V`` and the mean
  current).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import layout as lay
from .elements import (element_area, element_capacitance, element_stretches, normal_acceleration,
                       outside_domain, yeoh_gradient)
from .elements import least_stress as elements_least_stress
from .kernels import node_rz, nodes_from_q, nodes_into


@njit(cache=True)
def force(q, v, V, F, n, r_o, r_i, H, Sig, Omega, cap, lam_p, C10, C20, C30, k_e, l_e, eta, B_zn,
          dof, out):
    """``f(q, v, V, F)`` of Eq. 10 into ``out``, without allocating (the per-stage residual).

    The sum of ``ConeDEA.generalized_force`` (``-grad(U_m - V^2 C/2) - J^T D J v - B_zn zdot_n e_n
    + F e_n``) written element by element with the formulas of :mod:`conedea_plant.kernels` (stretches
    Eq. 1, Yeoh Eq. 16, capacitance Eq. 6, Kelvin-Voigt Eqs. 8-9), fused into one loop: the kernels
    allocate their Hessian work arrays at every call, which costs more than the arithmetic at
    n = 5. Tested against ``generalized_force`` to round-off.
    """
    N = q.shape[0]
    a_cap = -0.5 * V * V
    for i in range(N):
        out[i] = 0.0
    for e in range(n):
        # local coordinates (r_a, z_a, r_b, z_b) and rates, fixed ones filled in
        d0, d1, d2, d3 = dof[e, 0], dof[e, 1], dof[e, 2], dof[e, 3]
        ra = q[d0] if d0 >= 0 else r_o
        za = q[d1] if d1 >= 0 else 0.0
        rb = q[d2] if d2 >= 0 else r_i
        zb = q[d3] if d3 >= 0 else 0.0
        vra = v[d0] if d0 >= 0 else 0.0
        vza = v[d1] if d1 >= 0 else 0.0
        vrb = v[d2] if d2 >= 0 else 0.0
        vzb = v[d3] if d3 >= 0 else 0.0
        l1, l2, _, er, ez = element_stretches(ra, za, rb, zb, H[e], Sig[e], lam_p)  # Eq. 1
        c1 = lam_p / H[e]
        c2 = lam_p / Sig[e]
        # Yeoh (Eq. 16) and the capacitance (Eq. 6) as functions of the stretches
        p1, p2 = yeoh_gradient(l1, l2, C10, C20, C30)
        w1 = Omega[e] * p1 + a_cap * 2.0 * cap[e] * l1 * l2 * l2
        w2 = Omega[e] * p2 + a_cap * 2.0 * cap[e] * l1 * l1 * l2
        # Kelvin-Voigt (Eqs. 8-9): eta Omega (ldot_i / l_i) g_i
        ld1 = c1 * (er * (vrb - vra) + ez * (vzb - vza))
        ld2 = c2 * (vra + vrb)
        cv = eta * Omega[e]
        s1 = w1 + cv * ld1 / l1  # coefficient of g1
        s2 = w2 + cv * ld2 / l2  # coefficient of g2
        fr = s1 * c1 * er
        fz = s1 * c1 * ez
        if d0 >= 0:
            out[d0] += fr - s2 * c2
        if d1 >= 0:
            out[d1] += fz
        if d2 >= 0:
            out[d2] += -fr - s2 * c2
        if d3 >= 0:
            out[d3] += -fz
    out[N - 1] += k_e * (l_e - q[N - 1]) + F - B_zn * v[N - 1]


@njit(cache=True)
def geometry_code(q, n, r_o, r_i):
    """0 if ``q`` is in the model's domain; else ``-1`` (not finite), or ``k >= 1``: the first
    element ``k`` that folded over or whose edge reached the axis
    (:func:`conedea_plant.elements.domain_code` of the edges' radii, without an array)."""
    for i in range(q.shape[0]):
        if not np.isfinite(q[i]):
            return -1
    r_outer = r_o
    for k in range(1, n + 1):
        r_inner = node_rz(q, k, n, r_o, r_i)[0]
        if outside_domain(r_outer, r_inner):
            return k
        r_outer = r_inner
    return 0


@njit(cache=True)
def least_stress(q, V, H, Sig, c, out):
    """The smallest true membrane stress [Pa] (:func:`conedea_plant.elements.least_stress`) into
    ``out = [stress, element (1..n), direction (1 meridian, 2 circumferential)]``; ``c = [n, r_o,
    r_i, lambda_p, C10, C20, C30, epsilon / t0^2]`` (few arguments: the call is made at every
    communication step)."""
    r, z = nodes_from_q(q, int(c[0]), c[1], c[2])
    out[0], out[1], out[2] = elements_least_stress(r, z, V, H, Sig, c[3], c[4], c[5], c[6], c[7])



@njit(cache=True)
def element_outputs(q, v, a, n, r_o, r_i, normal_acc, area, r_mid, z_mid, r_nodes, z_nodes,
                    vr_nodes, vz_nodes):
    """What the radiator needs per element, and the node motion (Eqs. 6, 11-14).

    ``normal_acc[k] = n_k . (a_{k-1} + a_k)/2`` with ``n_k = [z_{k-1} - z_k, r_k - r_{k-1}] / L_k``
    (towards the listener; the rows of ``radiator.normal_projection``), ``area = pi (r_{k-1} + r_k) L_k``,
    the mid-point ``(r_mid, z_mid)`` (no allocation: the nodes are written into the outputs first).
    """
    nodes_into(q, n, r_o, r_i, r_nodes, z_nodes)
    nodes_into(v, n, 0.0, 0.0, vr_nodes, vz_nodes)
    r, z = r_nodes, z_nodes
    for k in range(n):
        dr = r[k + 1] - r[k]
        dz = z[k + 1] - z[k]
        ar_a, az_a = node_rz(a, k, n, 0.0, 0.0)
        ar_b, az_b = node_rz(a, k + 1, n, 0.0, 0.0)
        normal_acc[k] = normal_acceleration(r[k], z[k], r[k + 1], z[k + 1], ar_a, az_a, ar_b, az_b)
        area[k] = element_area(r[k], r[k + 1], np.sqrt(dr * dr + dz * dz))
        r_mid[k] = 0.5 * (r[k] + r[k + 1])
        z_mid[k] = 0.5 * (z[k] + z[k + 1])


@njit(cache=True)
def plant_outputs(q, v, a, n, r_o, r_i, H, Sig, Omega, cap, lam_p, y):
    """Every output of the plant in one flat array ``y`` (one call per communication step).

    Layout: the plant fields of :data:`conedea_plant.layout.OUTPUTS` (``a_n``, ``S``, ``r_mid``,
    ``z_mid`` per element, see :func:`element_outputs`; the edges' ``r``, ``z``, ``vr``, ``vz``; the
    capacitance ``C = sum cap_k (lambda_1k lambda_2k)^2`` [F], Eq. 6).
    """
    o = (lay.y_offset(lay.A_N, n), lay.y_offset(lay.S, n), lay.y_offset(lay.R_MID, n),
         lay.y_offset(lay.Z_MID, n), lay.y_offset(lay.R, n), lay.y_offset(lay.Z, n),
         lay.y_offset(lay.VR, n), lay.y_offset(lay.VZ, n), lay.y_offset(lay.C, n))
    element_outputs(q, v, a, n, r_o, r_i, y[o[0]:o[1]], y[o[1]:o[2]], y[o[2]:o[3]], y[o[3]:o[4]],
                    y[o[4]:o[5]], y[o[5]:o[6]], y[o[6]:o[7]], y[o[7]:o[8]])
    r = y[o[4]:o[5]]
    z = y[o[5]:o[6]]
    cap_total = 0.0
    for k in range(n):
        l1, l2, _, _, _ = element_stretches(r[k], z[k], r[k + 1], z[k + 1], H[k], Sig[k], lam_p)
        cap_total += element_capacitance(cap[k], l1, l2)
    y[o[8]] = cap_total


@njit(cache=True)
def charge_outputs(y, n, V, dt):
    """The charge ``Q = C V`` [C] of the output array ``y`` (its ``C`` filled by
    :func:`plant_outputs`) and the mean current ``(Q - Q_before) / dt`` [A] over the last
    communication step (0 if ``dt`` is 0: at initialisation)."""
    iQ = lay.y_offset(lay.Q, n)
    Q = y[lay.y_offset(lay.C, n)] * V
    y[lay.y_offset(lay.I, n)] = (Q - y[iQ]) / dt if dt > 0.0 else 0.0
    y[iQ] = Q


@njit(cache=True)
def output_acceleration(v, saved, a, dt):
    """The acceleration the outputs carry after an interval of ``dt`` [s]: its mean
    ``(v_{k+1} - v_k) / dt`` (``v_k`` from the roll-back copy ``saved`` that the integrator's ``step``
    wrote at the interval's start), or the state's ``a`` if ``dt`` is 0 (at initialisation).

    Not the end value ``a(t_{k+1}^-)``: under the held input the acceleration jumps by
    ``M^-1 (df/dV) dV`` at every communication point (it follows the force at once), and its end value
    is a sample of that sawtooth, which aliases onto the drive's frequency. Where the motion's own
    acceleration is small against ``M^-1 (df/dV) dV`` (below the first membrane mode, where elastic and
    electrostatic forces nearly balance) the aliased part is of the order of the signal: with end
    values the radiated fundamental at 100 Hz (Table 1, n = 5, 48 kHz steps) came out 0.51-0.56 times
    the true one (tests/test_thd_reference.py). The mean is the box-filtered sawtooth, ``a(t_k + dt/2)``
    of the held-input motion to O(dt^2); that motion leads the true one by ``dt/2`` (it sees
    ``V(t_{k+1})`` from ``t_k`` on), so the mean is the true acceleration at ``t_{k+1}`` (the time the
    radiator stamps the sample with) to O(dt^2).
    """
    out = np.empty(v.shape[0])
    output_acceleration_into(v, saved, a, dt, out)
    return out


@njit(inline="always")
def output_acceleration_into(v, saved, a, dt, out):
    """:func:`output_acceleration` into ``out``."""
    N = v.shape[0]
    for j in range(N):
        out[j] = (v[j] - saved[N + j]) / dt if dt > 0.0 else a[j]
