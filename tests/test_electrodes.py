"""Electrode resistance and the amplifier's source resistance: the RC line (issue 15 item 2).

References, independent of the module under test:
- the slowest charging time of the line on a flat membrane against the continuum's
  tau = 2 R_sq c_A / kappa^2, J_0(kappa r_o) Y_1(kappa r_i) = Y_0(kappa r_o) J_1(kappa r_i), and its
  convergence order;
- the power balance (a conservation law): the amplifier's mean power equals the resistive loss of
  the line plus the viscous and disc damping of the motion;
- the limit R_sq, R_s -> 0: the paper's admittance and pressure (the line's own equations, not the
  paper's, solved);
- with R_sq = R_s = 0 no line is built and every result is the paper's.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import jv, yv

from conedea.analysis.linear import LinearPlant
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.electrodes import ElectrodeLine, element_capacitance_gradients

F = np.array([50.0, 300.0, 520.0, 1000.0, 2500.0])


def test_element_capacitances_add_up(model5):
    q = model5.cone_state(0.01)
    C, grad = element_capacitance_gradients(model5, q)
    assert C.sum() == pytest.approx(model5.capacitance(q), rel=1e-13)
    assert grad.sum(axis=1) == pytest.approx(model5.capacitance_gradient(q), rel=1e-12, abs=1e-20)


def _continuum_tau(p):
    f = lambda x: jv(0, x * p.r_o) * yv(1, x * p.r_i) - yv(0, x * p.r_o) * jv(1, x * p.r_i)  # noqa: E731
    xs = np.linspace(1.0, 400.0, 4000)
    v = f(xs)
    i = np.flatnonzero(v[:-1] * v[1:] < 0)[0]
    kappa = brentq(f, xs[i], xs[i + 1])
    c_A = p.epsilon * p.lambda_p**2 / p.t0  # F per m^2 of the flat pre-stretched membrane
    return 2 * p.R_sq * c_A / kappa**2


def test_slowest_charging_time_converges_to_the_continuum():
    base = default_parameters().replace(R_sq=1e5, k_e=0.0, l_e=0.0)
    exact = _continuum_tau(base)
    errors = []
    for n in (8, 16, 32):
        model = ConeDEA(base.replace(n=n))
        tau = ElectrodeLine.at(model, model.flat_state(), 0.0).time_constants()[0]
        errors.append(abs(tau - exact) / exact)
    order = np.log2(errors[0] / errors[1]), np.log2(errors[1] / errors[2])
    assert errors[-1] < 2e-3 and min(order) > 1.8, (errors, order)


def test_paper_estimate_of_the_charging_time():
    # the paper (Sect. 5): 100 kOhm/sq gives charging times of about 0.1 ms for a DEA like Table 1's
    from scipy.integrate import solve_ivp

    line = LinearPlant.at_bias(ConeDEA(default_parameters().replace(R_sq=1e5)), 1500.0).electrode_line
    t99 = line.charging_time(0.99)
    assert 0.05e-3 < t99 < 0.2e-3  # measured 0.097 ms (n = 5; 0.096 ms at n = 40)
    # the step response integrated in time (membrane held): C_k V_k' = ladder currents, V_a = 1
    g, C = line.conductances, line.capacitances

    def rhs(t, V):
        drop = np.diff(np.concatenate([[1.0], V]))  # V_k - V_{k-1}
        i_in = -g * drop
        return (i_in - np.append(i_in[1:], 0.0)) / C

    run = solve_ivp(rhs, (0, t99), np.zeros(C.size), method="Radau", rtol=1e-10, atol=1e-13)
    assert C @ run.y[:, -1] / C.sum() == pytest.approx(0.99, abs=1e-7)


def test_power_drawn_is_the_resistive_and_mechanical_loss():
    params = default_parameters().replace(R_sq=1e5, R_s=2e3)
    plant = LinearPlant.at_bias(ConeDEA(params), 1500.0)
    line = plant.electrode_line
    omega = 2 * np.pi * F
    dq, dV = line.response(plant.lin.stiffness, plant.lin.mass, plant.lin.damping, plant.model.disc, omega)
    dq_d, dV_d = line.response(plant.lin.stiffness.toarray(), plant.lin.mass.toarray(),
                               plant.lin.damping.toarray(), plant.model.disc, omega)
    assert dq == pytest.approx(dq_d, rel=1e-9) and dV == pytest.approx(dV_d, rel=1e-9)  # banded = dense
    Y = plant.admittance_response(F).frdata[0, 0]
    p_in = 0.5 * Y.real  # per V^2 of amplitude
    drop = np.concatenate([np.ones((F.size, 1)), dV[:, :, 0]], axis=1)
    p_res = 0.5 * np.sum(line.conductances * np.abs(np.diff(drop, axis=1)) ** 2, axis=1)
    B = plant.lin.damping.toarray()
    x = dq[:, :, 0]
    p_mech = 0.5 * omega**2 * np.einsum("fi,ij,fj->f", x.conj(), B, x).real
    assert p_in == pytest.approx(p_res + p_mech, rel=1e-9)
    assert np.all(p_res > 0) and np.all(p_mech > 0)


def test_vanishing_resistance_gives_the_paper_plant():
    model = ConeDEA(default_parameters())
    ideal = LinearPlant.at_bias(model, 1500.0)
    tiny = LinearPlant.at_bias(ConeDEA(default_parameters().replace(R_sq=1e-4)), 1500.0)
    assert ideal.electrode_line is None and tiny.electrode_line is not None
    for name in ("admittance_response", "pressure_response", "disc_response"):
        a, b = (getattr(pl, name)(F).frdata[0, 0] for pl in (ideal, tiny))
        assert b == pytest.approx(a, rel=1e-6), name


def test_resistance_lowers_the_treble():
    ideal = LinearPlant.at_bias(ConeDEA(default_parameters()), 1500.0)
    lossy = LinearPlant.at_bias(ConeDEA(default_parameters().replace(R_sq=1e6)), 1500.0)
    a, b = (pl.spl_curve(F, 200.0).spl_db for pl in (ideal, lossy))
    loss = a - b
    assert abs(loss[0]) < 0.05 and loss[-1] > 1.0 and np.all(np.diff(loss[1:]) > 0)


def test_without_resistance_every_result_is_the_papers():
    from conedea_plant.parameters import parameters_from_mapping

    values = default_parameters().as_dict()
    del values["R_sq"], values["R_s"]
    old = LinearPlant.at_bias(ConeDEA(parameters_from_mapping(values)), 1500.0)
    new = LinearPlant.at_bias(ConeDEA(default_parameters().replace(R_sq=0.0, R_s=0.0)), 1500.0)
    assert new.electrode_line is None
    for name in ("admittance_response", "pressure_response", "disc_response"):
        assert np.array_equal(getattr(new, name)(F).frdata, getattr(old, name)(F).frdata), name


def test_the_state_space_refuses_a_line_it_does_not_model():
    # (the periodic solver, the integrator and the FMUs have the line: tests/test_periodic_rc.py,
    # tests/test_rc_line.py, tests/test_fmu_rc.py)
    model = ConeDEA(default_parameters().replace(R_sq=1e5))
    with pytest.raises(ValueError, match="ideal voltage source"):
        LinearPlant.at_bias(model, 1500.0).state_space()


def test_line_and_air_load_together():
    # the air load enters the line's mechanics: a vanishing line gives the air-loaded plant
    air = LinearPlant.at_bias(ConeDEA(default_parameters()), 1500.0, air_loading=True)
    both = LinearPlant.at_bias(ConeDEA(default_parameters().replace(R_sq=1e-4)), 1500.0, air_loading=True)
    a, b = (pl.pressure_response(F).frdata[0, 0] for pl in (air, both))
    assert b == pytest.approx(a, rel=1e-6)


def test_bode_current_reports_power_impedance_and_charging(capsys):
    import json

    from conedea.cli.app import main

    assert main(["bode", "--output", "current", "--set", "R_sq=1e5", "--fmin", "100", "--fmax", "3000",
                 "--points", "5", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    Y = np.array(res["magnitude"]) * np.exp(1j * np.radians(res["phase_deg"]))
    assert res["power_W_per_V2"] == pytest.approx(0.5 * Y.real, rel=1e-9)
    assert res["impedance_ohm"] == pytest.approx(1 / np.abs(Y), rel=1e-12)
    assert 0.05e-3 < res["charging_time_99_s"] < 0.2e-3


def test_time_domain_line_follows_the_linear_response():
    """The nonlinear RC plant (rc_rhs: the model's forces, the charge balance) integrated over one
    period from the linear steady state of a 1 V, 1 kHz drive about 1.5 kV returns to it (a second
    formulation of the linearisation, to the O(Va/V0) of the nonlinearity)."""
    from scipy.integrate import solve_ivp

    from conedea_plant.electrodes import rc_rhs

    model = ConeDEA(default_parameters().replace(R_sq=1e5, R_s=1e3))
    plant = LinearPlant.at_bias(model, 1500.0)
    f, a = 1000.0, 1.0
    w = 2 * np.pi * f
    dq, dV = plant.electrode_line.response(plant.lin.stiffness, plant.lin.mass, plant.lin.damping,
                                           model.disc, np.array([w]))
    xhat = np.concatenate([dq[0, :, 0], 1j * w * dq[0, :, 0], dV[0, :, 0]])
    x0 = np.concatenate([plant.q0, np.zeros(model.N), np.full(model.n, 1500.0)])
    lin = lambda t: x0 + a * np.imag(xhat * np.exp(1j * w * t))  # noqa: E731
    T = 1 / f
    run = solve_ivp(lambda t, x: rc_rhs(model, x, 1500.0 + a * np.sin(w * t)), (0, T), lin(0.0),
                    method="Radau", rtol=1e-10, atol=1e-14)
    assert run.success
    swing = a * np.abs(xhat)
    error = np.abs(run.y[:, -1] - lin(T))
    N, n = model.N, model.n
    for part in (slice(0, N), slice(N, 2 * N), slice(2 * N, 2 * N + n)):  # q, v, element voltages
        # measured 3.3e-4 (q), 1.0e-4 (v), 5e-8 (V_k): the O(Va / V0) = 6.7e-4 of the nonlinearity
        assert np.max(error[part]) <= 1e-3 * np.max(swing[part])
