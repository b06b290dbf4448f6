"""The radiator FMU alone: a flat rigid annulus and a rigid disc against their exact on-axis pressure, and
off the axis against the frequency-domain directivity."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from conftest import Slave

H48 = 1.0 / 48000.0
RHO0, C0, H_R = 1.2, 343.0, 1.0
R_I, R_O, N = 16.5e-3, 36.0e-3, 5


def burst(t, f=1000.0, T=4e-3, U=1e-3):
    """A Hann-windowed tone burst of the normal velocity u [m/s] and its derivative."""
    t = np.asarray(t, dtype=float)
    inside = (t > 0) & (t < T)
    w = np.sin(np.pi * t / T) ** 2
    dw = np.pi / T * np.sin(2 * np.pi * t / T)
    s, ds = np.sin(2 * np.pi * f * t), 2 * np.pi * f * np.cos(2 * np.pi * f * t)
    return np.where(inside, U * w * s, 0.0), np.where(inside, U * (dw * s + w * ds), 0.0)


def run(slave, n_steps, element_acc, v_disc=None):
    edges = R_O - (R_O - R_I) * np.arange(N + 1) / N
    S = np.pi * (edges[:-1] + edges[1:]) * (edges[:-1] - edges[1:])
    rm = 0.5 * (edges[:-1] + edges[1:])
    p = []
    for k in range(n_steps):
        t = k * H48
        values = {f"S[{j + 1}]": S[j] for j in range(N)}
        values.update({f"r_mid[{j + 1}]": rm[j] for j in range(N)})
        values.update({f"z_mid[{j + 1}]": 0.0 for j in range(N)})
        values.update({f"a_n[{j + 1}]": element_acc(t) for j in range(N)})
        values["v_disc"] = 0.0 if v_disc is None else v_disc(t)
        slave.set(values)
        slave.step(H48)
        p.append(slave.get(["p"])[0])
    return H48 * np.arange(1, n_steps + 1), np.array(p)


def test_flat_annulus_reproduces_exact_baffled_annulus_pressure(fmus):
    s = Slave(fmus["ConeDEARadiator"], {"h_r": H_R, "rho0": RHO0, "c0": C0})
    t, p = run(s, 480, lambda t: float(burst(t)[1]))
    s.close()
    u = lambda tt: burst(tt)[0]
    exact = RHO0 * C0 * (u(t - np.hypot(H_R, R_I) / C0) - u(t - np.hypot(H_R, R_O) / C0))
    peak = np.max(np.abs(exact))
    # Two approximations: the 5 point sources are the midpoint rule of the exact ring integral
    # (phase change across an element w dr r/(d c0) ~ 3e-3 rad, relative error ~ 1e-6), and 4-point
    # Lagrange interpolation of the history at 48 kHz (error ~ 0.02 (w h)^4 ~ 1e-5 of the burst's
    # acceleration scale). Measured 3.5e-5 of the peak; 2e-4 leaves a margin of 6.
    assert np.max(np.abs(p - exact)) <= 2e-4 * peak
    # the delay: nothing arrives before the inner rim's distance, and the first arrival is ~140 steps
    first = np.hypot(H_R, R_I) / C0
    assert np.all(p[t < first] == 0.0)
    assert 139 <= first / H48 <= 141


def test_rigid_disc_radiation_option(fmus):
    s = Slave(fmus["ConeDEARadiator"], {"disc_radiation": True, "r_i": R_I})
    # the disc moves towards the listener (-z) with u: its velocity dz_n/dt is -u
    t, p = run(s, 480, lambda t: 0.0, v_disc=lambda t: -float(burst(t)[0]))
    s.close()
    u = lambda tt: burst(tt)[0]
    # direct and image disc coincide at z_n = 0: the exact baffled piston on its axis
    exact = RHO0 * C0 * (u(t - H_R / C0) - u(t - np.hypot(H_R, R_I) / C0))
    assert np.max(np.abs(p - exact)) <= 1e-3 * np.max(np.abs(exact))  # interpolation only, as above


def test_state_roll_back_restores_the_history(fmus):
    s = Slave(fmus["ConeDEARadiator"], {})
    acc = lambda t: float(burst(t)[1])
    run(s, 150, acc)
    state = s.fmu.getFMUstate()
    t_saved = s.t
    _, first = run(s, 20, lambda t: acc(t + t_saved))
    s.fmu.setFMUstate(state)
    s.t = t_saved
    _, second = run(s, 20, lambda t: acc(t + t_saved))
    s.close()
    assert np.any(first != 0.0)
    assert np.array_equal(first, second)


def test_step_longer_than_the_delay_is_discarded(fmus):
    s = Slave(fmus["ConeDEARadiator"], {"h_r": 0.01})
    with pytest.raises(FMICallException) as info:
        s.step(1e-3)  # delay ~ 0.06 ms
    assert info.value.status == 2
    assert any("shortest sound delay" in m for m in s.messages)
    s.close()


def test_non_finite_input_and_bad_parameter(fmus):
    s = Slave(fmus["ConeDEARadiator"], {"c0": -1.0})
    assert any("c0 = -1" in m for m in s.messages)
    with pytest.raises(FMICallException):
        s.step(H48)
    s.close()
    s = Slave(fmus["ConeDEARadiator"], {})
    s.set({"a_n[3]": float("nan")})
    with pytest.raises(FMICallException):
        s.step(H48)
    assert any("a_n[3] = nan" in m for m in s.messages)
    s.close()


def test_going_back_without_restoring_state_is_discarded(fmus):
    s = Slave(fmus["ConeDEARadiator"], {})
    s.step(H48)
    s.t = 0.0  # the master repeats the first step without restoring a state
    with pytest.raises(FMICallException):
        s.step(H48)
    assert any("is not where the last step ended" in m for m in s.messages)
    s.close()


def test_off_axis_receptor_reproduces_the_frequency_domain_directivity(fmus):
    """theta = 60 deg: the FMU's retarded azimuth sources against the ring kernel of
    conedea_plant.directivity for a tone (after its smooth onset has passed the receptor)."""
    from conedea_plant.directivity import ring_kernel

    f, theta = 2000.0, 60.0
    ramp = 2e-3
    acc = lambda t: (np.sin(np.pi * min(t, ramp) / (2 * ramp)) ** 2) * np.cos(2 * np.pi * f * t)
    s = Slave(fmus["ConeDEARadiator"], {"theta": theta})
    t, p = run(s, 480, lambda t: float(acc(t)))
    s.close()
    edges = R_O - (R_O - R_I) * np.arange(N + 1) / N
    S = np.pi * (edges[:-1] + edges[1:]) * (edges[:-1] - edges[1:])
    rm = 0.5 * (edges[:-1] + edges[1:])
    G = ring_kernel(rm, np.zeros(N), [2 * np.pi * f], H_R, np.radians(theta), C0, n_phi=12)[0]
    expected = np.real(RHO0 * (G * S).sum() * np.exp(2j * np.pi * f * t))
    late = t > H_R / C0 + ramp + 2e-4
    # 4-point Lagrange at 48 kHz: ~0.02 (w h)^4 = 1.4e-5 of the amplitude
    assert np.max(np.abs(p[late] - expected[late])) <= 1e-4 * np.max(np.abs(expected))


@pytest.mark.parametrize("theta", [30.0, 60.0, 90.0])
def test_off_axis_disc_reproduces_the_frequency_domain_piston(fmus, theta):
    """The rigid disc alone at theta (its edge-wave sources, retarded): a tone of its velocity against
    rho0 (j w u) int_disc G dS of conedea_plant.directivity (the exact piston integral, which the
    tests of test_directivity.py check against the area integral and 2 J1(x)/x)."""
    from conedea_plant.directivity import disc_kernel_at

    f, ramp = 2000.0, 2e-3
    u = lambda t: (np.sin(np.pi * min(t, ramp) / (2 * ramp)) ** 2) * np.cos(2 * np.pi * f * t)
    s = Slave(fmus["ConeDEARadiator"], {"theta": theta, "disc_radiation": True, "r_i": R_I})
    t, p = run(s, 480, lambda t: 0.0, v_disc=lambda t: -float(u(t)))  # towards the listener: v_disc = -u
    s.close()
    w = 2 * np.pi * f
    K = disc_kernel_at([w], 0.0, R_I, H_R, np.radians(theta), C0, n_phi=12)[0]
    expected = np.real(RHO0 * 1j * w * K * np.exp(1j * w * t))
    late = t > H_R / C0 + ramp + 2e-4
    # 4-point Lagrange at 48 kHz, ~0.02 (w h)^4 = 1.4e-5 of each of the 26 sources, whose weights
    # (the edge wave's) sum to zero: relative to the disc's pressure larger by 1 / ((pi/4) k r_i sin theta)
    assert np.max(np.abs(p[late] - expected[late])) <= 1e-3 * np.max(np.abs(expected))


def test_receptor_angle_bounds(fmus):
    s = Slave(fmus["ConeDEARadiator"], {"theta": 95.0})
    assert any("theta = 95 deg violates" in m for m in s.messages)
    with pytest.raises(FMICallException):
        s.step(H48)
    s.close()
