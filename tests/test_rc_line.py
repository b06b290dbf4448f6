"""The electrodes' RC line in the compiled integrator (issue 15 item 2, time domain), against
references independent of :mod:`conedea_plant.rc_line`:

- the blocked membrane (huge masses): the element voltages after a step of the amplifier against the
  ladder's exact solution ``V_a + expm(-C^-1 L_g t) (V(0) - V_a)``, and the convergence order of both
  integrators in the step size (2 for TR-BDF2, 3 for ESDIRK3);
- the coupled nonlinear plant against a second formulation (the voltage form of
  :func:`conedea_plant.electrodes.rc_rhs`, integrated by scipy's Radau);
- the small-signal response (charge, i.e. current, and disc motion at 250 Hz .. 8 kHz, about the RC
  corner and far above it) against the linear analysis's matrices of
  :class:`~conedea_plant.electrodes.ElectrodeLine` (its response checked against the continuous one,
  then sampled with the inputs held as the integrator holds them);
- the energy balance: the energy from the amplifier ``sum V_a dQ`` equals the stored energy's change
  (kinetic, elastic, ``sum Q_k^2 / 2 C_k``) plus the resistive, viscous and disc losses;
- R_sq = R_s = 0 takes the paper's step; R -> 0 approaches it.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from conedea_plant import ConeDEA, default_parameters
from conedea_plant import integrator as integ_mod
from conedea_plant.electrodes import ElectrodeLine, element_capacitance_gradients, rc_rhs, ring_resistances
from conedea_plant.integrator import DeaIntegrator
from conedea_plant.parameters import ParameterError
from conedea_plant.statics import equilibrium

V0 = 1500.0


def _plant(**changes):
    model = ConeDEA(default_parameters().replace(n=5, **changes))
    return model, equilibrium(model, V0).q


def test_no_resistance_is_the_papers_step():
    model, q0 = _plant()
    it = DeaIntegrator(model, q0, V0=V0)
    assert not it.rc and it._step is integ_mod.step
    model, q0 = _plant(R_sq=1.0)
    assert DeaIntegrator(model, q0, V0=V0).rc
    model, q0 = _plant(R_s=100.0)  # a source resistance needs a sheet resistance (a lumped R_s C: tiny R_sq)
    with pytest.raises(ParameterError, match="R_sq > 0"):
        DeaIntegrator(model, q0, V0=V0)


def test_vanishing_resistance_approaches_the_ideal_source():
    dt = 1.0 / 48000.0
    runs = []
    for R in (0.0, 1e-3):
        model, q0 = _plant(R_sq=R)
        it = DeaIntegrator(model, q0, rtol=1e-9, V0=V0)
        z = []
        for k in range(40):
            it.step(dt, V0 + 300.0 * np.sin(2 * np.pi * 1000.0 * k * dt))
            z.append(it.state.q[-1] - q0[-1])
        runs.append(np.array(z))
    assert np.max(np.abs(runs[1] - runs[0])) < 1e-6 * np.max(np.abs(runs[0]))


def _blocked():
    model, q0 = _plant(R_sq=1e5, R_s=200.0, rho_e=1e12, M_e=1e9)
    line = ElectrodeLine.at(model, q0, V0)
    return model, q0, np.diag(1.0 / line.capacitances) @ line.ladder


def test_blocked_membrane_charges_as_the_ladder():
    model, q0, A = _blocked()
    it = DeaIntegrator(model, q0, rtol=1e-9, V0=V0)
    dV, t = 100.0, 0.0
    for tk in (2e-6, 1e-5, 5e-5, 2e-4):
        it.step(tk - t, V0 + dV)
        t = tk
        exact = V0 + dV - sla.expm(-A * tk) @ np.full(model.n, dV)
        assert np.max(np.abs(it.state.V_el - exact)) < 1e-6 * dV  # measured 1.8e-7
    assert np.max(np.abs(it.state.q - q0)) < 1e-12  # the mechanics held


@pytest.mark.parametrize("method, order", [("trbdf2", 2), ("esdirk3", 3)])
def test_convergence_order_in_the_step_size(method, order):
    model, q0, A = _blocked()
    T, dV = 1e-4, 100.0
    exact = V0 + dV - sla.expm(-A * T) @ np.full(model.n, dV)
    errors = []
    for h in (4e-6, 2e-6, 1e-6):
        it = DeaIntegrator(model, q0, rtol=0.1, h_max=h, method=method, V0=V0)  # fixed steps h
        it.state.h = h
        it.step(T, V0 + dV)
        errors.append(np.max(np.abs(it.state.V_el - exact)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - order) < 0.1), rates  # measured 2.01, 2.01 and 2.93, 2.96


def test_coupled_plant_against_the_voltage_form_by_radau():
    model, q0 = _plant(R_sq=1e6, R_s=1e3)
    N, dt = model.N, 2.5e-5
    it = DeaIntegrator(model, q0, rtol=1e-9, V0=V0)
    x = np.concatenate([q0, np.zeros(N), np.full(model.n, V0)])
    worst_z = worst_V = 0.0
    for k in range(8):
        Va = V0 + 200.0 + 300.0 * np.sin(2 * np.pi * 2000.0 * k * dt)
        it.step(dt, Va)
        x = solve_ivp(lambda t, y: rc_rhs(model, y, Va), (0.0, dt), x, method="Radau", rtol=1e-11,
                      atol=1e-14).y[:, -1]
        worst_z = max(worst_z, abs(it.state.q[-1] - x[N - 1]))
        worst_V = max(worst_V, np.max(np.abs(it.state.V_el - x[2 * N:])))
    moved = abs(x[N - 1] - q0[-1])
    assert moved > 1e-8
    assert worst_z < 1e-6 * moved and worst_V < 1e-5 * 200.0


def _held_linear_response(model, q0, line, dt):
    """The linear plant with the line as ``x' = A x + b dV_a``, ``x = [dq, dv, dV]``, and its exact
    zero-order-hold discretisation ``(Phi, Gamma)`` over ``dt``."""
    from conedea_plant.linear import linearize

    lin = linearize(model, V0)
    K, M, B = lin.stiffness.toarray(), lin.mass.toarray(), lin.damping.toarray()
    D, L, C = line.coupling, line.ladder, line.capacitances
    N, n = model.N, model.n
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((N, N)), np.eye(N), np.zeros((N, n))],
                  [-Mi @ K, -Mi @ B, Mi @ D],
                  [np.zeros((n, N)), -(D / C).T, -L / C[:, None]]])
    b = np.zeros(2 * N + n)
    b[2 * N] = line.conductances[0] / C[0]
    for f in (300.0, 5000.0):  # A, b is the line's linear plant: its response is ElectrodeLine's
        w = 2 * np.pi * f
        X = np.linalg.solve(1j * w * np.eye(2 * N + n) - A, b)
        dq, dV = line.response(lin.stiffness, lin.mass, lin.damping, model.disc, np.array([w]))
        assert np.allclose(X[:N], dq[0, :, 0], rtol=1e-8, atol=1e-9 * np.abs(dq[0, :, 0]).max())
        assert np.allclose(X[2 * N:], dV[0, :, 0], rtol=1e-8, atol=1e-12)
    Phi = sla.expm(A * dt)
    return Phi, np.linalg.solve(A, (Phi - np.eye(2 * N + n)) @ b)


def test_small_signal_response_against_the_linear_line():
    model, q0 = _plant(R_sq=1e6, R_s=2e3)  # the slowest time constant 0.22 ms: corner ~ 700 Hz
    line = ElectrodeLine.at(model, q0, V0)
    N, n, dt, a = model.N, model.n, 1.0 / 48000.0, 1.0
    Phi, Gamma = _held_linear_response(model, q0, line, dt)
    for f in (250.0, 1000.0, 3000.0, 8000.0):
        w = 2 * np.pi * f
        # the sampled steady state of the held drive V0 + a sin(w t_k): x_k = Re(X e^{j w t_k})
        X = np.linalg.solve(np.exp(1j * w * dt) * np.eye(2 * N + n) - Phi, Gamma) * (-1j * a)
        it = DeaIntegrator(model, q0, rtol=1e-9, V0=V0)
        st = it.state
        st.q[:], st.v[:], st.V_el[:] = q0 + X[:N].real, X[N:2 * N].real, V0 + X[2 * N:].real
        st.Q_el[:] = element_capacitance_gradients(model, st.q)[0] * st.V_el
        steps = int(round(6 * 48000.0 / f))  # six periods
        z, Q = [st.q[-1]], [st.Q_el.sum()]
        for k in range(steps):
            it.step(dt, V0 + a * np.sin(w * k * dt))
            z.append(st.q[-1])
            Q.append(st.Q_el.sum())
        t = dt * np.arange(steps + 1)
        s = (t - t.mean()) / t.max()  # a slow drift (the second-order mean force's transient) fitted out
        basis = np.column_stack([np.ones_like(t), s, s**2, s**3, np.cos(w * t), np.sin(w * t),
                                 np.cos(2 * w * t), np.sin(2 * w * t)])
        phasor = lambda y: (lambda c: c[4] - 1j * c[5])(np.linalg.lstsq(basis, np.array(y), rcond=None)[0])  # noqa: E731
        Q_lin = line.capacitances @ X[2 * N:] + line.coupling.sum(axis=1) @ X[:N]
        # the charge's phasor times j w is the current: amplitude and phase within 2e-5 (measured 2-6e-6)
        assert abs(phasor(Q) / Q_lin - 1.0) < 2e-5
        assert abs(phasor(z) / X[model.disc] - 1.0) < 2e-4  # measured 7e-6 .. 6e-5


def test_energy_balance():
    model, q0 = _plant(R_sq=1e7, R_s=1e4)
    p, g = model.params, 1.0 / ring_resistances(model)
    it = DeaIntegrator(model, q0, rtol=1e-10, V0=V0)
    st = it.state

    def stored():
        C = element_capacitance_gradients(model, st.q)[0]
        return model.kinetic_energy(st.v) + model.elastic_energy(st.q) + np.sum(st.Q_el**2 / (2.0 * C))

    def loss_rate(Va):
        drops = np.diff(np.concatenate([[Va], st.V_el]))
        return np.sum(g * drops**2) + st.v @ model.viscous(st.q, st.v)[0] + p.B_zn * st.v[-1] ** 2

    dt, S = 1.0 / 48000.0, 8
    simpson = np.array([1.0] + [4.0, 2.0] * (S // 2 - 1) + [4.0, 1.0]) * (dt / S) / 3.0
    E0, delivered, lost = stored(), 0.0, 0.0
    for k in range(48):
        Va = V0 + 300.0 * np.sin(2 * np.pi * 1000.0 * k * dt)
        Q_before, rates = st.Q_el.sum(), [loss_rate(Va)]
        for _ in range(S):  # the held Va over S sub-steps: Simpson's rule on the losses
            it.step(dt / S, Va)
            rates.append(loss_rate(Va))
        lost += simpson @ np.array(rates)
        delivered += Va * (st.Q_el.sum() - Q_before)  # exact: the charge is conserved
    # measured 1.8e-8 at S = 8 (2.9e-7 at S = 4: Simpson's h^4, not the integrator)
    assert abs(delivered - (stored() - E0) - lost) < 2e-7 * lost
