"""The harmonic balance with the electrodes' RC line (issue 15 item 2, :mod:`conedea_plant.periodic_rc`):
its steady state is an orbit of the voltage form (:func:`conedea_plant.electrodes.rc_rhs` by scipy's
Radau, one period from the balance's state at t = 0), and the THD of the periodic solver and of the
co-simulation (the FMUs' compiled RC line) agree."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.electrodes import rc_rhs
from conedea_plant.periodic import PeriodicError, basis, periodic_steady_state

V0, VA, F = 1500.0, 300.0, 400.0


def test_line_steady_state_is_an_orbit_of_the_voltage_form():
    model = ConeDEA(default_parameters().replace(n=5, R_sq=1e6, R_s=1e3))
    volts = lambda t: V0 + VA * np.sin(2 * np.pi * F * t)  # noqa: E731
    sol = periodic_steady_state(model, volts, F, harmonics_count=12)
    assert sol.element_voltages is not None
    T, N = 1.0 / F, model.N
    E = lambda t, k=0: basis(np.atleast_1d(t), sol.harmonics_count, 2 * np.pi * F, k)  # noqa: E731
    state = lambda t: np.concatenate([E(t) @ sol.coefficients, E(t, 1) @ sol.coefficients,  # noqa: E731
                                      E(t) @ sol.element_voltages], axis=1)[0]
    run = solve_ivp(lambda t, x: rc_rhs(model, x, volts(t)), (0.0, T), state(0.0), method="Radau",
                    rtol=1e-10, atol=1e-13, t_eval=[T / 3, T])
    assert run.success
    swing = np.ptp(E(np.linspace(0, T, 64)) @ sol.coefficients[:, N - 1])
    for j, t in enumerate((T / 3, T)):
        x = state(t)
        # the disc and the element voltages (measured 1.1e-11, 3.5e-11 of the swing; 6.6e-12, 1.5e-13 of VA)
        assert abs(run.y[N - 1, j] - x[N - 1]) < 1e-8 * swing
        assert np.max(np.abs(run.y[2 * N:, j] - x[2 * N:])) < 1e-8 * VA
    # the inner element lags behind the contact: the line is at work
    assert abs(sol.element_voltages[1, -1] - sol.element_voltages[1, 0]) > 0.01 * VA


def test_line_and_air_load_are_refused_together():
    model = ConeDEA(default_parameters().replace(R_sq=1e5))
    with pytest.raises(PeriodicError, match="not both"):
        periodic_steady_state(model, lambda t: V0 + 0 * t, F, air_loading=True)


def test_thd_periodic_and_cosim_agree_with_the_line(fmus):
    from conedea.analysis.distortion import thd_periodic
    from conedea.analysis.distortion_cosim import thd_cosim

    fmu_dir = next(iter(fmus.values())).parent
    params = default_parameters().replace(n=5, R_sq=1e5)
    a = thd_periodic(params, V0, 600.0, F)
    b = thd_cosim(params, V0, 600.0, F, fmu_dir=fmu_dir)
    assert b.thd == pytest.approx(a.thd, rel=3e-3)  # measured 7e-4 (R = 0: 1.4e-3)
    assert b.harmonics_pa[0] == pytest.approx(a.harmonics_pa[0], rel=3e-3)  # measured 1.1e-3 (R = 0: 3.7e-3)


def test_banded_newton_step_equals_the_dense_one(rng):
    from conedea_plant.electrodes import element_capacitance_gradients
    from conedea_plant.periodic import _derivative_matrix
    from conedea_plant.periodic_rc import LineCollocation
    from conedea_plant.statics import equilibrium, reference_force

    model = ConeDEA(default_parameters().replace(n=6, R_sq=1e5, R_s=500.0))
    H, m, N, n = 5, 20, model.N, model.n
    omega = 2 * np.pi * F
    t = np.arange(m) / (m * F)
    E0, D = basis(t, H, omega), _derivative_matrix(H, omega)
    P = np.linalg.solve(E0.T @ E0, E0.T)
    q0 = equilibrium(model, V0).q
    args = (model, E0, E0 @ D, P, D, 0.0, omega, V0, reference_force(model),
            float(element_capacitance_gradients(model, q0)[0].sum()))
    banded, dense = LineCollocation(*args, "banded"), LineCollocation(*args, "dense")
    X = np.zeros((2 * H + 1, N + n))
    X[0, :N], X[0, N:] = q0, V0
    X[1:] = rng.normal(size=(2 * H, N + n)) * np.concatenate([np.full(N, 1e-5), np.full(n, 30.0)])
    volts = V0 + VA * np.sin(omega * t)
    R = dense.residual(X, volts)
    a, b = banded.newton_step(X, volts, R), dense.newton_step(X, volts, R)
    scale = np.abs(b).max(axis=0)  # per coordinate and element voltage
    assert np.max(np.abs(a - b) / scale) < 1e-9  # measured 2.6e-13
