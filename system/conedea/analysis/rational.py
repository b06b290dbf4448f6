r"""The rational model of the on-axis pressure about a bias (:meth:`conedea.analysis.linear.LinearPlant.rational_pressure`).

Every source ``j`` (element ``k`` direct or image, and the disc's rim and centre terms) reaches the receptor after ``T_j = d_j / c0``.
Writing ``T_j = T_0 + tau_j`` with the common delay ``T_0 = min_j T_j``, each residual delay
``e^{-s tau_j}`` (``tau_j >= 0``) is replaced by its ``(m, m)`` Pade approximant; the result is a
state space from ``[dV, dF]`` to ``p(t + T_0)``. ``T_0`` is the shortest source distance, not
``h_r/c0``: the image sources of a cone lying behind the baffle plane are *closer* than ``h_r``, so
factoring out ``h_r/c0`` would leave time advances, which no stable rational model has (Table 1 at
1500 V: ``T_0`` = 2.8886 ms against ``h_r/c0`` = 2.9155 ms; the residual delays reach ~60 us, i.e.
``w tau`` ~ 1.1 rad at 3 kHz). The Pade approximant is all-pass, so only phases are approximated;
its phase error grows as ``(w tau)^(2m+1)``. The error against the exact kernel over 20 Hz-3 kHz is
computed and stored with the model; for Table 1 at 1500 V (n = 5, membrane only) it is

    order m       states added   max SPL error   max phase error   max |dp| / max |p|
    2             18             6.9e-3 dB       4.8e-2 deg        7.9e-5
    3 (default)   27             3.9e-5 dB       2.6e-4 deg        4.4e-7
    4             36             1.2e-7 dB       7.4e-7 deg        1.3e-9

(2000 log-spaced points; the nearest source needs no Pade block, so ``m (2n - 1)`` states are added.)
``T_0`` is left to the user (a delay block, or ``control.pade(T_0, k)``), since any rational
approximation of 2.9 ms over 3 kHz would need ~50 states of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.signal

from conedea_plant.elements import source_list
from conedea_plant.radiator import normal_projection, radiator_geometry

from conedea.analysis.linear import AUDIO_BAND_HZ, AnalysisInputError, LinearPlant, frequency_grid


@dataclass(frozen=True)
class RationalPressure:
    """A finite-dimensional model of the on-axis pressure, ``p(t) ~ y(t - delay)``.

    ``system`` maps ``[dV, dF]`` to ``y = p(t + delay)`` [Pa]; multiply its response by
    ``e^{-j w delay}`` (or put a delay block after it) to get the pressure. The errors are the largest
    over ``check_band_hz`` (a log grid of ``check_points``) of the SPL [dB] and the phase [deg] of ``p/dV``
    against the exact kernel, and of ``|p_rational - p|`` relative to the largest ``|p|`` in the band.
    The pointwise dB and phase errors peak in narrow notches (where the parts of the pressure cancel)
    and so depend on the grid; the relative error does not.
    """

    system: control.StateSpace
    delay: float  # common delay T_0 [s]
    pade_order: int
    max_error_db: float
    max_phase_error_deg: float
    max_relative_error: float
    check_band_hz: tuple[float, float]
    check_points: int


def radiation_terms(plant: LinearPlant, disc: bool):
    """Sources of the on-axis pressure: ``(row, gain, delay)`` with ``p = sum gain * row.y(t - delay)``
    over the acceleration/velocity signals ``y = [a_n[1..n], u_disc]`` (geometry of the core)."""
    p, model = plant.model.params, plant.model
    geo = radiator_geometry(model, plant.q0)
    # the radiator's source list (elements.source_list) for unit signals: a_k = 1, u_disc = -v_disc = 1
    ns = 2 * model.n + (4 if disc else 0)
    dist, gain = np.empty(ns), np.empty(ns)
    source_list(np.ones(model.n), geo.area, geo.r_mid, geo.z_mid, geo.z_disc, -1.0, p.h_r, p.rho0, p.c0,
                bool(disc), p.r_i, dist, gain)
    rows = [k for k in range(model.n) for _ in range(2)] + [model.n] * (ns - 2 * model.n)
    return [(k, float(g), float(d) / p.c0) for k, g, d in zip(rows, gain, dist)]


def rational_pressure(plant: LinearPlant, disc: bool = False, pade_order: int = 3,
                      check_band_hz: tuple[float, float] = AUDIO_BAND_HZ,
                      check_points: int = 2000) -> RationalPressure:
    """A state space from ``[dV, dF]`` to the pressure advanced by the common delay (see the module
    docstring), residual delays by ``(pade_order, pade_order)`` Pade approximants, with its error."""
    if int(pade_order) != pade_order or not 1 <= pade_order <= 10:
        raise AnalysisInputError(f"the Pade order {pade_order} must be an integer in 1..10")
    pade_order = int(pade_order)
    model, N, n = plant.model, plant.model.N, plant.model.n
    A, Bu = plant._first_order
    An = normal_projection(model, plant.q0)
    # radiator inputs: element normal accelerations a_n = A_n dv' (with feedthrough) and u = -v_disc
    Cy = np.zeros((n + 1, 2 * N))
    Cy[:n] = An @ A[N:]
    Cy[n, N + model.disc] = -1.0
    Dy = np.zeros((n + 1, 2))
    Dy[:n] = An @ Bu[N:]
    terms = radiation_terms(plant, disc)
    T0 = min(t[2] for t in terms)
    num, den = control.pade(1.0, pade_order)
    a1, b1, c1, d1 = scipy.signal.tf2ss(num, den)  # e^{-s} ~ c1 (s - a1)^-1 b1 + d1
    m = a1.shape[0]
    delayed = [(k, gain, T - T0) for k, gain, T in terms if T - T0 > 0.0]
    nr = m * len(delayed)
    Ar, Br, Cr, Dr = np.zeros((nr, nr)), np.zeros((nr, n + 1)), np.zeros((1, nr)), np.zeros((1, n + 1))
    for k, gain, T in terms:
        if T - T0 <= 0.0:  # the nearest source: no residual delay, a pure gain
            Dr[0, k] += gain
    for j, (k, gain, tau) in enumerate(delayed):
        s = slice(j * m, (j + 1) * m)
        # e^{-s tau} = R(s tau): the normalised approximant with time scaled by tau
        Ar[s, s] = a1 / tau
        Br[s, k] = gain * b1[:, 0] / tau
        Cr[0, s] = c1[0]
        Dr[0, k] += gain * d1[0, 0]
    Atot = np.block([[A, np.zeros((2 * N, nr))], [Br @ Cy, Ar]])
    Btot = np.vstack([Bu, Br @ Dy])
    Ctot = np.hstack([Dr @ Cy, Cr])
    Dtot = Dr @ Dy
    states = plant.state_labels() + [f"pade[{j + 1}].x[{i + 1}]" for j in range(len(delayed)) for i in range(m)]
    sys = control.ss(Atot, Btot, Ctot, Dtot, states=states, inputs=["dV", "dF"], outputs=["p_advanced"],
                     name=f"pressure_rational_V0_{plant.bias_voltage:g}V")
    # stated error: the rational response (evaluated through the same terms) against the exact kernel
    f = frequency_grid(check_band_hz[0], check_band_hz[1], check_points)
    omega = 2 * np.pi * f
    dq = plant.node_response(omega)
    exact = plant.pressure_per_volt(omega, disc=disc, dq=dq)
    approx = rational_evaluate(plant, omega, dq[:, :, 0], terms, T0, num, den) * np.exp(-1j * omega * T0)
    err_db = np.max(np.abs(20 * np.log10(np.abs(approx) / np.abs(exact))))
    err_deg = np.max(np.abs(np.degrees(np.angle(approx / exact))))
    err_rel = np.max(np.abs(approx - exact)) / np.max(np.abs(exact))
    return RationalPressure(sys, float(T0), pade_order, float(err_db), float(err_deg), float(err_rel),
                            (float(check_band_hz[0]), float(check_band_hz[1])), int(check_points))


def rational_evaluate(plant: LinearPlant, omega, dq, terms, T0, num, den):
    """``y(w)`` of the rational model from ``dq_hat`` (cheap; its state space is tested equal)."""
    n = plant.model.n
    An = normal_projection(plant.model, plant.q0)
    sig = np.empty((omega.size, n + 1), dtype=complex)
    sig[:, :n] = -(omega ** 2)[:, None] * (dq @ An.T)  # normal accelerations
    sig[:, n] = -1j * omega * dq[:, plant.model.disc]  # u = -v_disc
    out = np.zeros(omega.size, dtype=complex)
    for k, gain, T in terms:
        x = 1j * omega * (T - T0)
        out += gain * np.polyval(num, x) / np.polyval(den, x) * sig[:, k]
    return out
