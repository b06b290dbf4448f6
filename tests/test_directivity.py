"""Directivity (issue 15, item 3): on the axis it is the radiator's pressure to round-off; a flat rigid
piston reproduces the far-field pattern 2 J1(x)/x and the directivity index of the baffled piston; the
disc's edge-wave form equals its area integral (Gauss-Legendre radii of the ring kernel), also with the
receptor's foot at the rim; its time-domain sources reproduce it; the azimuthal quadrature converges
exponentially; the CLI's JSON keys."""

import json

import numpy as np
import pytest
from scipy.special import j1

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.directivity import (DirectivityError, azimuth_sources, directivity_index, disc_kernel_at,
                                       disc_sources, pressure_kernel_at, ring_kernel)
from conedea.cli import main
from conedea_plant.radiator import disc_kernel, pressure_kernel
from conedea_plant.statics import equilibrium

A, C0 = 0.036, 343.0


@pytest.fixture(scope="module")
def cone():
    model = ConeDEA(default_parameters())
    return model, equilibrium(model, 1500.0).q


@pytest.mark.parametrize("disc", [False, True])
def test_on_axis_equals_the_radiator(cone, disc):
    model, q = cone
    omega = 2 * np.pi * np.geomspace(20, 3000, 40)
    P0 = pressure_kernel(model, q, omega, disc=disc)
    P1 = pressure_kernel_at(model, q, omega, 0.0, disc=disc)
    assert np.max(np.abs(P1 - P0)) < (1e-14 if not disc else 1e-12) * np.max(np.abs(P0))


@pytest.mark.parametrize("ka", [1.0, 3.0, 8.0])
def test_flat_piston_far_field_pattern_and_directivity_index(ka):
    omega = np.array([ka * C0 / A])
    h = 1e5 * A  # far field: the Fraunhofer correction ~ ka a / h = 1e-5 ka

    def p(theta):
        return disc_kernel_at(omega, 0.0, A, h, theta, C0, n_phi=64)

    for th in (0.2, 0.7, 1.2, 1.5):
        x = ka * np.sin(th)
        assert abs(p(th)[0] / p(0.0)[0]) == pytest.approx(abs(2 * j1(x) / x), abs=1e-9)
    assert directivity_index(p)[0] == pytest.approx(10 * np.log10(ka ** 2 / (1 - j1(2 * ka) / ka)), abs=1e-6)


def disc_area_integral(omega, z_disc, radius, distance, theta, n_phi=96, n_r=96):
    """``int_disc G dS`` the direct way: the ring kernel over Gauss-Legendre radii (area 2 pi rho d rho)."""
    x, w = np.polynomial.legendre.leggauss(n_r)
    rho = 0.5 * radius * (x + 1)
    return ring_kernel(rho, np.full(n_r, z_disc), omega, distance, theta, C0, n_phi) @ (np.pi * rho * radius * w)


@pytest.mark.parametrize("deg", [0.0, 0.5, 0.94, 0.95, 2.0, 30.0, 60.0, 90.0])
def test_disc_edge_wave_equals_its_area_integral(deg):
    # h sin(theta) / r_i: 0.53 at 0.5 deg, 0.9995 and 1.005 at 0.94 and 0.95 deg (the receptor's foot
    # just inside and just outside the rim, where the edge weights peak), 60 at 90 deg
    omega = 2 * np.pi * np.array([100.0, 1000.0, 5000.0, 12000.0])  # k r_i up to 3.6
    r_i, h, z = 0.0165, 1.0, 0.004
    edge = disc_kernel_at(omega, z, r_i, h, np.radians(deg), C0)
    area = disc_area_integral(omega, z, r_i, h, np.radians(deg))
    # the area integral's own error is below 1e-13; measured 2e-14
    assert np.max(np.abs(edge - area) / np.abs(area)) < 1e-12
    if deg == 0.0:  # and the radiator's closed form on the axis
        ref = disc_kernel(omega, h + z, r_i, C0) + disc_kernel(omega, h - z, r_i, C0)
        assert np.max(np.abs(edge - ref) / np.abs(ref)) < 1e-11  # the closed form cancels: 7e-13


def test_disc_edge_weights_radiate_nothing_at_rest_and_are_continuous_across_the_rim():
    for deg in (0.0, 0.5, 0.95, 30.0, 90.0):  # a steady velocity: no pressure (the gains sum to 0)
        _, gain = disc_sources(0.004, 0.0165, 1.0, np.radians(deg), 12)
        assert abs(gain.sum()) < 1e-14
    # the direct wave vanishes as the foot leaves the disc; the edge wave takes over continuously
    x = 0.0165 / 1.0
    inside, outside = np.arcsin(x * (1 - 1e-9)), np.arcsin(x * (1 + 1e-9))
    omega = [2 * np.pi * 3000.0]
    a, b = (disc_kernel_at(omega, 0.004, 0.0165, 1.0, th, C0)[0] for th in (inside, outside))
    assert abs(a - b) < 1e-7 * abs(a)


def test_disc_time_domain_sources_reproduce_the_frequency_domain():
    """(rho0 c0 / 2) sum g u(t - d/c0) with a harmonic velocity u against rho0 a int G dS, a = j w u."""
    f, rho0, theta = 2500.0, 1.2, np.radians(40.0)
    dist, gain = disc_sources(0.003, 0.0165, 1.0, theta, 12)
    t_eval = np.linspace(0.0, 1 / f, 40, endpoint=False)
    p = 0.5 * rho0 * C0 * sum(g * np.cos(2 * np.pi * f * (t_eval - d / C0)) for d, g in zip(dist, gain))
    K = disc_kernel_at([2 * np.pi * f], 0.003, 0.0165, 1.0, theta, C0, n_phi=12)[0]
    p_ref = np.real(rho0 * 2j * np.pi * f * K * np.exp(2j * np.pi * f * t_eval))
    assert np.max(np.abs(p - p_ref)) < 1e-12 * np.max(np.abs(p_ref))


