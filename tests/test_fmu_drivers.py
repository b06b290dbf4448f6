"""The driver FMUs alone: each produces its waveform exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from scipy.io import wavfile

from conftest import Slave

H48 = 1.0 / 48000.0
V0, VA = 1500.0, 600.0


def simulate(path, start_values, stop=5e-3):
    res = simulate_fmu(str(path), start_time=0.0, stop_time=stop, output_interval=H48,
                       start_values=start_values, output=["V"])
    return res["time"], res["V"]


# the FMU evaluates the same double-precision formula as the test: agreement to round-off of
# V ~ 2 kV (1e-12 relative), and a sample-time grid that fmpy builds as k * h
ROUND_OFF = 1e-9


def test_sine_eq21(fmus):
    t, V = simulate(fmus["ConeDEADriverSine"], {"V0": V0, "Va": VA, "f": 400.0, "t_start": 1e-3})
    expected = np.where(t < 1e-3, V0, V0 + VA * np.sin(2 * np.pi * 400.0 * (t - 1e-3)))
    assert np.max(np.abs(V - expected)) <= ROUND_OFF * V0


def test_square_rooted_sine_eq22(fmus):
    t, V = simulate(fmus["ConeDEADriverSqrtSine"], {"V0": V0, "Va": VA, "f": 2000.0})
    expected = np.sqrt(V0**2 + VA**2 + 2 * V0 * VA * np.sin(2 * np.pi * 2000.0 * t))
    assert np.max(np.abs(V - expected)) <= ROUND_OFF * V0
    # Eq. 22 makes V^2 affine in the sine (the point of the waveform)
    assert np.max(np.abs(V**2 - (V0**2 + VA**2 + 2 * V0 * VA * np.sin(2 * np.pi * 2000.0 * t)))) <= 1e-6 * V0**2


@pytest.mark.parametrize("mapping", [1, 2])
def test_log_sweep(fmus, mapping):
    f1, f2, T = 100.0, 10000.0, 4e-3
    t, V = simulate(fmus["ConeDEADriverSweep"], {"V0": V0, "Va": VA, "f_start": f1, "f_stop": f2,
                                                   "duration": T, "mapping": mapping}, stop=5e-3)
    k = f2 / f1
    phase = 2 * np.pi * f1 * T / np.log(k) * (k ** (t / T) - 1.0)  # d phase/dt = 2 pi f1 k^(t/T)
    s = np.sin(phase)
    expected = V0 + VA * s if mapping == 1 else np.sqrt(V0**2 + VA**2 + 2 * V0 * VA * s)
    expected = np.where(t <= T, expected, V0)
    # the phase reaches 2 pi * 2150 rad: round-off of the phase ~ 1e-12 rad -> 1e-9 V
    assert np.max(np.abs(V - expected)) <= 1e-6 * V0


@pytest.mark.parametrize("mapping", [1, 2])
def test_wav_file_resampled_and_mapped(fmus, tmp_path, mapping):
    rate = 8000
    n = 40
    samples = np.round(20000 * np.sin(2 * np.pi * 500.0 * np.arange(n) / rate)).astype(np.int16)
    path = tmp_path / "tone.wav"
    wavfile.write(path, rate, samples)
    t, V = simulate(fmus["ConeDEADriverWav"], {"V0": V0, "Va": VA, "file": str(path),
                                                 "mapping": mapping}, stop=6e-3)
    s = np.interp(t, np.arange(n) / rate, samples / 32768.0)  # linear interpolation, full scale 2^15
    s = np.where(t <= (n - 1) / rate, s, 0.0)
    expected = V0 + VA * s if mapping == 1 else np.sqrt(V0**2 + VA**2 + 2 * V0 * VA * s)
    expected = np.where(t <= n / rate, expected, V0)
    assert np.max(np.abs(V - expected)) <= ROUND_OFF * V0


def test_wav_errors_name_the_file(fmus, tmp_path):
    bad = tmp_path / "nan.wav"
    wavfile.write(bad, 8000, np.array([0.0, np.nan, 0.1], dtype=np.float32))
    empty = tmp_path / "empty.wav"
    wavfile.write(empty, 8000, np.zeros(0, dtype=np.int16))
    junk = tmp_path / "junk.wav"
    junk.write_bytes(b"not a wav file")
    for path, words in ((tmp_path / "missing.wav", "does not exist"), (bad, "not finite"),
                        (empty, "no samples"), (junk, "not a readable WAV")):
        s = Slave(fmus["ConeDEADriverWav"], {"file": str(path)})
        assert any(words in m and path.name in m for m in s.messages), (path, s.messages)
        with pytest.raises(FMICallException):
            s.step(H48)
        s.close()


def test_driver_state_roll_back_and_bad_parameter(fmus):
    s = Slave(fmus["ConeDEADriverSine"], {"f": 300.0})
    for _ in range(7):
        s.step(H48)
    state = s.fmu.getFMUstate()
    t = s.t
    first = [(s.step(H48), s.get(["V"]))[1] for _ in range(5)]
    s.fmu.setFMUstate(state)
    s.t = t
    second = [(s.step(H48), s.get(["V"]))[1] for _ in range(5)]
    assert first == second
    s.close()
    s = Slave(fmus["ConeDEADriverSine"], {"f": -3.0})
    assert any("f = -3" in m for m in s.messages)
    with pytest.raises(FMICallException):
        s.step(H48)
    s.close()


def test_two_tone_ratio_4_to_1(fmus):
    """V0 + Va1 sin(2 pi f1 t) + Va2 sin(2 pi f2 t), Va1 = 4/5 Va, Va2 = 1/5 Va (ratio 4:1)."""
    t, V = simulate(fmus["ConeDEADriverTwoTone"], {"V0": V0, "Va": VA, "f1": 250.0, "f2": 2125.0, "ratio": 4.0})
    expected = V0 + 0.8 * VA * np.sin(2 * np.pi * 250.0 * t) + 0.2 * VA * np.sin(2 * np.pi * 2125.0 * t)
    assert np.max(np.abs(V - expected)) <= ROUND_OFF * V0


def test_driver_fmus_keep_their_published_variables(fmus):
    """Published systems connect and set these variables (a regression guard, not physics): the
    generic driver slave declares a drive's settings in this order, then the output V."""
    from fmpy import read_model_description

    common = ["V0", "Va", "t_start"]
    expected = {"ConeDEADriverSine": common + ["f", "V"], "ConeDEADriverSqrtSine": common + ["f", "V"],
                "ConeDEADriverSweep": common + ["f_start", "f_stop", "duration", "mapping", "V"],
                "ConeDEADriverWav": common + ["file", "mapping", "V"],
                "ConeDEADriverTwoTone": common + ["f1", "f2", "ratio", "V"]}
    for model, names in expected.items():
        md = read_model_description(str(fmus[model]))
        assert [v.name for v in md.modelVariables] == names, model
        # mapping: an enumeration (set with fmi2SetInteger, as an Integer was) of the codes 1 and 2
        mapping = {v.name: v for v in md.modelVariables}.get("mapping")
        if mapping is not None:
            assert mapping.type == "Enumeration"
            assert [(i.name, int(i.value)) for i in mapping.declaredType.items] == [("sine", 1), ("sqrt", 2)]
