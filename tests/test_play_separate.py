"""``conedea play --separate`` (driver FMU -> DEA FMU -> radiator FMU, the design's shape) against the
default fused speaker FMU: the same pressure, and each reports its real-time factor (the wall time of
the communication steps over the audio's duration)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.io import wavfile

from conedea.cli.app import main


def _play(capsys, *argv):
    code = main([str(a) for a in ("play", *argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_separate_and_fused_play_the_same_pressure_and_report_their_real_time_factor(capsys, tmp_path, fmu_env):
    rate, n = 48000, 1200  # 25 ms: the sound (h_r / c0 = 2.9 ms) has arrived
    src = tmp_path / "in.wav"
    wavfile.write(src, rate, (0.8 * np.sin(2 * np.pi * 1000.0 * np.arange(n) / rate) * 32767).astype(np.int16))
    results, pressure = {}, {}
    for label, extra in (("fused", ()), ("separate", ("--separate",))):
        out = tmp_path / f"{label}.wav"
        code, stdout, err = _play(capsys, src, out, "--json", "--scale", "pascal", *extra)
        assert code == 0, err
        results[label] = json.loads(stdout)
        pressure[label] = wavfile.read(out)[1]
    for label, res in results.items():
        assert res["fmus"] == label
        assert res["stepping_s"] > 0 and np.isfinite(res["real_time_factor"])
        assert res["real_time_factor"] == pytest.approx(res["stepping_s"] / (n / rate), rel=1e-12)
    assert np.max(np.abs(pressure["fused"])) > 0
    # the fused block does what the chain does on the same doubles (float32 samples in the WAV)
    assert np.array_equal(pressure["fused"], pressure["separate"])
    code, stdout, err = _play(capsys, src, tmp_path / "text.wav", "--separate")
    assert code == 0, err
    assert "separate FMUs: real-time factor" in stdout and "s of stepping for 0.025 s of audio" in stdout


def test_separate_contradicting_fmus_fused_is_refused_in_one_line(capsys, tmp_path, fmu_env):
    src = tmp_path / "in.wav"
    wavfile.write(src, 48000, np.zeros(480, dtype=np.int16))
    code, out, err = _play(capsys, src, tmp_path / "out.wav", "--separate", "--fmus", "fused")
    assert code == 2 and out == ""
    assert err.strip().splitlines() == ["conedea: error: --separate contradicts --fmus fused"]
