"""The command line, as a user calls it: JSON on stdout, PNG figures, one-line errors with status 2."""

import json

import numpy as np
import pytest

from conedea.cli import main
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.statics import equilibrium


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_static_json(capsys):
    code, out, err = run(capsys, "static", "--voltage", "2500", "--json")
    assert code == 0 and err == ""
    res = json.loads(out)  # nothing but the JSON on stdout
    assert set(res) == {"z_disc_m", "r_m", "z_m", "lambda1", "lambda2", "capacitance_F"}
    assert len(res["r_m"]) == len(res["z_m"]) == 6 and len(res["lambda1"]) == 5
    eq = equilibrium(ConeDEA(default_parameters()), 2500.0)
    assert res["z_disc_m"] == pytest.approx(eq.z_disc, rel=1e-12)
    assert res["r_m"][0] == 0.036 and res["r_m"][-1] == 0.0165 and res["z_m"][-1] == res["z_disc_m"]


def test_static_plot_and_options(capsys, tmp_path):
    params = tmp_path / "speaker.toml"
    params.write_text("\n".join(f"{k} = {v!r}" for k, v in default_parameters().as_dict().items()))
    png = tmp_path / "profile.png"
    code, out, err = run(capsys, "static", "--voltage", "1000", "--params", str(params), "--set", "M_e=0.006",
                         "--elements", "8", "--plot", str(png))
    assert code == 0 and "disc position" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, _ = run(capsys, "static", "--elements", "8", "--json")
    assert len(json.loads(out)["lambda1"]) == 8


def test_force_displacement_json(capsys):
    code, out, _ = run(capsys, "force-displacement", "--voltage", "0", "--z-min", "0.005", "--z-max", "0.02",
                       "--points", "21", "--json")
    res = json.loads(out)
    assert code == 0 and len(res["z_disc_m"]) == len(res["force_N"]) == 21
    assert np.all(np.diff(res["force_N"]) > 0)
    z0 = equilibrium(ConeDEA(default_parameters()), 0.0).z_disc
    assert np.interp(z0, res["z_disc_m"], res["force_N"]) == pytest.approx(0.0, abs=0.01)


def test_modes_json_and_plot(capsys, tmp_path):
    png = tmp_path / "modes.png"
    code, out, _ = run(capsys, "modes", "--bias", "1500", "--json", "--plot", str(png))
    res = json.loads(out)
    assert code == 0 and png.exists()
    f = res["frequencies_hz"]
    assert f == sorted(f) and len(f) == len(res["kinds"]) == len(res["shapes"]) == 9
    assert res["kinds"][0] == "pumping" and len(res["shapes"][0]) == 9


@pytest.mark.parametrize("argv,fragment", [
    (["static", "--set", "t0=-1"], "t0 = -1 m violates t0 > 0"),
    (["static", "--set", "k_ee=1"], "did you mean k_e"),
    (["static", "--voltage", "nan"], "is not finite"),
    (["static", "--voltage", "9000"], "no stable equilibrium beyond V ="),
    (["modes", "--elements", "0"], "must be >= 1"),
    (["static", "--params", "/nonexistent.toml"], "cannot read parameter file"),
    (["force-displacement", "--z-min", "0.02", "--z-max", "0.01"], "must be smaller than --z-max"),
    (["static", "--plot", "/nonexistent-dir/x.png"], "cannot write the figure"),
    (["nosuchcommand"], "invalid choice"),
])
def test_bad_input_is_one_line_with_status_2(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0] and "Traceback" not in err


def test_python_dash_m_conedea_runs_the_same_cli():
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-m", "conedea", "static", "--json"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert "z_disc_m" in json.loads(run.stdout)
