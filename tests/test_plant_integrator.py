"""The compiled integrator of the plant core, without FMI."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.banded import Band
from conedea_plant.integrator import (METHODS, DeaIntegrator, IntegrationError, band_lu,
                                      band_lu_solve, element_outputs)
from conedea_plant.radiator import normal_projection, radiator_geometry
from conedea_plant.statics import equilibrium


@pytest.fixture(scope="module")
def model():
    return ConeDEA(default_parameters())


@pytest.fixture(scope="module")
def eq1500(model):
    return equilibrium(model, 1500.0)


@pytest.mark.parametrize("N", [1, 2, 5, 9, 40])
def test_band_lu_solves_like_dense(N):
    rng = np.random.default_rng(N)
    A = np.zeros((N, N))
    for d in range(-3, 4):
        i = np.arange(max(0, -d), min(N, N - d))
        A[i, i + d] = rng.normal(size=i.size)
    A[np.arange(N), np.arange(N)] *= 0.1  # weak diagonal: pivoting is needed
    b = rng.normal(size=N)
    W = np.empty((N, 10))
    piv = np.empty(N, dtype=np.int64)
    assert band_lu(Band.from_dense(A).ab, W, piv)
    x = b.copy()
    band_lu_solve(W, piv, x)
    # backward-stable elimination: residual at round-off times the condition number
    assert np.linalg.norm(A @ x - b) <= 1e-10 * np.linalg.cond(A) * np.linalg.norm(b)


@pytest.mark.parametrize("name", list(METHODS))
def test_tableaux_order_conditions(name):
    A, b, bhat, p, phat = METHODS[name]
    c = A.sum(axis=1)
    conditions = [(1, lambda w: w.sum() - 1), (2, lambda w: w @ c - 0.5),
                  (3, lambda w: w @ c**2 - 1 / 3), (3, lambda w: w @ (A @ c) - 1 / 6)]
    for order, cond in conditions:  # exact rational identities: round-off only
        if order <= p:
            assert abs(cond(b)) < 1e-14
        if order <= phat:
            assert abs(cond(bhat)) < 1e-14
    assert np.allclose(np.diag(A)[1:], A[1, 1]) and A[0, 0] == 0.0  # ESDIRK, one LU per step
    assert np.array_equal(A[-1], b)  # stiffly accurate
    # L-stable: the stability function R(z) -> 0 as z -> -inf, R = 1 + z b^T (I - z A)^-1 1
    z = -1e8
    R = 1 + z * b @ np.linalg.solve(np.eye(len(b)) - z * A, np.ones(len(b)))
    assert abs(R) < 1e-6


def reference(model, q0, V, T, t_eval):
    N = model.N
    return solve_ivp(lambda t, x: model.rhs(t, x, (V, 0.0)), (0.0, T), np.concatenate([q0, np.zeros(N)]),
                     method="Radau", rtol=1e-11, atol=1e-15, t_eval=t_eval,
                     jac=lambda t, x: model.rhs_jacobian(t, x, (V, 0.0)).toarray())


@pytest.mark.parametrize("method", list(METHODS))
def test_error_decreases_with_the_tolerance(model, eq1500, method):
    T = 1e-3
    ref = reference(model, eq1500.q, 2000.0, T, [T]).y[:, -1]
    span = model.params.r_o - model.params.r_i
    errors = []
    for rtol in (1e-4, 1e-6, 1e-8):
        it = DeaIntegrator(model, eq1500.q, rtol=rtol, method=method)
        it.step(T, 2000.0)  # one communication interval: the integrator chooses its own steps
        errors.append(np.max(np.abs(it.state.q - ref[:model.N])) / span)
        # global error within 100 rtol (local error control, ~100 steps), see test_fmu_dea
        assert errors[-1] <= 100 * rtol
    assert errors[2] < errors[0] / 100  # tolerance proportionality over 4 decades (at least 2)


@pytest.fixture(scope="module")
def step_reference_4ms(model, eq1500):
    return reference(model, eq1500.q, 2000.0, 4e-3, [4e-3]).y[:, -1]


@pytest.mark.parametrize("h", [1e-6, 1.0 / 48000.0, 1e-3])
def test_any_communication_step_is_stable(model, eq1500, step_reference_4ms, h):
    T = 4e-3
    it = DeaIntegrator(model, eq1500.q, rtol=1e-5)
    for _ in range(int(round(T / h))):
        it.step(h, 2000.0)
    ref = step_reference_4ms
    span = model.params.r_o - model.params.r_i
    assert np.max(np.abs(it.state.q - ref[:model.N])) <= 100 * 1e-5 * span


def test_energy_conserved_without_damping(model):
    params = model.params.replace(eta=0.0, B_zn=0.0)
    m = ConeDEA(params)
    eq = equilibrium(m, 1500.0)
    V = 2000.0  # released from the 1500 V equilibrium: oscillates about the 2000 V one
    rtol = 1e-8
    it = DeaIntegrator(m, eq.q, rtol=rtol, method="esdirk3")
    x0 = np.concatenate([eq.q, np.zeros(m.N)])
    E0 = m.energy(x0, V)
    K_max = 0.0
    drift = 0.0
    for _ in range(100):
        it.step(2e-5, V)
        x = np.concatenate([it.state.q, it.state.v])
        drift = max(drift, abs(m.energy(x, V) - E0))
        K_max = max(K_max, m.kinetic_energy(it.state.v))
    # K + U_m - V^2 C/2 is conserved by the equations; the integrator's error (bounded by the
    # tolerance per step, ~100 steps) changes it by at most ~100 rtol of the energy exchanged
    # (measured 9 rtol at rtol = 1e-8, 7 rtol at 1e-6)
    assert drift <= 100 * rtol * K_max


def test_element_outputs_match_the_radiator_projection(model, eq1500):
    rng = np.random.default_rng(1)
    q = eq1500.q + 1e-4 * rng.normal(size=model.N)
    v, a = rng.normal(size=model.N), rng.normal(size=model.N)
    n = model.n
    out = [np.empty(n) for _ in range(4)] + [np.empty(n + 1) for _ in range(4)]
    element_outputs(q, v, a, n, model.params.r_o, model.params.r_i, *out)
    geo = radiator_geometry(model, q)
    # the same formulas evaluated in another order: round-off
    assert np.allclose(out[0], normal_projection(model, q) @ a, rtol=1e-13, atol=1e-13)
    assert np.allclose(out[1], model.element_areas(q), rtol=1e-13)
    assert np.allclose(out[2], geo.r_mid, rtol=1e-13) and np.allclose(out[3], geo.z_mid, rtol=1e-13)
    r, z = model.nodes(q)
    assert np.array_equal(out[4], r) and np.array_equal(out[5], z)


def test_fold_is_reported_and_state_kept(model, eq1500):
    it = DeaIntegrator(model, eq1500.q)
    q_before = it.state.q.copy()
    with pytest.raises(IntegrationError, match="element .* folded"):
        it.step(1e-3, 30000.0)
    assert np.array_equal(it.state.q, q_before)


def test_bad_settings_are_refused(model, eq1500):
    for kwargs, word in (({"rtol": 0.0}, "rtol"), ({"h_max": -1.0}, "h_max"), ({"method": "rk4"}, "rk4")):
        with pytest.raises(ValueError, match=word):
            DeaIntegrator(model, eq1500.q, **kwargs)


@pytest.mark.parametrize("n", [1, 2, 5, 12])
def test_fused_force_equals_generalized_force(n):
    from conedea_plant.integrator import force

    m = ConeDEA(default_parameters().replace(n=n))
    rng = np.random.default_rng(n)
    q = m.cone_state(8e-3) + 2e-4 * rng.normal(size=m.N)
    v = rng.normal(size=m.N)
    p = m.params
    out = np.empty(m.N)
    force(q, v, 1700.0, 0.3, m.n, p.r_o, p.r_i, m.H, m.Sig, m.Omega, m.cap, p.lambda_p, p.C10, p.C20,
          p.C30, p.k_e, p.l_e, p.eta, p.B_zn, m.dof, out)
    ref = m.generalized_force(q, v, 1700.0, 0.3)
    # the same sums in another order: round-off relative to the largest term
    assert np.max(np.abs(out - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_plant_outputs_layout_and_capacitance(model, eq1500):
    from conedea_plant.integrator import output_size, plant_outputs

    rng = np.random.default_rng(3)
    q = eq1500.q + 1e-4 * rng.normal(size=model.N)
    v, a = rng.normal(size=model.N), rng.normal(size=model.N)
    p, n = model.params, model.n
    y = np.empty(output_size(n))
    plant_outputs(q, v, a, n, p.r_o, p.r_i, model.H, model.Sig, model.Omega, model.cap, p.lambda_p, y)
    assert y[-1] == pytest.approx(model.capacitance(q), rel=1e-13)  # Eq. 6 both ways: round-off
    r, z = model.nodes(q)
    e0 = 4 * n
    assert np.array_equal(y[e0:e0 + n + 1], r) and np.array_equal(y[e0 + n + 1:e0 + 2 * n + 2], z)
    assert np.allclose(y[:n], normal_projection(model, q) @ a, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("method", list(METHODS))
def test_observed_order_of_convergence(model, eq1500, method):
    """Fixed steps (h_max, a loose tolerance that rejects nothing): error ~ h^p."""
    T = 2e-4
    ref = reference(model, eq1500.q, 2000.0, T, [T]).y[:model.N, -1]
    hs = np.array([T / 8, T / 16, T / 32, T / 64])
    errors = []
    for h in hs:
        it = DeaIntegrator(model, eq1500.q, rtol=0.1, h_max=h, method=method)
        it.state.h = h
        it.step(T, 2000.0)
        assert it.state.stats[0] == round(T / h) and it.state.stats[1] == 0  # fixed steps indeed
        errors.append(np.max(np.abs(it.state.q - ref)))
    order = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    # measured 2.005 (TR-BDF2) and 3.001 (ESDIRK3): the asymptotic range, the Radau reference
    # (rtol 1e-11 of |q| ~ 1e-2 m: ~1e-13 m) some 30 times below the smallest error (3.7e-12 m)
    assert order == pytest.approx(METHODS[method][3], abs=0.15)
