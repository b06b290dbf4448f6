"""A hostile user's sweep of the command line (this round): each test is one defect found by running
``conedea`` with bad, extreme or odd inputs, outputs and signals, and fails on the code before its fix.

The standard: bad input gets one line naming the quantity and its bound (status 2, no traceback);
SIGINT and SIGTERM keep what was computed; no output is half-written or written where it must not be.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import numpy as np
import pytest
from scipy.io import wavfile

from conftest import assert_one_line_error, run


def _sigterm_self() -> None:
    """SIGTERM to this process, if a handler is there to catch it (else it would end pytest)."""
    if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
        raise AssertionError("SIGTERM has its default action during the run: it would end the process at once")
    os.kill(os.getpid(), signal.SIGTERM)


# ------------------------------------------------------------------------------ SIGTERM
def test_sigterm_during_a_sweep_keeps_the_points_done_with_status_143(capsys, tmp_path, monkeypatch):
    """``kill PID`` (SIGTERM) during thd-sweep: before, Python died at once (status -15, no line) and
    the workers of its process pool were orphaned; now it stops as on SIGINT, status 143."""
    from conedea.analysis import distortion

    real, calls = distortion._point_task, []

    def point(task):
        calls.append(task[3])
        if len(calls) == 3:
            _sigterm_self()  # while the third point runs
        return real(task)

    monkeypatch.setattr(distortion, "_point_task", point)
    code, out, err = run(capsys, "thd-sweep", "--points", "4", "--drives", "sine", "--workers", "1", "--out", tmp_path)
    assert code == 143 and err.strip().splitlines()[-1] == "conedea: interrupted (SIGTERM)", err
    kept = [json.loads(line) for line in (tmp_path / "points.jsonl").read_text().splitlines()]
    assert [p["frequency_hz"] for p in kept] == calls[:2]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the command's handler is gone again


@pytest.mark.parametrize("sigint", ["default", "ignored"])
def test_sigterm_during_play_keeps_the_samples_computed_and_no_temporary_file(capsys, tmp_path, fmu_env, sigint):
    """SIGTERM during the co-simulation of ``play``: before, the process died leaving
    ``.out.wav.*.tmp.samples`` and no WAV; now the samples so far are in out.wav, status 143. Also
    where the process ignores SIGINT (a background job of a shell, nohup: where SIGTERM is how a run
    is stopped), which once left SIGTERM undeferred: it reached the driver's Python step, fatal."""
    from conedea import interrupt

    if sigint == "ignored":
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # restored below, whatever happens

    rate = 8000
    src, out = tmp_path / "in.wav", tmp_path / "out.wav"
    wavfile.write(src, rate, (0.3 * np.sin(2 * np.pi * 440 * np.arange(60 * rate) / rate) * 32767).astype(np.int16))

    def shoot():  # once the co-simulation streams (SIGTERM deferred then, so it cannot end pytest)
        end = time.monotonic() + 120
        while time.monotonic() < end:
            if interrupt._active is not None and interrupt._active.blocks > 0:
                try:
                    _sigterm_self()
                except AssertionError:
                    interrupt._active.requested = True  # stop the run; the assertions below fail
                return
            time.sleep(0.01)

    shooter = threading.Thread(target=shoot, daemon=True)
    shooter.start()
    try:
        code, _, err = run(capsys, "play", src, out)
    finally:
        shooter.join()
        if sigint == "ignored":
            signal.signal(signal.SIGINT, previous)
    assert code == 143 and err.strip().splitlines()[-1] == "conedea: interrupted (SIGTERM)", err
    assert "fatal" not in err
    got_rate, p = wavfile.read(out)
    assert got_rate == rate and 0 < p.size < 60 * rate
    assert sorted(q.name for q in tmp_path.iterdir()) == ["in.wav", "out.wav"]


