"""Harmonic distortion: the THD routine on synthetic signals, and the harmonic-balance steady state
against a time integration of Eq. 10, the linear response at small amplitude, and its own refinement."""

import numpy as np
import pytest

from conftest import radau_from_periodic_state
from conedea_plant import ConeDEA
from conedea_plant.distortion import SignalError, harmonics, thd
from conedea_plant.linear import linearize
from conedea_plant.periodic import PeriodicError, periodic_steady_state

V0 = 1500.0


def sine(Va, f):
    return lambda t: V0 + Va * np.sin(2 * np.pi * f * t)


def sqrt_sine(Va, f):
    return lambda t: np.sqrt(V0**2 + Va**2 + 2 * V0 * Va * np.sin(2 * np.pi * f * t))


def test_thd_recovers_known_harmonics():
    f = 437.0
    t = np.arange(0, 3 / f, 1 / 48000.0)[: int(3 * 48000 / f)]
    amplitudes = [1.0, 0.3, 0.0, 0.05, 0.01]
    y = 0.2 + sum(a * np.sin(2 * np.pi * (k + 1) * f * t + 0.3 * k) for k, a in enumerate(amplitudes))
    h = harmonics(t, y, f, count=10)
    np.testing.assert_allclose(h.amplitudes[:5], amplitudes, atol=1e-9)
    np.testing.assert_allclose(h.amplitudes[5:], 0.0, atol=1e-9)
    assert h.mean == pytest.approx(0.2, abs=1e-9)
    assert h.thd == pytest.approx(np.sqrt(0.3**2 + 0.05**2 + 0.01**2), rel=1e-8)
    assert thd(t, np.sin(2 * np.pi * f * t), f) < 1e-10
    with pytest.raises(SignalError, match="non-finite"):
        thd(t, np.where(t > 0.001, np.nan, y), f)
    with pytest.raises(SignalError, match="periods"):
        thd(t[:10], y[:10], f, count=2)


def test_square_rooted_drive_squares_to_a_pure_tone():
    """Eq. 22: V^2 = V0^2 + Va^2 + 2 V0 Va sin(wt), one harmonic only; the sine drive's V^2 has a second."""
    f, Va = 400.0, 600.0
    t = np.arange(256) / (256 * f)
    assert thd(t, sqrt_sine(Va, f)(t) ** 2, f) < 1e-12
    assert thd(t, sine(Va, f)(t) ** 2, f) == pytest.approx(0.5 * Va**2 / (2 * V0 * Va), rel=1e-9)


@pytest.mark.parametrize("drive,f", [(sine, 400.0), (sqrt_sine, 2000.0)])
def test_steady_state_is_a_periodic_orbit_of_the_time_integration(model5, drive, f):
    """Start a stiff integration of Eq. 10 (scipy Radau, analytic Jacobian) on the harmonic-balance
    state at t = 0: one period later it is back where the series says, to the series' accuracy."""
    volts = drive(600.0, f)
    sol = periodic_steady_state(model5, volts, f)
    N = model5.N
    run = radau_from_periodic_state(model5, sol, volts, f)
    for k, tk in enumerate(run.t):
        q_hb = sol.coordinates(np.array([tk]))[0]
        v_hb = sol.rates(np.array([tk]))[0]
        assert np.max(np.abs(run.y[:N, k] - q_hb)) < 1e-6 * np.max(np.abs(sol.coefficients[1:]))
        assert np.max(np.abs(run.y[N:, k] - v_hb)) < 1e-5 * np.max(np.abs(v_hb))


def test_small_amplitude_reduces_to_the_linear_response(model5):
    """At Va = 1 V about 1.5 kV the fundamental of q is the linear response of Eq. 18,
    (K - w^2 M + j w B) q_hat = d_V Va, to O(Va/V0)."""
    f, Va = 700.0, 1.0
    sol = periodic_steady_state(model5, sine(Va, f), f, harmonics_count=4)
    lin = linearize(model5, V0)
    w = 2 * np.pi * f
    A = lin.stiffness.toarray() - w**2 * lin.mass.toarray() + 1j * w * lin.damping.toarray()
    # V = V0 + Va sin(wt) = V0 + Re(-j Va e^{jwt}): the complex forcing amplitude is -j d_V Va
    q_hat = np.linalg.solve(A, -1j * lin.d_voltage * Va)
    a1, b1 = sol.coefficients[1], sol.coefficients[2]  # q = a cos + b sin = Re((a - j b) e^{jwt})
    np.testing.assert_allclose(a1 - 1j * b1, q_hat, rtol=2e-3, atol=2e-3 * np.abs(q_hat).max())


def test_thd_is_converged_in_the_number_of_harmonics(model5):
    f = 400.0
    coarse = periodic_steady_state(model5, sine(600.0, f), f, harmonics_count=12).pressure_harmonics()
    fine = periodic_steady_state(model5, sine(600.0, f), f, harmonics_count=24).pressure_harmonics()
    assert fine.thd == pytest.approx(coarse.thd, rel=1e-4)
    np.testing.assert_allclose(fine.amplitudes[:5], coarse.amplitudes[:5], rtol=1e-4)
    denser = periodic_steady_state(model5, sine(600.0, f), f, harmonics_count=12).pressure_harmonics(samples_per_period=1024)
    assert denser.thd == pytest.approx(coarse.thd, rel=1e-5)


def test_square_rooted_residual_distortion_grows_from_zero(model5):
    """With Eq. 22 only the membrane's own nonlinearity distorts: the THD vanishes with the amplitude
    (here about linearly) and stays below the sine drive's at every amplitude."""
    f = 400.0
    amps = [50.0, 100.0, 200.0, 400.0]
    sq = [periodic_steady_state(model5, sqrt_sine(a, f), f, harmonics_count=12).pressure_harmonics().thd for a in amps]
    si = [periodic_steady_state(model5, sine(a, f), f, harmonics_count=12).pressure_harmonics().thd for a in amps]
    assert np.all(np.diff(sq) > 0) and sq[0] < 0.01
    assert np.all(np.array(sq) < np.array(si))
    ratios = np.array(sq[1:]) / np.array(sq[:-1])
    assert np.all((ratios > 1.7) & (ratios < 2.3))


def test_bad_drive_is_refused(model5):
    with pytest.raises(PeriodicError, match="frequency"):
        periodic_steady_state(model5, sine(10.0, 400.0), -1.0)
    with pytest.raises(PeriodicError, match="finite"):
        periodic_steady_state(model5, lambda t: np.full_like(t, np.nan), 400.0)


def test_thd_does_not_move_when_the_newton_tolerance_is_halved(model5):
    f = 2000.0
    a = periodic_steady_state(model5, sine(600.0, f), f, 12, tol=2e-9).pressure_harmonics().thd
    b = periodic_steady_state(model5, sine(600.0, f), f, 12, tol=1e-9).pressure_harmonics().thd
    assert b == pytest.approx(a, rel=1e-6)
