"""The streaming radiator and the drive waveforms of the plant core, without FMI."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conedea_plant import drives
from conedea_plant.radiator import retarded_pressure
from conedea_plant.streaming import BEYOND_HISTORY, OK, StreamingRadiator


def test_streaming_matches_offline_retarded_pressure_with_moving_geometry():
    """A moving, deforming source: the streamed sum equals the core's offline reference."""
    n, h = 3, 1.0 / 48000.0
    m = 600
    t = h * np.arange(m)
    f = 500.0
    env = np.sin(np.pi * t / t[-1]) ** 2
    a = np.outer(env * np.sin(2 * np.pi * f * t), [1.0, -0.5, 0.3])
    S = 1e-3 * (1 + 0.05 * np.outer(np.sin(2 * np.pi * 50 * t), [1, 1, 1]))
    rm = np.array([0.03, 0.025, 0.02]) + 0.0
    zm = 5e-3 * np.outer(np.sin(2 * np.pi * 100 * t), [0.2, 0.5, 0.8])  # 3 mm/s: moving sources
    rad = StreamingRadiator(n, 1.0, 1.2, 343.0, capacity=16)  # small: the buffer must compact/grow
    p = []
    for j in range(m):
        status, pj = rad.push(t[j], t[j] + h, a[j], S[j], rm, zm[j])
        assert status == OK
        p.append(pj)
    p = np.array(p)
    ref = retarded_pressure(t, a, S, np.broadcast_to(rm, (m, n)), zm, t + h, 1.0, 1.2, 343.0)
    ok = np.isfinite(ref)
    # both interpolate the same arrival-time samples to 4th order (local cubic vs the reference's
    # cubic spline): at 500 Hz and 48 kHz they differ by ~ (w h)^4 ~ 1e-6 of the peak
    assert np.max(np.abs(p[ok] - ref[ok])) <= 1e-5 * np.max(np.abs(ref[ok]))


def test_streaming_disc_and_beyond_history():
    rad = StreamingRadiator(1, 0.01, 1.2, 343.0, disc=True, disc_radius=0.0165)
    z = np.zeros(1)
    status, _ = rad.push(0.0, 1e-3, z, z, z + 0.02, z)  # the delay 0.01/343 s is shorter
    assert status == BEYOND_HISTORY


def test_sine_and_square_rooted_sine_eqs_21_22():
    for t in np.linspace(0, 0.01, 37):
        s = math.sin(2 * math.pi * 400.0 * t)
        assert drives.sine(t, 1500.0, 600.0, 400.0) == pytest.approx(1500 + 600 * s, abs=1e-9)
        assert drives.square_rooted_sine(t, 1500.0, 600.0, 400.0) ** 2 == pytest.approx(
            1500**2 + 600**2 + 2 * 1500 * 600 * s, rel=1e-12)
    assert drives.sine(-1.0, 1500.0, 600.0, 400.0) == 1500.0  # bias before the start


def test_sweep_instantaneous_frequency():
    f1, f2, T = 20.0, 20000.0, 1.0
    for tau in (0.0, 0.3, 0.7, 1.0):
        d = 1e-7
        f = (drives.sweep_phase(tau + d, f1, f2, T) - drives.sweep_phase(tau - d, f1, f2, T)) / (2 * d) / (2 * math.pi)
        # central difference of a smooth phase: relative error ~ (d f)^2
        assert f == pytest.approx(f1 * (f2 / f1) ** (tau / T), rel=1e-6)


def test_drive_parameter_errors_name_the_quantity():
    with pytest.raises(drives.DriveError, match="Va = -1"):
        drives.Sine(V0=1500.0, Va=-1.0)
    with pytest.raises(drives.DriveError, match="mapping = 3"):
        drives.Sweep(V0=1500.0, Va=1.0, mapping=3)
    with pytest.raises(drives.DriveError, match="f_stop = 0"):
        drives.Sweep(V0=1500.0, Va=1.0, mapping=1, f_stop=0.0)
    with pytest.raises(drives.DriveError, match="beyond full scale"):
        drives.AudioSignal(np.array([0.0, 1.5]), 8000.0)