def test_sigterm_during_paper_keeps_the_figures_done_in_a_report_that_names_the_signal(capsys, tmp_path, monkeypatch):
    from conedea.report import paper

    def terminated(ctx):
        _sigterm_self()
        time.sleep(5)  # the signal's handler raises in this frame

    terminated.__name__ = "fig3"
    monkeypatch.setattr(paper, "FIGURES", [paper.fig2, terminated, paper.fig4])
    code, out, err = run(capsys, "paper", "--quick", "--out", tmp_path)
    assert code == 143 and err.strip().splitlines()[-1] == "conedea: interrupted (SIGTERM)", err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and [f["key"] for f in summary["figures"]] == ["fig2"]
    assert "**Interrupted** (SIGTERM)" in (tmp_path / "report.md").read_text()


# ------------------------------------------------------------------------------ outputs
@pytest.mark.parametrize("kind", ["device", "fifo", "slash"])
def test_an_output_that_is_a_device_a_pipe_or_a_folder_name_is_refused_before_the_work(capsys, tmp_path, kind,
                                                                                     monkeypatch):
    """``play in.wav /dev/null`` (here a link to it) or ``--plot`` into a named pipe: before, the
    atomic rename replaced the device or pipe by a regular file (as root: /dev/null itself), and
    ``play in.wav outdir/`` wrote a file named outdir. Now: one line, before any work."""
    import conedea.cosim.master

    monkeypatch.setattr(conedea.cosim.master.CoSimulation, "run", lambda *a, **k: pytest.fail("simulated in vain"))
    src = tmp_path / "in.wav"
    wavfile.write(src, 8000, np.zeros(80, dtype=np.int16))
    target = tmp_path / "target"
    if kind == "device":
        target.symlink_to(os.devnull)
        fragment = "it is a device, not a regular file"
    elif kind == "fifo":
        os.mkfifo(target)
        fragment = "it is a named pipe, not a regular file"
    else:
        target = f"{tmp_path / 'outdir'}/"
        fragment = "the name ends in a slash"
    assert_one_line_error(*run(capsys, "play", src, target), fragment)
    assert_one_line_error(*run(capsys, "static", "--plot", target), fragment)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["in.wav"] + ([] if kind == "slash" else ["target"]))
    if kind == "device":
        assert os.readlink(tmp_path / "target") == os.devnull
    if kind == "fifo":
        import stat

        assert stat.S_ISFIFO(os.stat(tmp_path / "target").st_mode)


def test_a_library_cannot_replace_a_device_through_the_atomic_writers(tmp_path):
    from conedea.io import OutputError, write_text

    link = tmp_path / "null"
    link.symlink_to(os.devnull)
    with pytest.raises(OutputError, match="it is a device"):
        write_text(link, "x")
    assert link.is_symlink() and list(tmp_path.iterdir()) == [link]


# ------------------------------------------------------------------------------ parameter files, --set
@pytest.mark.parametrize("text,fragment", [
    # a parameter's name as a section: was "unknown parameter 'x' (valid names: ...)"
    ("[k_e]\nx = 1\n", "parameter 'k_e' has no value in"),
    # a table without its value: was "unknown parameter 'unit'"
    ('k_e = { unit = "N/m" }\n', 'write k_e = NUMBER or k_e = { value = NUMBER, unit = "N/m" }'),
    # a section in a section: was applied silently (t0 = 1 m)
    ("[geometry]\n[geometry.sub]\nt0 = 1\n", "section [sub] in"),
])
def test_a_parameter_file_of_odd_shape_is_one_line_saying_what_to_write(capsys, tmp_path, text, fragment):
    path = tmp_path / "p.toml"
    path.write_text(text)
    assert_one_line_error(*run(capsys, "static", "--params", path), fragment)