def test_azimuthal_quadrature_converges_exponentially(cone):
    model, q = cone
    omega = 2 * np.pi * np.array([3000.0, 10000.0])
    ref = pressure_kernel_at(model, q, omega, np.pi / 2, n_phi=256)
    errors = [np.max(np.abs(pressure_kernel_at(model, q, omega, np.pi / 2, n_phi=n) - ref)) / np.max(np.abs(ref))
              for n in (4, 6, 8, 12, 16)]
    # 10 kHz at 90 deg: k rm ~ 6.6 rad of phase around the ring; the error falls like J_{2 n}(k rm)
    assert errors[-1] < 1e-13
    assert all(b < a / 50 for a, b in zip(errors[:-2], errors[1:-1]))


def test_time_domain_sources_reproduce_the_frequency_domain_off_axis():
    """Retarded times of the azimuth sources (a harmonic acceleration sampled in time) against G."""
    r, z, S = np.array([0.03, 0.02]), np.array([0.004, 0.012]), np.array([2e-4, 1e-4])
    h, theta, f, rho0 = 1.0, 1.0, 1500.0, 1.2
    dist, weight = azimuth_sources(r, z, S, h, theta)
    t = np.arange(-0.01, 0.01, 1 / (96 * f))
    a = np.cos(2 * np.pi * f * t)
    t_eval = np.linspace(0.0, 1 / f, 50, endpoint=False)
    # each source contributes rho0 w a(t - d/c0) / (4 pi d), a sampled and interpolated in arrival time
    p = np.zeros_like(t_eval)
    for k in range(2):
        for j in range(dist.shape[1]):
            arrival = t + dist[k, j] / C0
            p += rho0 * weight[k, j] / (4 * np.pi * dist[k, j]) * np.interp(t_eval, arrival, a)
    G = ring_kernel(r, z, [2 * np.pi * f], h, theta, C0)[0]
    p_ref = np.real(rho0 * (G * S).sum() * np.exp(2j * np.pi * f * t_eval))
    # linear interpolation of 96 samples a period: error <= (w dt)^2 / 8 = 5e-4
    assert np.max(np.abs(p - p_ref)) < 6e-4 * np.max(np.abs(p_ref))


def test_angles_outside_the_front_half_space_are_refused(cone):
    model, q = cone
    with pytest.raises(DirectivityError, match="theta"):
        pressure_kernel_at(model, q, [1000.0], 1.7)


def run_cli(capsys, *argv):
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def test_cli_directivity_json_keys(capsys):
    res = json.loads(run_cli(capsys, "directivity", "--frequency", "400", "--frequency", "2000", "--angles", "0,45,90",
                             "--json"))
    assert res["frequencies_hz"] == [400.0, 2000.0] and res["angles_deg"] == [0.0, 45.0, 90.0]
    assert np.array(res["spl_db"]).shape == (2, 3)
    spl_axis = json.loads(run_cli(capsys, "spl", "--freqs", "400,2000", "--amplitude", "200", "--json"))["spl_db"]
    assert np.array(res["spl_db"])[:, 0] == pytest.approx(spl_axis, abs=1e-10)
    assert len(res["directivity_index_db"]) == 2


@pytest.mark.parametrize("ka", [1.0, 2.0])
def test_streaming_disc_off_the_axis_has_the_far_field_pattern_of_the_piston(ka):
    """The time domain: the streaming radiator's disc alone (a flat rigid piston at z = 0, 50 m away)
    in a sine steady state at theta against the same on the axis: 2 J1(ka sin theta)/(ka sin theta)."""
    from scipy.special import j1

    from conedea_plant.streaming import StreamingRadiator

    h, rho0 = 50.0, 1.2
    f = ka * C0 / (2 * np.pi * A)
    dt = 1 / (32 * f)
    onset = 2e-3
    t = np.arange(int(round((h / C0 + onset + 30 / f) / dt))) * dt
    u = np.sin(np.pi * np.minimum(t, onset) / (2 * onset)) ** 2 * np.sin(2 * np.pi * f * t)
    zero = np.zeros(1)

    def amplitude(theta):
        rad = StreamingRadiator(1, h, rho0, C0, disc=True, disc_radius=A, theta=theta, capacity=64)
        out = [rad.push(tk, tk + dt, zero, zero, np.ones(1), zero, 0.0, -uk) for tk, uk in zip(t, u)]
        assert all(status == 0 for status, _ in out)
        p = np.array([pk for _, pk in out])
        late = t + dt > t[-1] - 20 / f
        X = np.column_stack([np.sin(2 * np.pi * f * (t[late] + dt)), np.cos(2 * np.pi * f * (t[late] + dt))])
        return abs(complex(*np.linalg.lstsq(X, p[late], rcond=None)[0]))

    on_axis = amplitude(0.0)
    for th in (0.5, 1.0, np.pi / 2):
        x = ka * np.sin(th)
        # the Fraunhofer correction ~ ka a / h = 7e-4 ka; interpolation at 32 samples a period ~ 1e-5
        assert amplitude(th) / on_axis == pytest.approx(abs(2 * j1(x) / x), abs=2e-3)
