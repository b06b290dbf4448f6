"""Results as objects: the JSON record and the figure of each command; every --plot writes a real
figure; the plot conventions of issue 13 (units, dB, node panels, percent ticks, noise floor)."""

import json

import numpy as np
import pytest

from conedea.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


def _command(name: str):
    """The registered command ``name`` (its module imported: the CLI imports them lazily)."""
    from conedea.cli.app import build_parser
    from conedea.cli.common import _COMMANDS

    build_parser(every=True)
    return _COMMANDS[name]


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_limits_plot_is_the_branch_up_to_the_limit(capsys, tmp_path):
    from conedea_plant import ConeDEA, default_parameters
    from conedea_plant.statics import equilibrium

    png = tmp_path / "limits.png"
    code, out, _ = _run(capsys, "limits", "--plot", png, "--json")
    res = json.loads(out)
    assert code == 0 and png.read_bytes()[:8] == PNG
    assert {"limit_voltage_V", "tolerance_V", "reason", "z_disc_m", "max_field_V_per_m", "force_N"} <= set(res)
    assert not any(k.startswith("branch") for k in res)  # the figure's data stay out of the record
    # the figure's branch: the equilibrium of the statics solver at its voltages, ending at the limit
    import argparse

    args = argparse.Namespace(force=0.0, tolerance=0.5, plot="x.png")
    result = _command("limits").run(args, default_parameters())
    V, z = result.branch_voltage_V, result.branch_z_disc_m
    assert V[0] == 0.0 and V[-1] == pytest.approx(res["limit_voltage_V"]) and z[-1] == res["z_disc_m"]
    assert z[20] == pytest.approx(equilibrium(ConeDEA(default_parameters()), float(V[20])).z_disc, rel=1e-9)
    fig = result.plot()
    line = fig.axes[0].lines[0]
    assert np.allclose(line.get_ydata(), z * 1e3) and "[mm]" in fig.axes[0].get_ylabel()
    assert "[V]" in fig.axes[0].get_xlabel()


def test_single_axes_results_draw_onto_given_axes(capsys):
    import matplotlib.pyplot as plt


    fig, ax = plt.subplots()
    code, out, _ = _run(capsys, "static", "--voltage", "1000", "--json")
    assert code == 0 and set(json.loads(out)) == {"z_disc_m", "r_m", "z_m", "lambda1", "lambda2", "capacitance_F"}
    import argparse

    from conedea_plant import default_parameters

    res = _command("static").run(argparse.Namespace(voltage=1000.0, force=0.0, plot=None), default_parameters())
    assert res.plot(ax=ax) is fig and len(ax.lines) == 5  # two profiles (membrane and disc each), z = 0
    plt.close(fig)


def test_bode_magnitude_is_in_db(capsys, tmp_path):
    import argparse

    from conedea_plant import default_parameters
    from conedea_plant.options import Options

    args = argparse.Namespace(bias=1500.0, output="disc", fmin=None, fmax=None, points=20, freqs=None,
                              options=Options(), plot=None)
    res = _command("bode").run(args, default_parameters())
    fig = res.plot()
    ax = fig.axes[0]
    assert np.allclose(ax.lines[0].get_ydata(), 20 * np.log10(res.magnitude))
    assert ax.get_ylabel() == "|dz_disc/dV| [dB re 1 m/V]" and ax.get_xscale() == "log"


def test_time_series_panels_have_units_and_every_moving_node():
    from conedea.report.plots import timeseries

    t = np.linspace(0, 1e-3, 11)
    curves = {"driver.V": (t, 1500 + 0 * t), "dea.z_disc": (t, 0.01 + 0 * t), "radiator.p": (t, 0 * t),
              **{f"dea.z[{j}]": (t, 1e-3 * j + 0 * t) for j in range(6)}}
    fig = timeseries(curves, "test")
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()]
    assert labels == ["V [V]", "p [Pa]", "z_disc [mm]", "z_j [mm]"]
    nodes = fig.axes[3]
    assert [line.get_label() for line in nodes.lines] == [f"j = {j}" for j in range(1, 6)]  # no fixed edge j = 0
    assert np.allclose(nodes.lines[0].get_ydata(), 1.0)  # z_1 = 1 mm, drawn in mm
    assert fig.axes[-1].get_xlabel() == "t [ms]"