def test_a_parameter_file_with_a_byte_order_mark_is_read(capsys, tmp_path):
    """An editor's UTF-8 byte-order mark: was 'not valid TOML: Invalid statement (at line 1, column 1)'."""
    path = tmp_path / "p.toml"
    path.write_bytes(b"\xef\xbb\xbfk_e = 80\n")
    code, out, err = run(capsys, "static", "--params", path, "--json")
    plain = tmp_path / "q.toml"
    plain.write_text("k_e = 80\n")
    assert code == 0 and json.loads(out) == json.loads(run(capsys, "static", "--params", plain, "--json")[1])


@pytest.mark.parametrize("command", [["static", "--params"], ["simulate"]])
def test_a_toml_input_that_never_ends_is_refused_not_read_forever(capsys, command):
    """``--params /dev/zero`` and ``simulate /dev/zero`` read forever before."""
    assert_one_line_error(*run(capsys, *command, "/dev/zero"), "is larger than 1 MB")


@pytest.mark.parametrize("argv,fragment", [
    (["--params", ""], "the parameter file's name is empty"),  # was Table 1, silently
    (["--set", "t0=1e-5", "--set", "t0=2e-5"], "parameter 't0' is set twice (t0=1e-5 and t0=2e-5)"),  # last won
    (["--set", "n=3", "--elements", "4"], "parameter 'n' is set twice (n=3 and n=4)"),
    # every digit, not the float 100000000000000004764729344
    (["--set", "n=99999999999999999999999999"], "n = 99999999999999999999999999 elements exceeds the budget"),
    (["--set", "n=inf"], "n = inf is not finite"),
    (["--set", "n=0"], "n = 0 violates integer n >= 1"),  # was "n = 0 1 violates"
])
def test_set_and_params_odd_values(capsys, argv, fragment):
    assert_one_line_error(*run(capsys, "static", *argv), fragment)


def test_a_scene_with_infinitely_many_elements_names_them(capsys, tmp_path):
    """[speaker] elements = 1e400 (TOML's inf): was 'numerical failure: cannot convert float
    infinity to integer'."""
    scene = tmp_path / "s.toml"
    scene.write_text('[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
                     '[results]\nwant = ["static"]\n[speaker]\nelements = 1e400\n')
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", tmp_path / "o"), "n = inf is not finite")


# ------------------------------------------------------------------------------ hangs and budgets
def test_limits_with_a_tolerance_finer_than_a_double_ends_at_adjacent_doubles(capsys):
    """``limits --tolerance 1e-300`` hung: the continuation's step fell below the voltage's
    resolution, so that V + dV == V was taken as a step forever."""
    code, out, err = run(capsys, "limits", "--tolerance", "1e-300", "--json")
    assert code == 0, err
    res = json.loads(out)
    V = res["limit_voltage_V"]
    assert 0 < res["tolerance_V"] <= 4 * np.spacing(V)
    coarse = json.loads(run(capsys, "limits", "--json")[1])  # the default 0.5 V bracket holds it
    assert abs(V - coarse["limit_voltage_V"]) <= coarse["tolerance_V"]


def test_a_circumferential_order_beyond_the_membrane_model_is_refused(capsys):
    """``modes --order 99999999999999999999`` printed modes at 5e21 Hz, status 0."""
    assert_one_line_error(*run(capsys, "modes", "--order", "99999999999999999999"),
                          "circumferential order m = 99999999999999999999 violates m <= 2 pi r_i / t0 = 2073")


def test_thd_at_a_frequency_whose_pressure_history_would_not_fit_is_refused_before_the_work(capsys):
    """``thd --frequency 1e8`` ran 79 s and failed allocating 39.5 GiB (the retarded pressure's
    history spans the sound's 2.9 ms delay in samples of a 10 ns period); its warning suggested
    --elements 132284, beyond the budget of 100000 elements."""
    code, out, err = run(capsys, "thd", "--frequency", "1e8")
    assert code == 2 and out == "" and "Traceback" not in err
    warning, error = err.strip().splitlines()
    assert "no number of elements within the budget of 100000 resolves it" in warning
    assert error.startswith("conedea: error: frequency = 1e+08 Hz: the pressure needs") and "bound of 2 GB" in error


