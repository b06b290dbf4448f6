r"""Both THD methods (harmonic balance, FMU co-simulation) against an independent time-domain reference.

Reference: Eq. 10 integrated by scipy's Radau (analytic Jacobian, rtol 1e-8) under the continuous
drive ``V0 + Va sin(w t)`` from the static equilibrium at ``V0`` for ``0.25 s`` and a period (the
slowest transient, the pumping mode at 34 Hz with zeta 0.32, decays as e^-69t: to 3e-8 of its start;
after 0.15 s the fundamental at 100 Hz was still 1.4e-5 off, after 0.25 s 1e-8; rtol 1e-9 changes
it by < 1e-9),
then the on-axis pressure of Eq. 11 evaluated here from the dense output of the integration at the
exact emission time of every source (no interpolation of samples, no held input):

    p(t) = rho0 sum_k S_k(t_e) a_k(t_e) / (4 pi d_k(t_e)),   t_e = t - d_k(t_e) / c0   (direct and image)

with the element geometry of Eqs. 6, 12, 14 (area ``pi (r_{k-1} + r_k) L_k``, normal
``[z_{k-1} - z_k, r_k - r_{k-1}] / L_k``, mid-point, ``d = sqrt(rm^2 + (h_r +- zm)^2)``) written out
below, and the harmonics of its last period by the FFT of 128 uniform samples.

The case that failed (issue of 2026-12-19): at 100 Hz (Table 1, n = 5, V0 = 1.5 kV, Va = 600 V) the
co-simulation's fundamental was 0.51 times the reference's (THD 2.75 against 1.41): the DEA FMU
output the acceleration at the end of each held-input step, a sample of a sawtooth that aliases onto
the fundamental where the true acceleration is small (conedea_plant.dynamics.output_acceleration);
it now outputs the step's mean. Measured after the fix: the periodic solver against the reference
1.3e-8 (100 Hz) and 2.9e-8 (300 Hz) in the fundamental, 7.7e-8 and 8.6e-8 in the THD; the
co-simulation at 48 kHz against the reference +3.5e-4 and -3.6e-4 in the fundamental, -7.8e-4 and
+1.5e-4 in the THD, -4.4e-4 and -2.1e-4 in the second harmonic (against the periodic solver over
50-400 Hz: fundamental within 1.0e-3, THD within 7.7e-4; tests/benchmarks/thd_methods_scan.py).

What remains at 100 Hz is the step's second-order error, not the steady-state detection: at 96 kHz
the co-simulation is +8.2e-5 (fundamental) and -1.9e-4 (THD) off, 4.2-4.3 times less; a steady-state
tolerance of 1e-6 instead of 1e-4 (23 periods instead of 17) changes the differences by < 1e-5.

Tolerances: the co-simulation 2e-3 relative (what docs/accuracy.md allowed at 48 kHz before the fix,
1.4e-3 in the THD at 400 Hz, rounded up); the periodic solver 1e-6. Before the fix the co-simulation
missed the fundamental by -49 % at 100 Hz and -0.43 % at 300 Hz, both outside.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conedea.analysis.distortion import thd_periodic
from conedea.analysis.distortion_cosim import thd_cosim
from conedea_plant import ConeDEA
from conedea_plant.statics import equilibrium

V0, VA = 1500.0, 600.0
SAMPLES = 128


def rayleigh_pressure(model, state, volts, t):
    """Eq. 11 on the axis at the times ``t``: every element's direct and image source evaluated at
    its own emission time (fixed-point iteration, the motion being far slower than sound); ``state(t)``
    is the first-order state ``[q, v]`` (len(t), 2N) and ``volts(t)`` the drive [V]."""
    p, N = model.params, model.N
    total = np.zeros_like(t)

    def geometry(x):
        r, z = model.nodes_many(x[:, :N])
        return r, z, 0.5 * (r[:, :-1] + r[:, 1:]), 0.5 * (z[:, :-1] + z[:, 1:])

    for k in range(model.n):
        for sign in (+1.0, -1.0):  # direct (+), image (-): d = sqrt(rm^2 + (h_r +- zm)^2)
            te = t - p.h_r / p.c0
            for _ in range(6):
                _, _, rm, zm = geometry(state(te))
                te = t - np.hypot(rm[:, k], p.h_r + sign * zm[:, k]) / p.c0
            x = state(te)
            r, z, rm, zm = geometry(x)
            acc = np.array([model.rhs(ti, xi, (volts(ti), 0.0))[N:]
                            for ti, xi in zip(te, x)])
            ar, az = model.nodes_many(acc, fixed=False)
            dr, dz = r[:, k + 1] - r[:, k], z[:, k + 1] - z[:, k]
            L = np.hypot(dr, dz)
            a_n = ((z[:, k] - z[:, k + 1]) * 0.5 * (ar[:, k] + ar[:, k + 1])
                   + dr * 0.5 * (az[:, k] + az[:, k + 1])) / L
            S = np.pi * (r[:, k] + r[:, k + 1]) * L
            d = np.hypot(rm[:, k], p.h_r + sign * zm[:, k])
            total += p.rho0 * S * a_n / (4 * np.pi * d)
    return total


def reference(model, f, settle=0.25, rtol=1e-8):
    """(P_1..P_10 [Pa], THD) of the steady state at ``f`` by plain integration (module docstring)."""
    w = 2 * np.pi * f
    volts = lambda t: V0 + VA * np.sin(w * t)  # noqa: E731
    q0 = equilibrium(model, V0).q
    T = 1 / f
    t_end = (np.ceil(settle * f) + 1) * T
    sol = solve_ivp(lambda t, x: model.rhs(t, x, (volts(t), 0.0)), (0.0, t_end),
                    np.concatenate([q0, np.zeros(model.N)]), method="Radau", rtol=rtol, atol=rtol * 1e-3,
                    jac=lambda t, x: model.rhs_jacobian(t, x, (volts(t), 0.0)).toarray(),
                    dense_output=True)
    assert sol.success
    t = t_end - T + np.arange(SAMPLES) * T / SAMPLES
    p = rayleigh_pressure(model, lambda s: sol.sol(s).T, volts, t)
    P = 2 * np.abs(np.fft.rfft(p))[1:11] / SAMPLES
    return P, float(np.sqrt(np.sum(P[1:] ** 2)) / P[0])


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


@pytest.mark.slow
@pytest.mark.parametrize("f", [100.0, 300.0])
def test_both_thd_methods_match_a_plain_time_integration(table1, fmu_dir, f):
    model = ConeDEA(table1)
    P_ref, thd_ref = reference(model, f)
    periodic = thd_periodic(table1, V0, VA, f)
    cosim = thd_cosim(table1, V0, VA, f, fmu_dir=fmu_dir)
    assert periodic.harmonics_pa[0] == pytest.approx(P_ref[0], rel=1e-6)
    assert periodic.thd == pytest.approx(thd_ref, rel=1e-6)
    assert cosim.harmonics_pa[0] == pytest.approx(P_ref[0], rel=2e-3)
    assert cosim.thd == pytest.approx(thd_ref, rel=2e-3)
    assert cosim.harmonics_pa[1] == pytest.approx(P_ref[1], rel=2e-3)