def test_thd_axes_have_plain_percent_ticks_and_noise_is_not_drawn():
    from conedea.report.plots_thd import NOISE_FLOOR, spl_thd, thd_point

    fig = spl_thd(np.array([100.0, 200.0, 400.0]), {"sine": {"thd": [0.4, 0.04, 0.004], "spl_db": [60, 70, 80]}},
                  "f [Hz]", "test")
    fig.canvas.draw()
    ticks = [t.get_text() for t in fig.axes[1].get_yticklabels() if t.get_text()]
    assert ticks and all("10^" not in t and "times" not in t for t in ticks)
    assert {"1", "10"} <= set(ticks) or {"2", "20"} <= set(ticks)
    assert "20 µPa" in fig.axes[0].get_ylabel()
    amps = [0.2, 0.02, 0.2 * NOISE_FLOOR / 10, 0.001]
    fig = thd_point([{"drive": "sqrt", "frequency_hz": 400.0, "thd": 0.1, "harmonics_pa": amps,
                      "waveform": {"time_s": [0.0, 1e-3], "pressure_pa": [0.0, 0.1]}}], "test")
    heights = [bar.get_height() for bar in fig.axes[1].patches]
    assert np.isnan(heights[2]) and np.allclose([heights[0], heights[1], heights[3]], [200.0, 20.0, 1.0])


def test_a_thd_above_100_percent_is_explained_from_the_numbers():
    """An SPL dip of the fundamental names an anti-resonance; 2 f on an eigenfrequency names a
    resonant harmonic."""
    from conedea.report.plots_thd import _why_large

    x = np.array([100.0, 110.0, 120.0, 260.0, 264.0, 270.0])
    spl = np.array([40.0, 35.0, 41.0, 60.0, 61.0, 62.0])
    assert "anti-resonance" in _why_large(x, spl, 1, [520.0])
    assert _why_large(x, spl, 4, [35.0, 520.0]) == "2 f = 528 Hz lies on mode 2 (520 Hz): that harmonic is resonant"
    assert _why_large(x, spl, 4, [700.0]) == "the harmonics exceed the fundamental"


def test_simulate_and_play_plot_their_time_series(capsys, tmp_path, fmus, monkeypatch):
    from scipy.io import wavfile

    folder = next(iter(fmus.values())).parent
    monkeypatch.setenv("CONEDEA_FMU_DIR", str(folder.parent))
    (folder.parent / "n5").exists() or (folder.parent / "n5").symlink_to(folder)
    scene = tmp_path / "scene.toml"
    scene.write_text('[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
                     '[results]\nwant = ["disc_motion", "node_motion"]\n[simulation]\nduration = 0.002\n')
    png = tmp_path / "sim.png"
    code, out, err = _run(capsys, "simulate", scene, "--out", tmp_path / "out", "--plot", png)
    assert code == 0, err
    assert png.read_bytes()[:8] == PNG and f"figure written to {png}" in out
    rate = 8000
    t = np.arange(40) / rate
    wavfile.write(tmp_path / "in.wav", rate, (0.5 * np.sin(2 * np.pi * 500 * t) * 32767).astype(np.int16))
    png = tmp_path / "play.png"
    code, out, err = _run(capsys, "play", tmp_path / "in.wav", tmp_path / "out.wav", "--plot", png)
    assert code == 0, err
    assert png.read_bytes()[:8] == PNG
    # a scene without time series has nothing for --plot: refused before anything runs
    scene.write_text('[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
                     '[results]\nwant = ["modes"]\n')
    code, _, err = _run(capsys, "simulate", scene, "--out", tmp_path / "out2", "--plot", png)
    assert code == 2 and "this scene names none" in err and not (tmp_path / "out2").exists()
