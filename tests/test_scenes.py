"""Scenes run only the models their results need; `conedea play` turns a WAV into a WAV of pressure."""

import json

import numpy as np
import pytest
from scipy.io import wavfile

from conedea.report.audio import read_info_comment, write_pressure_wav
from conedea.cli import main
from conedea.scenes import COSIM, LINEAR, PERIODIC, STATIC, SceneError, load_scene, run_scene, scene_from_mapping


BASE = {"driver": {"kind": "sine", "bias": 1500.0, "amplitude": 600.0, "frequency": 400.0}}


def test_the_planner_picks_only_the_paths_needed():
    small = scene_from_mapping({**BASE, "results": {"want": ["spl", "modes"]}})
    assert small.plan() == {LINEAR: ["spl", "modes"]} and not small.needs_radiator
    disc = scene_from_mapping({**BASE, "results": {"want": ["disc_motion"]}})
    assert disc.plan() == {COSIM: ["disc_motion"]} and not disc.needs_radiator
    full = scene_from_mapping({**BASE, "results": {"want": ["static", "thd", "pressure"]}})
    assert full.plan() == {STATIC: ["static"], PERIODIC: ["thd"], COSIM: ["pressure"]} and full.needs_radiator
    cosim_thd = scene_from_mapping({**BASE, "results": {"want": ["thd"]}, "thd": {"method": "cosim"}})
    assert cosim_thd.plan() == {COSIM: ["thd"]}


def test_a_bad_scene_lists_every_problem(tmp_path):
    with pytest.raises(SceneError) as err:
        scene_from_mapping({"driver": {"kind": "sine", "bias": -1, "frequncy": 400},
                            "results": {"want": ["pressure", "spll"]}, "simulaton": {},
                            "speaker": {"set": {"t0": -1}}})
    text = "\n".join(err.value.problems)
    for fragment in ("unknown section [simulaton]", "did you mean simulation", "bias = -1",
                     "unknown key 'frequncy'", "did you mean frequency", "unknown result 'spll'",
                     "t0 = -1 m violates t0 > 0"):
        assert fragment in text, fragment
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(tmp_path / "none.toml")


def test_a_linear_scene_runs_no_fmu(tmp_path, monkeypatch):
    import conedea.cosim.speaker

    monkeypatch.setattr(conedea.cosim.speaker, "speaker_system", lambda *a, **k: pytest.fail("no FMU may run"))
    scene = scene_from_mapping({**BASE, "results": {"want": ["spl", "static"]}, "spl": {"points": 30}})
    summary = run_scene(scene, tmp_path)
    assert len(summary["results"]["spl"]["spl_db"]) == 30
    assert (tmp_path / "spl.png").exists() and (tmp_path / "static_profiles.png").exists()
    assert json.loads((tmp_path / "scene.json").read_text())["plan"] == {LINEAR: ["spl"], STATIC: ["static"]}


def test_a_time_domain_scene_writes_data_plots_and_sound(tmp_path, fmu_env):
    scene = scene_from_mapping({**BASE, "results": {"want": ["disc_motion", "pressure"]},
                                "simulation": {"duration": 0.01}})
    summary = run_scene(scene, tmp_path)
    assert summary["results"]["timeseries"]["rows"] == 481  # t = 0 and every 1/48 kHz step to 10 ms
    rate, p = wavfile.read(tmp_path / "pressure.wav")
    assert rate == 48000 and p.dtype == np.float32 and p.size == 481
    assert np.all(p[:130] == 0) and np.max(np.abs(p)) > 0.01  # silence until the sound arrives (~2.9 ms)
    assert (tmp_path / "timeseries.png").exists()