def test_a_periodic_balance_too_large_for_memory_is_refused_before_the_work(capsys):
    """``thd --harmonics 300`` ran 75 s to a peak of 13.8 GB (the harmonics option allows 4096;
    1000 failed allocating 119 GiB), ``thd --elements 10000`` asks for 3.5 GB: refused in one line."""
    assert_one_line_error(*run(capsys, "thd", "--harmonics", "300", "--frequency", "1000"),
                          "harmonics = 300 with n = 5 elements: the Newton system of the periodic steady state needs")
    assert_one_line_error(*run(capsys, "thd", "--elements", "10000"), "more than the bound of 2 GB")


# ------------------------------------------------------------------------------ drive settings
@pytest.mark.parametrize("argv,fragment", [
    # were "voltage V = inf and force F = 0.0 must be finite" and "the voltage function must return
    # finite values, one per time"
    (["thd", "--amplitude", "1e308"], "amplitude = 1e+308 V violates amplitude <= 1e+06 V"),
    (["imd", "--amplitude", "1e308"], "amplitude = 1e+308 V violates amplitude <= 1e+06 V"),
    (["imd", "--ratio", "1e308"], "ratio = 1e+308 violates ratio <= 1e+06"),
    (["thd", "--bias", "1e7"], "bias = 10000000.0 V violates bias <= 1e+06 V"),
    (["spl", "--amplitude", "1e308", "--points", "3"], "Va = 1e+308 V violates Va <= 1e+06 V"),  # was status 0, inf
    # was a 300-digit integer
    (["thd", "--harmonics", "1e308"], "harmonics = 1e308 violates 1 <= harmonics <= 4096"),
])
def test_absurd_drive_settings_name_the_setting_and_its_bound(capsys, argv, fragment):
    assert_one_line_error(*run(capsys, *argv), fragment)


def test_a_start_time_whose_phase_overflows_is_refused(capsys, tmp_path):
    """t_start = -1e308 ended in 'driver: initialisation failed: ValueError: math domain error',
    t_start = 1e308 in overflow warnings."""
    from conedea_plant import drives

    for t_start in (-1e308, 1e308):
        with pytest.raises(drives.DriveError, match=r"t_start = .*e\+308 s violates \|t_start\| <= 1e\+09 s"):
            drives.Sine(V0=1500.0, Va=600.0, f=400.0, t_start=t_start)
    scene = tmp_path / "s.toml"
    scene.write_text('[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
                     't_start = -1e308\n[results]\nwant = ["pressure"]\n[simulation]\nduration = 0.001\n')
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", tmp_path / "o"),
                          "[driver] t_start = -1e+308 s violates |t_start| <= 1e+09 s")


# ------------------------------------------------------------------------------ WAV inputs
def _pcm24(path, rate, frames: np.ndarray, cut: int = 0) -> np.ndarray:
    """A 24-bit PCM WAV of ``frames`` (int32 in the 24-bit range, (frames, channels)), its last
    ``cut`` bytes cut off; the values scipy's whole read gives (left-justified int32)."""
    import struct

    frames = np.atleast_2d(frames.T).T
    channels = frames.shape[1]
    x = frames.astype(np.int32).ravel()
    data = np.stack([x & 255, (x >> 8) & 255, (x >> 16) & 255], axis=1).astype(np.uint8).tobytes()
    fmt = struct.pack("<HHIIHH", 1, channels, rate, 3 * channels * rate, 3 * channels, 24)
    body = b"WAVE" + b"fmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", len(data)) + data
    blob = b"RIFF" + struct.pack("<I", len(body)) + body
    path.write_bytes(blob[: len(blob) - cut])
    return (frames * 256).astype(np.int32)


