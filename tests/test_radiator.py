"""The on-axis radiator (Eqs. 11-15) against the exact pressure of a baffled annulus and piston, in the
frequency and the time domain, and the time-domain retardation against the frequency kernel."""

import numpy as np
import pytest
from scipy.integrate import quad

from conedea_plant import ConeDEA
from conedea_plant.radiator import (RadiatorGeometry, disc_kernel, element_transfer, pressure_kernel,
                                    radiator_geometry, retarded_pressure, spl, spl_of_signal)
from conedea_plant.statics import equilibrium

RHO0, C0 = 1.2, 343.0


def flat_annulus(a, b, n):
    """n flat rings between the radii a < b in the baffle plane, normals towards the listener."""
    edges = np.linspace(b, a, n + 1)
    r_mid = 0.5 * (edges[:-1] + edges[1:])
    area = np.pi * (edges[:-1] ** 2 - edges[1:] ** 2)
    normal = np.tile([0.0, -1.0], (n, 1))
    return RadiatorGeometry(area, r_mid, np.zeros(n), normal, 0.0)


def exact_annulus(omega, a, b, h):
    """Baffled rigid annulus, on axis, per unit normal acceleration:
    rho0 int_a^b e^{-jkd} / (2 pi d) 2 pi rho d rho = rho0 (e^{-jk d_a} - e^{-jk d_b}) / (j k)."""
    k = omega / C0
    return RHO0 * (np.exp(-1j * k * np.hypot(h, a)) - np.exp(-1j * k * np.hypot(h, b))) / (1j * k)


def test_flat_rigid_annulus_converges_to_the_exact_pressure_at_second_order():
    a, b, h = 16.5e-3, 36e-3, 1.0
    omega = 2 * np.pi * np.array([100.0, 1000.0, 3000.0, 10000.0])
    errors = []
    for n in (5, 10, 20, 40):
        p = element_transfer(flat_annulus(a, b, n), omega, h, RHO0, C0).sum(axis=1)
        errors.append(np.abs(p - exact_annulus(omega, a, b, h)) / np.abs(exact_annulus(omega, a, b, h)))
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(errors[0] < 1e-3)  # midpoint rings: tiny error even for 5 elements at 1 m
    assert np.all(np.abs(orders - 2.0) < 0.1)  # the midpoint rule is second order


def test_flat_source_direct_and_image_merge_into_the_baffled_kernel():
    geo = flat_annulus(0.0165, 0.036, 3)
    omega = np.array([2 * np.pi * 500.0])
    T = element_transfer(geo, omega, 1.0, RHO0, C0)
    d = np.hypot(geo.r_mid, 1.0)
    np.testing.assert_allclose(T[0], RHO0 * geo.area * np.exp(-1j * omega[0] * d / C0) / (2 * np.pi * d), rtol=1e-14)


def test_disc_kernel_against_quadrature():
    h, radius = 0.99, 16.5e-3
    for f in (1.0, 2000.0, 20000.0):
        k = 2 * np.pi * f / C0
        integrand = lambda rho, part: part(np.exp(-1j * k * np.hypot(h, rho)) / (4 * np.pi * np.hypot(h, rho)) * 2 * np.pi * rho)
        ref = quad(integrand, 0, radius, args=(np.real,), epsabs=1e-16)[0] + 1j * quad(integrand, 0, radius, args=(np.imag,), epsabs=1e-16)[0]
        assert disc_kernel(np.array([2 * np.pi * f]), h, radius, C0)[0] == pytest.approx(ref, rel=1e-9)
    # the k -> 0 limit: S / (4 pi h) to leading order
    assert disc_kernel(np.array([0.0]), h, radius, C0)[0].real == pytest.approx(radius**2 / (4 * h), rel=1e-3)


def test_a_piston_accelerating_towards_the_listener_radiates_positive_pressure(model5):
    """Sign convention: the disc in harmonic motion dz_n = +1 m e^{jwt} (amplitude away from the
    listener) accelerates towards the listener with -zddot_n = +w^2 at t = 0; at low frequency the
    baffled piston's p_hat = rho0 w^2 pi r_i^2 / (2 pi h_r) e^{-j k h_r}: positive, delayed by h_r/c0."""
    eq = equilibrium(model5, 0.0)
    omega = np.array([2 * np.pi * 5.0])
    dq = np.zeros(model5.N)
    dq[model5.disc] = 1.0  # the disc alone, the membrane held
    p_disc = (pressure_kernel(model5, eq.q, omega, disc=True) - pressure_kernel(model5, eq.q, omega))[0] @ dq
    p = model5.params
    expected = RHO0 * omega[0] ** 2 * np.pi * p.r_i**2 / (2 * np.pi * p.h_r)
    # the disc sits 10 mm behind the baffle: direct and image distances differ by +-1 %, which
    # changes the sum of their 1/d by ~1e-4 and their mean phase not at all
    assert abs(p_disc) == pytest.approx(expected, rel=1e-3)
    assert np.angle(p_disc) == pytest.approx(-omega[0] * p.h_r / p.c0, abs=1e-4)