def test_a_scene_takes_the_receptor_angle_for_its_pressure_and_the_linear_paths_refuse_it(tmp_path, fmu_env):
    scene = scene_from_mapping({**BASE, "results": {"want": ["pressure"]}, "simulation": {"duration": 0.005},
                                "options": {"theta": 60.0, "disc_radiation": True}})
    run_scene(scene, tmp_path / "angle")
    run_scene(scene_from_mapping({**BASE, "results": {"want": ["pressure"]}, "simulation": {"duration": 0.005},
                                  "options": {"disc_radiation": True}}), tmp_path / "axis")
    _, p60 = wavfile.read(tmp_path / "angle" / "pressure.wav")
    _, p0 = wavfile.read(tmp_path / "axis" / "pressure.wav")
    assert np.max(np.abs(p60)) > 0.01 and np.max(np.abs(p60 - p0)) > 1e-3 * np.max(np.abs(p0))
    for want in (["spl"], ["thd"]):
        with pytest.raises(SceneError, match="theta = 60.0 is not available"):
            scene_from_mapping({**BASE, "results": {"want": want}, "options": {"theta": 60.0}})
    with pytest.raises(SceneError, match="theta = 95.0 violates 0 <= theta <= 90"):
        scene_from_mapping({**BASE, "results": {"want": ["pressure"]}, "options": {"theta": 95.0}})


def test_play_writes_a_wav_of_the_right_length_and_rate(tmp_path, fmu_env, capsys):
    rate = 16000
    t = np.arange(int(0.02 * rate)) / rate
    tone = (0.5 * np.sin(2 * np.pi * 500 * t) * 32767).astype(np.int16)
    src = tmp_path / "in.wav"
    wavfile.write(src, rate, np.column_stack([tone, tone]))  # stereo: channels averaged
    out = tmp_path / "out.wav"
    code = main(["play", str(src), str(out), "--bias", "1500", "--amplitude", "600", "--drive", "sqrt", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert code == 0
    got_rate, p = wavfile.read(out)
    assert got_rate == rate and p.size == tone.size and res["samples"] == tone.size
    # the default plays as it is: float samples scaled to the peak, the scale in the metadata
    assert p.dtype == np.float32 and np.max(np.abs(p)) == 1.0
    assert f"= {res['pascal_per_full_scale']:.9g} Pa" in read_info_comment(out)
    code = main(["play", str(src), str(tmp_path / "pa.wav"), "--scale", "pascal", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["pascal_per_full_scale"] is None
    _, pa = wavfile.read(tmp_path / "pa.wav")
    assert "pascal" in read_info_comment(tmp_path / "pa.wav")
    np.testing.assert_allclose(pa, p * res["pascal_per_full_scale"], rtol=1e-6, atol=1e-9)
    code = main(["play", str(src), str(tmp_path / "side.wav"), "--theta", "90", "--json"])  # beside the speaker
    assert code == 0 and json.loads(capsys.readouterr().out)["peak_pa"] != res["peak_pa"]
    code = main(["play", str(src), str(tmp_path / "norm.wav"), "--normalise", "--json"])
    res = json.loads(capsys.readouterr().out)
    _, q = wavfile.read(tmp_path / "norm.wav")
    assert q.dtype == np.int16 and np.max(np.abs(q)) == 32767
    assert f"{res['pascal_per_full_scale']:.9g} Pa" in read_info_comment(tmp_path / "norm.wav")


@pytest.mark.parametrize("content,fragment", [(None, "does not exist"), (b"not a wav", "not a readable WAV"),
                                              ("empty", "no samples"), ("nan", "not finite")])
def test_play_refuses_bad_audio(tmp_path, capsys, content, fragment):
    src = tmp_path / "bad.wav"
    if content == "empty":
        wavfile.write(src, 8000, np.zeros(0, dtype=np.int16))
    elif content == "nan":
        wavfile.write(src, 8000, np.array([0.0, np.nan, 0.1], dtype=np.float32))
    elif content is not None:
        src.write_bytes(content)
    code = main(["play", str(src), str(tmp_path / "o.wav")])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and not (tmp_path / "o.wav").exists()


def test_wav_writer_refuses_non_finite_pressure(tmp_path):
    from conedea.report.audio import AudioError

    with pytest.raises(AudioError, match="non-finite"):
        write_pressure_wav(tmp_path / "x.wav", np.array([0.0, np.nan]), 48000)