def test_a_24_bit_wav_is_streamed_in_windows_with_the_values_scipy_reads(tmp_path, monkeypatch):
    """24-bit PCM was read whole into memory (AudioSignal), unlike the other formats; a 24-bit file
    cut short inside a sample was refused with numpy's 'cannot reshape array of size 449 into
    shape (3)'. Now both stream through the window (here 64 frames) with scipy's values."""
    from conedea_plant.drives import wav

    monkeypatch.setattr(wav, "WINDOW", 64)
    rng = np.random.default_rng(1)
    frames = rng.integers(-(2**23), 2**23, size=(1000, 2))
    left_justified = _pcm24(tmp_path / "a.wav", 8000, frames)
    signal = wav.read_wav(tmp_path / "a.wav")
    assert isinstance(signal, wav.WavSignal) and signal.size == 1000
    expected = wav._normalised(left_justified)
    assert np.array_equal(signal.samples, expected)
    tau = np.sort(rng.uniform(0, signal.duration, 300))  # interpolation across the windows
    assert np.array_equal(signal.values(tau), wav.AudioSignal(expected, 8000.0).values(tau))
    _pcm24(tmp_path / "cut.wav", 8000, frames, cut=7)  # 7 bytes: the last frame (6) and one byte
    cut = wav.read_wav(tmp_path / "cut.wav")
    assert cut.size == 998 and np.array_equal(cut.samples, expected[:998])


@pytest.mark.parametrize("kind,fragment", [
    ("header", "is not a readable WAV file: its format chunk is cut short"),  # was "unpack requires a buffer"
    ("device", "is not a regular file (a device or a pipe)"),  # was "does not exist"
])
def test_a_wav_input_cut_in_its_header_or_a_device_says_so(capsys, tmp_path, kind, fragment):
    src = tmp_path / "in.wav"
    if kind == "header":
        wavfile.write(src, 8000, np.zeros(80, dtype=np.int16))
        src.write_bytes(src.read_bytes()[:20])
    else:
        src.symlink_to("/dev/zero")
    assert_one_line_error(*run(capsys, "play", src, tmp_path / "out.wav"), fragment)


def test_play_at_a_sample_rate_below_the_sound_delay_is_refused_before_simulating(capsys, tmp_path, monkeypatch):
    """A 100 Hz WAV: every step (10 ms) is longer than the sound's 2.9 ms way to the receptor; it
    failed in the FMU's first doStep with a message naming neither the input nor its rate."""
    import conedea.cosim.master

    monkeypatch.setattr(conedea.cosim.master.CoSimulation, "run", lambda *a, **k: pytest.fail("simulated in vain"))
    src = tmp_path / "in.wav"
    wavfile.write(src, 100, np.zeros(80, dtype=np.int16))
    assert_one_line_error(*run(capsys, "play", src, tmp_path / "out.wav"),
                          "the input's sample rate 100 Hz is too low")


def test_a_scene_shorter_than_one_step_is_refused(capsys, tmp_path):
    """duration = 1e-9 s ran no step and wrote a one-sample WAV, status 0."""
    scene = tmp_path / "s.toml"
    scene.write_text('[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
                     '[results]\nwant = ["pressure"]\n[simulation]\nduration = 1e-9\n')
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", tmp_path / "o"),
                          "[simulation] duration = 1e-09 s is shorter than one communication step")


# ------------------------------------------------------------------------------ sweeps
@pytest.mark.parametrize("argv,fragment", [
    # was "numerical failure: Python int too large to convert to C int"; 1000 would start 1000 processes
    (["thd-sweep", "--workers", "99999999999999", "--points", "2"], "processes exceed the budget of"),
    (["paper", "--workers", "99999999999999"], "processes exceed the budget of"),
    # every point computed twice and recorded twice
    (["thd-sweep", "--drives", "sine,sine", "--points", "2"], "--drives: sine given twice"),
    # was an allocation of 745 GiB
    (["design", "--points", "99999999999", "--vary", "k_e"], "99999999999 points exceed the budget of 100000"),
])
def test_sweep_requests_beyond_reason_are_refused_before_the_work(capsys, tmp_path, argv, fragment):
    assert_one_line_error(*run(capsys, *argv, "--out", tmp_path / "out"), fragment)
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------ benchmark scripts
HELP_PROBE = """
import contextlib, io, runpy, sys
bad = []
import os
sys.path.insert(0, os.path.dirname(sys.argv[1]))  # as running a script puts its folder first
for path in sys.argv[1:]:
    sys.argv = [path, "--help"]
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            runpy.run_path(path, run_name="__main__")
        bad.append(f"{path}: ran without printing its usage")
    except SystemExit as exc:
        if exc.code not in (0, None) or "usage:" not in out.getvalue():
            bad.append(f"{path}: status {exc.code}: {out.getvalue()[-200:]}")
    except BaseException as exc:
        bad.append(f"{path}: {type(exc).__name__}: {exc}")
print("\\n".join(bad))
"""