def test_time_domain_retardation_of_a_flat_annulus_pulse():
    """A flat rigid annulus with a smooth velocity pulse u(t): exactly
    p(t) = rho0 c0 [u(t - d_a/c0) - u(t - d_b/c0)], the delay of about 2.9 ms included."""
    a, b, h = 16.5e-3, 36e-3, 1.0
    geo = flat_annulus(a, b, 100)
    fs = 48000.0
    t = np.arange(0, 0.008, 1 / fs)
    t0, tau = 1e-3, 2.5e-4
    u = lambda s: 1e-3 * np.exp(-(((s - t0) / tau) ** 2))
    acc = u(t) * (-2 * (t - t0) / tau**2)
    a_hist = np.tile(acc[:, None], (1, geo.area.size))
    t_eval = np.linspace(0.0025, 0.0045, 400)
    p = retarded_pressure(t, a_hist, geo.area, geo.r_mid, geo.z_mid, t_eval, h, RHO0, C0, cubic=True)
    exact = RHO0 * C0 * (u(t_eval - np.hypot(h, a) / C0) - u(t_eval - np.hypot(h, b) / C0))
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(p - exact)) < 2e-3 * scale  # cubic interpolation of 48 kHz samples of a 0.25 ms pulse
    linear = retarded_pressure(t, a_hist, geo.area, geo.r_mid, geo.z_mid, t_eval, h, RHO0, C0, cubic=False)
    assert np.max(np.abs(linear - exact)) > np.max(np.abs(p - exact))  # cubic beats linear
    # before the first sound arrives the receptor is silent, and after the history it is unknown
    early = retarded_pressure(t, a_hist, geo.area, geo.r_mid, geo.z_mid, np.array([1e-3, 1.0]), h, RHO0, C0)
    assert early[0] == 0.0 and np.isnan(early[1])


def test_time_domain_equals_frequency_kernel_for_harmonic_motion_of_the_cone(model5):
    """Harmonic motion about the equilibrium cone: the time-domain radiator (retarded samples) and
    the frequency-domain kernel (exact phase delays) agree: two formulations of Eq. 11."""
    eq = equilibrium(model5, 1500.0)
    geo = radiator_geometry(model5, eq.q)
    rng = np.random.default_rng(3)
    a_hat = rng.standard_normal(model5.n) + 1j * rng.standard_normal(model5.n)  # normal accelerations
    f = 1234.0
    w = 2 * np.pi * f
    fs = 96000.0
    t = np.arange(0, 0.01, 1 / fs)
    a_hist = np.real(a_hat[None, :] * np.exp(1j * w * t)[:, None])
    t_eval = np.linspace(0.005, 0.009, 300)
    p_time = retarded_pressure(t, a_hist, geo.area, geo.r_mid, geo.z_mid, t_eval, 1.0, RHO0, C0)
    p_hat = element_transfer(geo, np.array([w]), 1.0, RHO0, C0)[0] @ a_hat
    p_freq = np.real(p_hat * np.exp(1j * w * t_eval))
    assert np.max(np.abs(p_time - p_freq)) < 1e-4 * np.abs(p_hat)  # cubic error at 78 samples/period


def test_moving_geometry_uses_the_emission_time_distance():
    """A point-like ring whose distance grows at a steady speed: the pressure at t is the sample
    emitted at t_e with t = t_e + d(t_e)/c0 (retarded time), not at t - d(t)/c0."""
    speed = 5.0  # m/s away from the listener
    t = np.linspace(0, 0.01, 2001)
    zm = speed * t
    area = np.full(1, 1e-4)
    acc = np.sin(2 * np.pi * 300 * t)[:, None]
    t_eval = np.array([0.006, 0.008])
    p = retarded_pressure(t, acc, area, np.array([0.0]), zm[:, None], t_eval, 1.0, RHO0, C0)
    # direct path d = 1 + v t_e: t = t_e (1 + v/c0) + 1/c0; image d' = 1 - v t_e
    te_direct = (t_eval - 1 / C0) / (1 + speed / C0)
    te_image = (t_eval - 1 / C0) / (1 - speed / C0)
    expected = sum(RHO0 * 1e-4 * np.sin(2 * np.pi * 300 * te) / (4 * np.pi * d)
                   for te, d in ((te_direct, 1 + speed * te_direct), (te_image, 1 - speed * te_image)))
    np.testing.assert_allclose(p, expected, rtol=1e-6)


def test_spl_definitions():
    assert spl(np.array([np.sqrt(2) * 20e-6]))[0] == pytest.approx(0.0, abs=1e-12)
    assert spl(np.array([2 * np.sqrt(2)]))[0] == pytest.approx(20 * np.log10(2 / 20e-6))
    t = np.linspace(0, 1, 48000, endpoint=False)
    assert spl_of_signal(np.sqrt(2) * np.sin(2 * np.pi * 100 * t)) == pytest.approx(20 * np.log10(1 / 20e-6), abs=1e-9)


def test_far_field_level_is_the_low_frequency_limit_of_the_retarded_kernel(model5):
    """The common-delay level differs from per-element retarded times by O(k a) in phase and
    O(zm / h_r) in amplitude: tiny at 100 Hz, larger at 3 kHz (where k r_o ~ 2)."""
    eq = equilibrium(model5, 1500.0)
    w = 2 * np.pi * np.array([100.0, 3000.0])
    dq = np.ones(model5.N)
    exact = pressure_kernel(model5, eq.q, w) @ dq
    far = pressure_kernel(model5, eq.q, w, level="far-field") @ dq
    err = np.abs(far - exact) / np.abs(exact)
    assert err[0] < 0.02 and err[1] > err[0]
    with pytest.raises(ValueError, match="unknown radiator level"):
        pressure_kernel(model5, eq.q, w, level="none")
