"""The drive registry (conedea_plant.drives): each drive's waveform against its closed form, the
scalar against the vectorised path, the periodic forms, and one set of bounds with one message
format for every setting of every drive."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.io import wavfile

from conedea_plant import drives
from conedea_plant.drives.twotone import common_frequency

V0, VA = 1500.0, 600.0
T = np.linspace(-1e-3, 6e-3, 701)  # before and after the start t_start = 0.5 ms
T_START = 5e-4


def closed_forms(tmp_path):
    """(drive, V(t) written out here) for every drive that needs no plant model."""
    w, tau = 2 * np.pi, T - T_START
    on = tau >= 0
    sine = drives.Sine(V0=V0, Va=VA, f=400.0, t_start=T_START)
    sqrt = drives.SquareRootedSine(V0=V0, Va=VA, f=2000.0, t_start=T_START)
    f1, f2, dur = 100.0, 10000.0, 4e-3
    sweep = drives.Sweep(V0=V0, Va=VA, f_start=f1, f_stop=f2, duration=dur, mapping=2, t_start=T_START)
    phase = w * f1 * dur / np.log(f2 / f1) * ((f2 / f1) ** (tau / dur) - 1.0)  # d phase/dt = 2 pi f1 (f2/f1)^(tau/T)
    rate, n = 8000, 40
    samples = np.round(20000 * np.sin(w * 500.0 * np.arange(n) / rate)).astype(np.int16)
    wavfile.write(tmp_path / "tone.wav", rate, samples)
    wav = drives.Wav(V0=V0, Va=VA, file=str(tmp_path / "tone.wav"), mapping=1, t_start=T_START)
    s_wav = np.where((tau >= 0) & (tau <= (n - 1) / rate), np.interp(tau, np.arange(n) / rate, samples / 32768.0), 0.0)
    two = drives.TwoTone(V0=V0, Va=VA, f1=250.0, f2=2125.0, ratio=4.0, t_start=T_START)
    return [
        (sine, np.where(on, V0 + VA * np.sin(w * 400.0 * tau), V0)),
        (sqrt, np.where(on, np.sqrt(V0**2 + VA**2 + 2 * V0 * VA * np.sin(w * 2000.0 * tau)), V0)),
        (sweep, np.where(on & (tau <= dur), np.sqrt(V0**2 + VA**2 + 2 * V0 * VA * np.sin(phase)), V0)),
        (wav, np.where(on & (tau <= n / rate), V0 + VA * s_wav, V0)),
        # Va1 = 4/5 Va on the low tone, Va2 = 1/5 Va on the high tone (ratio 4:1, Va1 + Va2 = Va)
        (two, np.where(on, V0 + 480.0 * np.sin(w * 250.0 * tau) + 120.0 * np.sin(w * 2125.0 * tau), V0)),
    ]


def test_every_waveform_against_its_closed_form_scalar_and_vectorised(tmp_path):
    forms = closed_forms(tmp_path)
    assert {d.name for d, _ in forms} == set(drives.DRIVES) - {"predistorted"}  # that one: below
    for drive, expected in forms:
        scalar = np.array([drive.voltage(t) for t in T])
        # the same double-precision formulas: round-off of V ~ 2 kV; the sweep's phase reaches
        # 2 pi * 2150 rad, whose round-off (1e-12 rad) gives 1e-9 V
        assert np.max(np.abs(scalar - expected)) <= 1e-6 * V0, drive.name
        assert np.max(np.abs(drive(T) - expected)) <= 1e-6 * V0, drive.name


def test_the_predistorted_drive_keeps_the_range_of_v_squared(model5):
    """Its V^2 spans (V0 - Va)^2 .. (V0 + Va)^2 (Eq. 22's range) at the tone's peaks, V0 before t_start."""
    drive = drives.PredistortedDrive.from_keys({"bias": V0, "amplitude": VA, "frequency": 400.0, "t_start": 1e-3}, model5)
    v = drive(np.array([0.0, 1e-3 + 1 / 1600, 1e-3 + 3 / 1600]))
    assert v[0] == V0
    assert v[1] ** 2 == pytest.approx((V0 + VA) ** 2, rel=1e-9) and v[2] ** 2 == pytest.approx((V0 - VA) ** 2, rel=1e-9)
    assert drive.voltage(1e-3 + 1 / 1600) == v[1]


@pytest.mark.parametrize("name", drives.names("periodic"))
def test_periodic_forms_repeat_with_their_period(model5, name):
    keys = {"bias": V0, "amplitude": VA, "frequency": 400.0}
    if name == "twotone":
        keys = {"bias": V0, "amplitude": VA, "f1": 250.0, "f2": 2125.0}
    form = drives.DRIVES[name].from_keys(keys, model5).periodic_form()
    t = np.linspace(0.0, 1 / form.frequency, 257)
    assert np.max(np.abs(form.voltage(t + 1 / form.frequency) - form.voltage(t))) <= 1e-9 * V0
    assert all(abs(f / form.frequency - round(f / form.frequency)) < 1e-9 for f in form.tones)


def test_the_two_tones_common_period_and_its_refusal():
    assert common_frequency(250.0, 2125.0) == (125.0, 17, 2)  # 2125/250 = 17/2: T = 2 / 250 Hz
    assert common_frequency(400.0, 3000.0) == (200.0, 15, 2)
    # sqrt 2: its convergents 3/2, 7/5, 17/12, 41/29; the best with q <= 16 is 17/12
    with pytest.raises(drives.DriveError, match=r"not a fraction p/q with q <= 16.*nearest commensurate f2 is 1416.666667 Hz"):
        drives.TwoTone(f1=1000.0, f2=1000.0 * math.sqrt(2)).periodic_form()


def test_published_driver_fmus_keep_their_model_names():
    """Published systems name these FMU models (a regression guard, not physics)."""
    models = {k: v.fmu_model for k, v in drives.FMU_DRIVES.items()}
    assert models == {"sine": "ConeDEADriverSine", "sqrt": "ConeDEADriverSqrtSine", "sweep": "ConeDEADriverSweep",
                      "wav": "ConeDEADriverWav", "twotone": "ConeDEADriverTwoTone"}


# ------------------------------------------------------------------------------ one set of bounds
ONE_FORMAT = re.compile(r"^(?P<name>\w+) = (?P<value>\S+)(?: (?P<unit>\S+))? violates (?P=name)\b(?P<bound>.+)$")


def good_value(setting, by):
    return "tone.wav" if setting.bound == "file" else setting.default_for(by)  # a file's default is none


def bad_values(setting):
    return {"> 0": [0.0, -1.0, float("nan"), "loud", True], ">= 0": [-1.0, float("inf"), None],
            "finite": [float("nan"), "soon"], "mapping": [3, "sqr", 1.5], "file": [3.0, ""]}[setting.bound]


@pytest.mark.parametrize("name", list(drives.DRIVES))
def test_every_bad_setting_gets_one_line_naming_quantity_and_bound(name):
    cls = drives.DRIVES[name]
    for setting in cls.all_settings():
        for value in bad_values(setting):
            for by in ("symbol", "key"):
                values = {getattr(s, by): good_value(s, by) for s in cls.all_settings()}  # all good but one
                values[getattr(setting, by)] = value
                problems = cls.problems(values, by)
                assert len(problems) == 1, (setting, value, problems)
                m = ONE_FORMAT.match(problems[0])
                assert m and m["name"] == getattr(setting, by), problems[0]
                if isinstance(value, float) and setting.unit not in ("", "1"):  # a pure number has no unit
                    assert m["unit"] == setting.unit, problems[0]
    assert not cls.problems({s.symbol: good_value(s, "symbol") for s in cls.all_settings()})


def test_relations_between_settings():
    with pytest.raises(drives.DriveError, match=r"Va = 2000 V exceeds V0 = 1500 V: the square-rooted drive \(Eq. 22\) needs Va <= V0"):
        drives.SquareRootedSine(V0=1500.0, Va=2000.0)
    assert drives.Sine.problems({"V0": 1500.0, "Va": 2000.0}) == []  # the sine drive may cross 0 V
    assert drives.Sweep.problems({"V0": 1500.0, "Va": 2000.0, "mapping": 2})[0].startswith("Va = 2000 V exceeds")
    assert drives.TwoTone.problems({"f1": 3000.0, "f2": 2000.0}) == [
        "f1 = 3000.0 Hz violates f1 < f2 = 2000.0 Hz (f1 is the low tone that modulates the high tone f2)"]
    with pytest.raises(drives.DriveError, match="unknown setting"):
        drives.Sine(frequency=400.0)  # symbols, not scene keys


def test_a_scene_takes_the_drives_checks(tmp_path):
    from conedea.scenes import SceneError, scene_from_mapping

    with pytest.raises(SceneError) as err:
        scene_from_mapping({"driver": {"kind": "twotone", "bias": 1500.0, "amplitude": -1.0, "f1": 250.0, "f2": 0},
                            "results": {"want": ["pressure"]}})
    assert err.value.problems == ["[driver] amplitude = -1.0 V violates amplitude >= 0",
                                  "[driver] f2 = 0.0 Hz violates f2 > 0"]


def test_a_scene_with_the_two_tone_drive_runs(tmp_path, fmus):
    """No scene code names the two-tone drive: its [driver] keys, checks and driver FMU come from
    the registry. The recorded driver voltage is the closed form at every communication point."""
    import csv

    from conedea.scenes import run_scene, scene_from_mapping

    fmu_dir = next(iter(fmus.values())).parent
    scene = scene_from_mapping({"driver": {"kind": "twotone", "bias": V0, "amplitude": VA, "f1": 250.0,
                                           "f2": 2125.0, "ratio": 4.0},
                                "results": {"want": ["disc_motion", "pressure"]}, "simulation": {"duration": 0.005}})
    summary = run_scene(scene, tmp_path, fmu_dir=fmu_dir)
    assert summary["results"]["timeseries"]["rows"] == 241 and (tmp_path / "pressure.wav").exists()
    with open(tmp_path / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    v = np.array([float(r["driver.V"]) for r in rows])
    expected = V0 + 480.0 * np.sin(2 * np.pi * 250.0 * t) + 120.0 * np.sin(2 * np.pi * 2125.0 * t)
    assert np.max(np.abs(v - expected)) <= 1e-9 * V0
    assert np.ptp([float(r["dea.z_disc"]) for r in rows]) > 0


@pytest.mark.parametrize("dtype, channels", [(np.int16, 1), (np.int16, 2), (np.uint8, 1), (np.int32, 2),
                                             (np.float32, 1)])
def test_a_wav_file_read_through_a_window_gives_the_whole_files_values(tmp_path, monkeypatch, dtype, channels):
    """WavSignal (a window of frames moved along the file) against the file read whole by scipy and
    normalised by hand: equal at every sample time, between samples, backwards and out of range."""
    from conedea_plant.drives import wav

    monkeypatch.setattr(wav, "WINDOW", 257)  # many windows for a small file
    rng = np.random.default_rng(7)
    frames = 3001
    if dtype is np.float32:
        x = rng.uniform(-1.0, 1.0, (frames, channels)).astype(dtype)
        full = x.astype(float)
    elif dtype is np.uint8:
        x = rng.integers(0, 256, (frames, channels)).astype(dtype)
        full = (x.astype(float) - 128.0) / 128.0
    else:
        info = np.iinfo(dtype)
        x = rng.integers(info.min, info.max, (frames, channels), endpoint=True).astype(dtype)
        full = x.astype(float) / float(2 ** (8 * np.dtype(dtype).itemsize - 1))
    path = tmp_path / "x.wav"
    wavfile.write(path, 8000, x[:, 0] if channels == 1 else x)
    sig = drives.read_wav(path)
    assert isinstance(sig, wav.WavSignal) and sig.size == frames
    mono = full.mean(axis=1)
    np.testing.assert_array_equal(sig.samples, mono)
    whole = drives.AudioSignal(mono, 8000.0)  # the same signal held in memory
    k = np.arange(frames)
    tau = np.concatenate([k / 8000.0, rng.uniform(-1e-3, frames / 8000.0 + 1e-3, 500),
                          (k[::-1][:400] + 0.25) / 8000.0])
    np.testing.assert_array_equal([sig(t) for t in tau], [whole(t) for t in tau])
    x_ = tau * 8000.0
    j = np.clip(np.floor(x_).astype(int), 0, frames - 2)
    w = x_ - j
    want = np.where((x_ < 0) | (x_ > frames - 1), 0.0, (1.0 - w) * mono[j] + w * mono[np.minimum(j + 1, frames - 1)])
    np.testing.assert_allclose([sig(t) for t in tau], want, rtol=0, atol=1e-12)


def test_a_long_wav_file_is_read_in_memory_that_does_not_grow_with_it(tmp_path):
    import tracemalloc

    from conedea_plant.drives import wav

    frames = 40 * wav.WINDOW  # 2.6 M frames: 5 MB of 16-bit PCM, 21 MB as floats
    path = tmp_path / "long.wav"
    wavfile.write(path, 48000, (np.sin(np.arange(frames) * 0.01) * 30000).astype(np.int16))
    tracemalloc.start()
    sig = drives.read_wav(path)
    total = sum(sig(t) for t in np.arange(0, frames, 97) / 48000.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert np.isfinite(total)
    assert peak < 8 * 4 * wav.WINDOW  # a few windows of floats, not the 21 MB of the whole file
