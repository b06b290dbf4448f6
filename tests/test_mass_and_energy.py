"""Kinetic energy and the constant mass matrix (Eqs. 3-4) against a second formulation, and the
energy balance of the nonlinear motion (Eq. 10): conserved without damping, dissipated by it."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conedea_plant import ConeDEA
from conedea_plant.statics import equilibrium


@pytest.mark.parametrize("n", [1, 3, 5, 40])
def test_rigid_axial_translation_carries_the_total_mass(table1, n):
    model = ConeDEA(table1.replace(n=n))
    M = model.node_mass_matrix()
    ones_z = np.zeros(2 * n + 2)
    ones_z[1::2] = 1.0
    ones_r = np.zeros(2 * n + 2)
    ones_r[0::2] = 1.0
    membrane = table1.rho_e * table1.t0 / table1.lambda_p**2 * np.pi * (table1.r_o**2 - table1.r_i**2)
    assert ones_z @ M @ ones_z == pytest.approx(membrane + table1.M_e, rel=1e-13)
    assert ones_r @ M @ ones_r == pytest.approx(membrane, rel=1e-13)  # the disc does not move radially
    assert ones_r @ M @ ones_z == 0.0


def test_kinetic_energy_equals_quadrature_of_eq4(model5, rng):
    """1/2 v^T M v against Gauss-Legendre quadrature of Eq. 4: the linearly interpolated velocity
    field integrated with the weight 2 pi R over each element (exact for this cubic integrand)."""
    model = model5
    p = model.params
    v = rng.standard_normal(model.N)
    vr, vz = model.edge_displacements(v)
    x, w = np.polynomial.legendre.leggauss(4)
    mu = p.rho_e * p.t0 / p.lambda_p**2
    energy = 0.5 * p.M_e * v[model.disc] ** 2
    for k in range(model.n):
        Ra, Rb = model.R[k], model.R[k + 1]
        R = 0.5 * (Ra + Rb) + 0.5 * (Ra - Rb) * x
        s = (Ra - R) / (Ra - Rb)  # 0 at the outer edge, 1 at the inner edge
        vrk = vr[k] + (vr[k + 1] - vr[k]) * s
        vzk = vz[k] + (vz[k + 1] - vz[k]) * s
        energy += 0.5 * mu * np.sum(w * 0.5 * (Ra - Rb) * (vrk**2 + vzk**2) * 2 * np.pi * R)
    assert model.kinetic_energy(v) == pytest.approx(energy, rel=1e-13)


def test_mass_matrix_is_symmetric_positive_definite_and_banded(model5):
    M = model5.mass.toarray()
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    i, j = np.nonzero(M)
    assert np.max(np.abs(i - j)) <= 3


def _integrate(model, x0, V, t_end, rtol):
    sol = solve_ivp(lambda t, x: model.rhs(t, x, (V, 0.0)), (0.0, t_end), x0, method="DOP853",
                    rtol=rtol, atol=1e-14, dense_output=False, t_eval=np.linspace(0, t_end, 200))
    assert sol.success
    return sol


def test_undamped_motion_conserves_energy(table1):
    """eta = B_zn = 0 at constant voltage: K + U_m - V^2 C/2 is a constant of the motion."""
    model = ConeDEA(table1.replace(eta=0.0, B_zn=0.0))
    V = 1500.0
    eq = equilibrium(model, V)
    x0 = np.concatenate([eq.q, np.zeros(model.N)])
    x0[model.disc] += 1.5e-3  # a large pumping amplitude ...
    x0[1] -= 0.3e-3  # ... and a membrane disturbance
    sol = _integrate(model, x0, V, 0.03, rtol=1e-11)
    energies = np.array([model.energy(x, V) for x in sol.y.T])
    kinetic = np.array([model.kinetic_energy(x[model.N:]) for x in sol.y.T])
    drift = np.max(np.abs(energies - energies[0]))
    # the exchange between kinetic and potential energy is large, the drift is at the tolerance
    assert np.ptp(kinetic) > 1e-5
    assert drift < 1e-8 * np.ptp(kinetic)


def test_damped_motion_dissipates_at_the_rate_of_eq8(model5):
    """dE/dt = -(v^T J^T D J v + B_zn zdot_n^2) along the motion, and E decreases."""
    model = model5
    V = 1500.0
    eq = equilibrium(model, V)
    x0 = np.concatenate([eq.q, np.zeros(model.N)])
    x0[model.disc] += 1e-3
    x0[3] += 0.2e-3
    sol = solve_ivp(lambda t, x: model.rhs(t, x, (V, 0.0)), (0.0, 0.004), x0, method="Radau",
                    jac=lambda t, x: model.rhs_jacobian(t, x, (V, 0.0)).toarray(), rtol=1e-9, atol=1e-12,
                    dense_output=True)
    assert sol.success
    t = np.linspace(0.0005, 0.0035, 7)
    dt = 1e-6
    for ti in t:
        e_plus = model.energy(sol.sol(ti + dt), V)
        e_minus = model.energy(sol.sol(ti - dt), V)
        x = sol.sol(ti)
        q, v = x[: model.N], x[model.N:]
        f_visc, _, _ = model.viscous(q, v)
        power = v @ f_visc + model.params.B_zn * v[model.disc] ** 2
        assert (e_plus - e_minus) / (2 * dt) == pytest.approx(-power, rel=1e-4)
    energies = [model.energy(sol.sol(ti), V) for ti in np.linspace(0, 0.004, 40)]
    assert np.all(np.diff(energies) < 0)
