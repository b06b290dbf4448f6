"""The nonlinear time response at a small amplitude against the linear frequency response (Eq. 18).

This is the check in docs/model.md of misprint 3 (the small-signal forcing ``V0 dV dC/dq``) and an
end-to-end check of the integrator, the element outputs and the streaming radiator: the chain
driver -> DEA step -> radiator, in process, with the inputs held over each 48 kHz step as the FMUs do.
"""

from __future__ import annotations

import numpy as np
import pytest

from conedea_plant import ConeDEA, default_parameters, drives
from conedea_plant.air_loading import air_load
from conedea_plant.integrator import DeaIntegrator, output_size
from conedea_plant.linear import linearize
from conedea_plant.radiator import pressure_kernel
from conedea_plant.streaming import StreamingRadiator

H = 1.0 / 48000.0
V0, VA = 1500.0, 5.0


@pytest.fixture(scope="module")
def lin():
    return linearize(ConeDEA(default_parameters()), V0)


@pytest.mark.parametrize("air", [False, True])
@pytest.mark.parametrize("f", [400.0, 1000.0, 3000.0])
def test_small_signal_pressure_matches_linear_response(lin, f, air):
    """With ``air``: the integrator's added mass (conedea_plant.air_time) against the linear analysis
    with ``M + M_a(0)``, the same bounds (measured: amplitude 0.035 %, 0.075 %, 0.072 %; lag / (w H)
    1.0012, 1.0002, 1.0008 at 400 Hz, 1 kHz, 3 kHz). The exact comparison is in tests/test_air_time.py."""
    model = lin.model
    n = model.n
    w = 2 * np.pi * f
    mass = lin.mass.toarray() + (air_load(model, lin.equilibrium.q).added_mass() if air else 0.0)
    dyn = lin.stiffness.toarray() - w**2 * mass + 1j * w * lin.damping.toarray()
    p_lin = pressure_kernel(model, lin.equilibrium.q, np.array([w]))[0] @ np.linalg.solve(dyn, lin.d_voltage * VA)
    it = DeaIntegrator(model, lin.equilibrium.q, rtol=1e-6, method="esdirk3", air_loading=air)
    radiator = StreamingRadiator(n, model.params.h_r, model.params.rho0, model.params.c0)
    y = np.empty(output_size(n))
    it.plant_outputs(y)
    T = 0.15  # the slowest mode (pumping, decay ~ 65 1/s) has decayed to e^-10 of its transient
    t_out, p = [], []
    for k in range(int(round(T / H))):
        t = k * H
        _, pk = radiator.push(t, t + H, y[0:n], y[n:2 * n], y[2 * n:3 * n], y[3 * n:4 * n])
        it.step(H, drives.sine(t, V0, VA, f))
        it.plant_outputs(y)
        t_out.append(t + H)
        p.append(pk)
    t_out, p = np.array(t_out), np.array(p)
    last = t_out > T - 20 / f  # 20 periods of the steady state
    X = np.column_stack([np.sin(w * t_out[last]), np.cos(w * t_out[last]), np.ones(last.sum())])
    a, b, _ = np.linalg.lstsq(X, p[last], rcond=None)[0]
    p_sim = a + 1j * b  # p = Im(p_hat e^{jwt}) for the drive Va sin(wt)
    # amplitude: nonlinearity at Va/V0 = 1/300 and the hold's droop sinc(wH/2) (< 0.4 % at 3 kHz)
    # keep it within 0.5 %; measured 0.04 %, 0.04 %, 0.11 %. A factor 2 (misprint 3) would fail by far.
    assert abs(p_sim) == pytest.approx(abs(p_lin), rel=0.005)
    # phase: the input held at V(t_k) over [t_k, t_k + H] delays the motion by H/2; the DEA outputs
    # the step's mean acceleration (conedea_plant.dynamics.output_acceleration), the motion's at the
    # step's middle, which the radiator stamps with the step's end: a further H/2, one step in all at
    # every frequency. Measured lag / (w H): 1.0013, 1.0002, 1.0008. (The end-of-step acceleration
    # it output before lagged by 0.08, 0.89, 0.97 steps: its held-input sawtooth aliased.)
    lag = -np.angle(p_sim / p_lin)
    assert 0.95 * w * H <= lag <= 1.05 * w * H


def _fused_steady_spl(lin, f, theta):
    """SPL [dB] of the fused block's (DEA and radiator at theta [rad], the disc radiating) sine steady state."""
    from conedea_plant.fused import FusedSpeaker

    model, w = lin.model, 2 * np.pi * f
    p = model.params
    it = DeaIntegrator(model, lin.equilibrium.q, rtol=1e-6, method="esdirk3")
    speaker = FusedSpeaker(it, p.h_r, p.rho0, p.c0, disc=True, disc_radius=p.r_i, V=V0, theta=theta)
    T = 0.15  # the pumping mode's transient decayed (as above)
    steps = int(round(T / H))
    t_out, pk = (np.arange(1, steps + 1) * H), np.empty(steps)
    for k in range(steps):
        assert speaker.step(k * H, H, drives.sine(k * H, V0, VA, f))[0] is None
        pk[k] = speaker.p
    last = t_out > T - 20 / f
    X = np.column_stack([np.sin(w * t_out[last]), np.cos(w * t_out[last]), np.ones(last.sum())])
    a, b, _ = np.linalg.lstsq(X, pk[last], rcond=None)[0]
    return 20 * np.log10(abs(a + 1j * b) / np.sqrt(2) / 20e-6)


@pytest.mark.parametrize("f", [1000.0, 3000.0])
def test_small_signal_pressure_off_axis_matches_the_directivity(lin, f):
    """The fused block at theta = 0, 30, 60, 90 deg in its sine steady state against the SPL of
    ``conedea directivity`` (linear analysis, frequency domain) at the same frequency."""
    from conedea.analysis.directivity import directivity
    from conedea.analysis.linear import LinearPlant

    angles = [0.0, 30.0, 60.0, 90.0]
    ref = directivity(LinearPlant.at_bias(lin.model, V0), [f], angles, VA, disc=True, index_points=0).spl_db[0]
    diff = np.array([_fused_steady_spl(lin, f, np.radians(a)) for a in angles]) - ref
    # on the axis the amplitude agrees within 1 % (0.09 dB; the nonlinearity at Va/V0 = 1/300 and the
    # input hold, above): 0.1 dB. Off the axis the retarded times' 4-point Lagrange interpolation of
    # more sources (the rings' azimuths, the disc's edge wave, whose weights cancel) adds at most
    # ~0.02 (w H)^4 = 5e-4 of a source at 3 kHz: the difference at theta stays that on the axis
    # within 0.015 dB (tests/benchmarks/directivity_time_domain.py prints the offsets; docs/options.md quotes them).
    assert np.max(np.abs(diff)) < 0.1
    assert np.max(np.abs(diff[1:] - diff[0])) < 0.015
