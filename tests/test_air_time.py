"""Air loading in the time domain (conedea_plant.air_time): the added-mass limit in the compiled
integrator against references that do not use it.

- the small-signal response against the exact sampled-data solution of the *linear analysis* with
  ``M + M_a`` (its own stiffness, damping and voltage forcing, Eq. 18; the held input discretised
  exactly by the matrix exponential): agreement to the integrator's tolerance;
- a ring-down of mode 2 against the eigenvalue of ``(K, M + M_a)`` and the frequency-dependent
  ``modes_in_air`` (520.3 Hz in vacuo -> 410.5 Hz in air);
- without damping, the energy with the air's kinetic energy ``v^T M_a v / 2`` is conserved;
- the dense LU against LAPACK.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import minimize_scalar

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.air_loading import air_load, modes_in_air
from conedea_plant.air_time import dense_lu, dense_lu_solve
from conedea_plant.integrator import DeaIntegrator
from conedea_plant.linear import linearize, modes

V0, H = 1500.0, 1.0 / 48000.0


@pytest.fixture(scope="module")
def lin():
    return linearize(ConeDEA(default_parameters()), V0)


@pytest.fixture(scope="module")
def added(lin):
    return air_load(lin.model, lin.equilibrium.q).added_mass()


def test_dense_lu_solves_like_lapack(rng):
    A = rng.standard_normal((9, 9)) + 3 * np.eye(9)
    b = rng.standard_normal(9)
    LU, piv, x = A.copy(), np.empty(9, dtype=np.int64), b.copy()
    assert dense_lu(LU, piv)
    dense_lu_solve(LU, piv, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12)
    assert not dense_lu(np.zeros((3, 3)), np.empty(3, dtype=np.int64))


def _held_sine_steady_state(lin, mass, f, amplitude):
    """The linear plant ``mass x'' + B x' + K x = d_V u`` under the held input ``u_k = A sin(w t_k)``
    sampled at ``t_k = k H``: ``x_k = Im(X e^{j w t_k})``, ``X = (e^{j w H} - Phi)^-1 Gamma A`` with
    ``Phi``, ``Gamma`` the exact zero-order-hold discretisation (matrix exponential)."""
    N = lin.model.N
    Mi = np.linalg.inv(mass)
    aug = np.zeros((2 * N + 1, 2 * N + 1))
    aug[:N, N:2 * N] = np.eye(N)
    aug[N:2 * N, :N] = -Mi @ lin.stiffness.toarray()
    aug[N:2 * N, N:2 * N] = -Mi @ lin.damping.toarray()
    aug[N:2 * N, 2 * N] = Mi @ lin.d_voltage
    E = sla.expm(aug * H)
    z = np.exp(2j * np.pi * f * H)
    return np.linalg.solve(z * np.eye(2 * N) - E[:2 * N, :2 * N], E[:2 * N, 2 * N] * amplitude)


@pytest.mark.parametrize("f", [150.0, 350.0, 600.0, 2000.0])
def test_small_signal_response_is_the_linear_analysis_with_the_added_mass(lin, added, f):
    """z_disc of the nonlinear integrator with air loading at +-10 V about 1500 V, started on the
    linear steady state; the odd part ``(z(+A) - z(-A))/2`` removes the even orders (the DC shift and
    the second harmonic), leaving O((A/V0)^2) = 4e-5 relative. Measured max deviation over the record
    / |z_hat|: 1.9e-6 (150 Hz), 7.5e-6 (350), 2.1e-6 (600), 1.6e-6 (2000) at rtol = 1e-10; the same
    reference without M_a is off by 0.22 %, 17 %, 18 %, 3.2 % (mode 2 moves from 520 Hz to 409 Hz)."""
    model, qe, N, amp = lin.model, lin.equilibrium.q, lin.model.N, 10.0
    mass = lin.mass.toarray() + added
    X = _held_sine_steady_state(lin, mass, f, amp)
    w = 2 * np.pi * f
    steps = int(max(0.01, 5 / f) / H)
    tk = (np.arange(steps) + 1) * H
    z = np.zeros(steps)
    for sign in (1.0, -1.0):
        it = DeaIntegrator(model, qe + sign * X[:N].imag, sign * X[N:].imag, rtol=1e-10, air_loading=True)
        for k in range(steps):
            it.step(H, V0 + sign * amp * np.sin(w * k * H))
            z[k] += 0.5 * sign * (it.state.q[-1] - qe[-1])
    scale = abs(X[N - 1])
    assert np.max(np.abs(z - (X[N - 1] * np.exp(1j * w * tk)).imag)) <= 2e-5 * scale
    vacuo = _held_sine_steady_state(lin, lin.mass.toarray(), f, amp)[N - 1]
    assert np.max(np.abs(z - (vacuo * np.exp(1j * w * tk)).imag)) > 1e-3 * scale


def _ring_down_frequency(model, qe, shape, air, T=0.1):
    """Mode 2's frequency [Hz] from an undamped ring-down started along ``shape``: the maximum of the
    Hann-windowed spectrum of z_disc near 300-600 Hz (the other modes lie at 34 Hz and 819 Hz)."""
    it = DeaIntegrator(model, qe + 1e-7 * shape / np.max(np.abs(shape)), rtol=1e-9, air_loading=air)
    steps = int(round(T / H))
    z = np.empty(steps)
    for k in range(steps):
        it.step(H, V0)
        z[k] = it.state.q[-1] - qe[-1]
    t = (np.arange(steps) + 1) * H
    window = np.hanning(steps)

    def power(f):
        return -abs(np.sum(window * (z - z.mean()) * np.exp(-2j * np.pi * f * t)))

    grid = np.arange(300.0, 600.0, 1.0)
    start = grid[np.argmin([power(f) for f in grid])]
    return minimize_scalar(power, bracket=(start - 1, start, start + 1), tol=1e-10).x


def test_mode_2_shifts_in_the_time_domain_as_in_the_frequency_domain(lin, added):
    """Without damping, a ring-down along the in-vacuo mode 2: 520.3 Hz in vacuo; with air loading
    the added-mass eigenvalue 408.6 Hz (measured to 0.01 Hz), 0.5 % below the frequency-dependent
    modes_in_air's 410.5 Hz (M_a(w) falls with w: the added-mass limit's error at ka = 0.27)."""
    p = lin.model.params.replace(eta=0.0, B_zn=0.0)
    model = ConeDEA(p)
    undamped = linearize(model, V0)
    qe = undamped.equilibrium.q
    K, M = undamped.stiffness.toarray(), undamped.mass.toarray()
    shape = modes(undamped, count=2).shapes[:, 1]
    f_vacuo = np.sqrt(sla.eigh(K, M, eigvals_only=True, subset_by_index=[1, 1])[0]) / (2 * np.pi)
    f_added = np.sqrt(sla.eigh(K, M + added, eigvals_only=True, subset_by_index=[1, 1])[0]) / (2 * np.pi)
    f_full = modes_in_air(undamped, air_load(model, qe), count=2).frequencies_hz[1]
    assert f_vacuo == pytest.approx(520.3, abs=0.05) and f_full == pytest.approx(410.5, abs=0.05)
    assert _ring_down_frequency(model, qe, shape, False) == pytest.approx(f_vacuo, abs=0.05)
    measured = _ring_down_frequency(model, qe, shape, True)
    assert measured == pytest.approx(f_added, abs=0.05)
    assert measured == pytest.approx(f_full, rel=0.01)


def test_undamped_motion_conserves_the_energy_with_the_air(lin):
    """eta = B_zn = 0 at constant V: ``v^T (M + M_a) v / 2 + U_m - V^2 C / 2`` is conserved (the
    drift at rtol = 1e-9 measured 5e-7 of the kinetic energy's swing); leaving out the air's
    ``v^T M_a v / 2`` it is not (21 % of the swing: the air carries that much of it)."""
    model = ConeDEA(lin.model.params.replace(eta=0.0, B_zn=0.0))
    qe = linearize(model, V0).equilibrium.q
    q0 = qe.copy()
    q0[1::2] += 2e-4 * np.linspace(1.0, 0.3, q0[1::2].size)  # a large kick of every z
    it = DeaIntegrator(model, q0, rtol=1e-9, air_loading=True)
    Ma = it.added_mass
    total, plain, kinetic = [], [], []
    for _ in range(480):  # 10 ms
        it.step(H, V0)
        q, v = it.state.q, it.state.v
        pot = model.potential(q, V0, want_hessian=False)[0]
        kin = model.kinetic_energy(v)
        total.append(kin + 0.5 * v @ Ma @ v + pot)
        plain.append(kin + pot)
        kinetic.append(kin + 0.5 * v @ Ma @ v)
    swing = np.ptp(kinetic)
    assert swing > 0.0
    assert np.ptp(total) <= 1e-4 * swing
    assert np.ptp(plain) > 0.1 * swing
