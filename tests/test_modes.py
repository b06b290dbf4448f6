"""Linearisation and eigenmodes (Eqs. 18-19): the flat annulus against Bessel's exact frequencies with
the observed order of convergence, and the default speaker as the paper describes it."""

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import brentq
from scipy.special import j0, y0

from conftest import equibiaxial_psi_1
from conedea_plant import ConeDEA
from conedea_plant.linear import PUMPING, RADIAL, TRANSVERSE, linearize, modes


def annulus_wavenumbers(a, b, count):
    """The first ``count`` roots k of J0(ka) Y0(kb) - J0(kb) Y0(ka) (fixed inner and outer edges)."""
    f = lambda k: j0(k * a) * y0(k * b) - j0(k * b) * y0(k * a)
    grid = np.linspace(1e-3, (count + 2) * np.pi / (b - a), 20000)
    values = f(grid)
    roots = [brentq(f, grid[i], grid[i + 1]) for i in np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))]
    return np.array(roots[:count])


def flat_transverse_frequencies(params, n, count):
    """Transverse frequencies [Hz] of the flat pre-stretched annulus with the disc held fixed."""
    model = ConeDEA(params.replace(k_e=0.0, n=n))
    lin = linearize(model, 0.0)
    z = np.arange(1, 2 * n - 2, 2)  # z_1..z_{n-1}: the disc z_n is held
    K = lin.stiffness.toarray()[np.ix_(z, z)]
    M = lin.mass.toarray()[np.ix_(z, z)]
    w2 = eigh(K, M, eigvals_only=True)
    return np.sqrt(w2[:count]) / (2 * np.pi)


def test_flat_annulus_converges_to_bessel_frequencies_at_second_order(table1):
    p = table1
    lam = p.lambda_p
    psi_1 = equibiaxial_psi_1(p)
    tension = p.t0 * psi_1 / lam  # N/m: true stress lambda Psi_1 times the thickness t0/lambda^2
    density = p.rho_e * p.t0 / lam**2  # kg/m^2
    wave_speed = np.sqrt(tension / density)
    exact = wave_speed * annulus_wavenumbers(p.r_i, p.r_o, 4) / (2 * np.pi)
    ns = [10, 20, 40, 80]
    errors = np.array([np.abs(flat_transverse_frequencies(p, n, 4) - exact) / exact for n in ns])
    orders = np.log2(errors[:-1] / errors[1:])
    print("\nflat annulus, exact f [Hz]:", np.round(exact, 2))
    for n, e in zip(ns, errors):
        print(f"  n = {n:3d}: relative errors", " ".join(f"{v:.2e}" for v in e))
    print("  observed orders:", np.array2string(orders, precision=3))
    # linear elements with a consistent mass: frequencies converge from above at order 2
    assert np.all(flat_transverse_frequencies(p, 80, 4) > exact)
    assert np.all((orders > 1.9) & (orders < 2.1))
    assert np.all(errors[-1] < 2e-3)


def test_the_default_speaker_as_the_paper_describes_it(model5):
    """Sect. 4.2: 8 of the 9 modes below 3 kHz, mode 1 pumping, modes 2, 4, 6, 7 transverse and 3, 5, 8
    radial. Nothing is tuned to this: it is a check of the model against the paper."""
    for bias in (0.0, 1500.0):
        md = modes(linearize(model5, bias))
        assert md.frequencies_hz.size == 9
        assert np.sum(md.frequencies_hz < 3000.0) == 8
        expected = {1: PUMPING, 2: TRANSVERSE, 3: RADIAL, 4: TRANSVERSE, 5: RADIAL, 6: TRANSVERSE,
                    7: TRANSVERSE, 8: RADIAL}
        assert {i: md.kinds[i - 1] for i in expected} == expected
        # "in all of the other modes, the central disc does not move"
        assert np.all(md.disc_energy_fraction[1:] < 0.01)


def test_bias_lowers_the_natural_frequencies(model5):
    """Sect. 4.2: a higher bias reduces the membrane stress and the natural frequencies."""
    f0 = modes(linearize(model5, 0.0)).frequencies_hz
    f1 = modes(linearize(model5, 1500.0)).frequencies_hz
    f2 = modes(linearize(model5, 2500.0)).frequencies_hz
    assert np.all(f1 < f0) and np.all(f2 < f1)


def test_shapes_are_mass_normalised_and_diagonalise_the_stiffness(model5):
    lin = linearize(model5, 1500.0)
    md = modes(lin)
    phi = md.shapes
    M, K = lin.mass.toarray(), lin.stiffness.toarray()
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(phi.shape[1]), atol=1e-9)
    np.testing.assert_allclose(phi.T @ K @ phi, np.diag(md.angular_frequencies**2),
                               atol=1e-9 * md.angular_frequencies[-1] ** 2)


def test_pumping_frequency_is_that_of_the_disc_on_the_condensed_stiffness(model5):
    """The pumping mode: the disc mass on the statically condensed stiffness, slightly lowered by the
    membrane's share of the moving mass (at most its whole mass)."""
    lin = linearize(model5, 1500.0)
    K = lin.stiffness.toarray()
    k_cond = K[-1, -1] - K[-1, :-1] @ np.linalg.solve(K[:-1, :-1], K[:-1, -1])
    f1 = modes(lin).frequencies_hz[0]
    p = model5.params
    upper = np.sqrt(k_cond / p.M_e) / (2 * np.pi)
    lower = np.sqrt(k_cond / (p.M_e + p.membrane_mass)) / (2 * np.pi)
    assert lower < f1 < upper


def test_linearised_forcing_is_v0_times_dc_dq(model5):
    """docs/model.md, misprint 3: d = V0 dV dC/dq; checked as the derivative of the static force (V^2/2) dC/dq
    with respect to V at V0, by central differences."""
    lin = linearize(model5, 1500.0)
    q0 = lin.equilibrium.q
    dV = 1.0
    force = lambda V: 0.5 * V**2 * model5.capacitance_gradient(q0)
    np.testing.assert_allclose(lin.d_voltage, (force(1500.0 + dV) - force(1500.0 - dV)) / (2 * dV), rtol=1e-9)


def test_a_numerically_singular_mass_matrix_is_refused_in_one_line(capsys):
    # rho_e = 1e-300 kg/m^3 makes the membrane's mass entries subnormal: LAPACK returns no modes at
    # all (it answered an empty list with exit 0 before); the refusal names the masses
    from conedea.cli import main

    assert main(["modes", "--set", "rho_e=1e-300"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "numerically singular" in err[0] and "rho_e" in err[0]