def test_every_benchmark_script_prints_its_usage_on_help_without_running():
    """``bench_memory.py --help`` raised 'could not convert string to float', bench_cli_startup.py
    'invalid literal for int()', chain_outputs.py and reference_fmus.py took --help for a path,
    air_rational_study.py and imd_agreement.py ran their study (44 s and 5 s)."""
    import subprocess
    import sys
    from pathlib import Path

    scripts = sorted(str(p) for p in (Path(__file__).parent / "benchmarks").glob("*.py"))
    run = subprocess.run([sys.executable, "-c", HELP_PROBE, *scripts], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stdout.strip() == "", run.stdout + run.stderr


# ------------------------------------------------------------------------------ a HOME that cannot be written
def test_caches_fall_back_to_a_private_temporary_folder_where_home_cannot_be_written(tmp_path, monkeypatch):
    """With ~/.cache unwritable (a service user; nobody with a 0700 HOME), ``play`` failed with
    '.../.cache/conedea/fmu/n5-.../ConeDEADynamics.fmu: Permission denied' (the FMUs), then with
    'component speaker could not be run: Permission denied' (the master's C loop), and every
    command that imports matplotlib (python-control does) printed its 3-line warning."""
    from conedea import io

    blocked = tmp_path / "not-a-folder"
    blocked.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    folder = io.user_cache_folder("fmu", "n5-x")
    assert folder.parent.parent.name == f"conedea-cache-{os.getuid()}" and folder.is_relative_to(folder.parent.parent)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert io.user_cache_folder("stepper") == tmp_path / "cache" / "conedea" / "stepper"
    monkeypatch.setenv("MPLCONFIGDIR", "")  # recorded, so that what the call sets is undone after the test
    monkeypatch.delenv("MPLCONFIGDIR")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(blocked))
    io.matplotlib_config_place()
    assert os.environ["MPLCONFIGDIR"].endswith(f"conedea-matplotlib-{os.getuid()}")


def test_a_user_whose_home_cannot_be_written_gets_no_matplotlib_warnings(tmp_path):
    """The same as a process: root without its file-permission capabilities (setpriv), with a
    HOME of another user's 0700: ``static --plot`` writes its figure and nothing on stderr."""
    import shutil
    import subprocess
    import sys

    if os.geteuid() != 0 or not shutil.which("setpriv"):
        pytest.skip("needs root and setpriv to take the file-permission capabilities away")
    base = tmp_path / "base"
    home = base / "home"
    home.mkdir(parents=True)
    os.chown(home, 65534, 65534)
    home.chmod(0o700)
    drop = "-dac_override,-dac_read_search,-fowner"
    env = {k: v for k, v in os.environ.items() if k not in ("MPLCONFIGDIR", "XDG_CONFIG_HOME")} | {"HOME": str(home)}
    run = subprocess.run(["setpriv", f"--bounding-set={drop}", f"--inh-caps={drop}", sys.executable, "-m", "conedea",
                          "static", "--plot", str(base / "x.png")], capture_output=True, text=True, env=env,
                         timeout=300)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert (base / "x.png").stat().st_size > 0
