"""Bad input, end to end (issue 7): every user entry point fed bad values answers with a clear
message naming the quantity (and its bound), the host does not crash, and nothing already computed
is lost. The entry points: the command line, parameter files, scene files, FMU inputs and
parameters (alone and under the master), and audio files for ``conedea play``.

Each table row is (what is fed, the fragment the message must contain). The README lists the limits.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from scipy.io import wavfile

from conftest import assert_one_line_error, run, unprivileged

H48 = 1.0 / 48000.0


# ------------------------------------------------------------------------------ command line
CLI = [
    # issue 13, second pass: frequencies whose periods leave floating point; negative numbers in
    # exponent form are values, not options
    (["thd", "--frequency", "1e-308"], "thd: argument --frequency: 1e-308 Hz is outside 0.001 to 1e+08 Hz"),
    (["thd", "--frequency", "1e308"], "1e+308 Hz is outside 0.001 to 1e+08 Hz"),
    (["directivity", "--frequency", "1e308"], "directivity: argument --frequency: 1e+308 Hz is outside"),
    (["thd-sweep", "--fmin", "1e308", "--fmax", "1e308", "--points", "1"], "argument --fmin: 1e+308 Hz is outside"),
    (["imd", "--f1", "1e-9"], "imd: argument --f1: 1e-09 Hz is outside"),
    (["static", "--voltage", "-5e3"], "no stable equilibrium beyond V = -4115.7"),
    (["static", "--voltage", "nan"], "is not finite"),
    (["static", "--voltage", "abc"], "'abc' is not a number"),
    (["static", "--voltage", "9000"], "no stable equilibrium beyond V = 4115.7"),
    (["static", "--set", "t0=-1"], "t0 = -1 m violates t0 > 0"),
    (["static", "--set", "t0"], "override 't0' is not of the form NAME=VALUE"),
    (["static", "--set", "t0=thin"], "'thin' is not a number (SI unit m)"),
    (["static", "--set", "k_ee=1"], "did you mean k_e"),
    (["static", "--set", "n=2.5"], "n = 2.5 must be an integer"),
    (["static", "--set", "lambda_p=0.5"], "lambda_p = 0.5 violates lambda_p >= 1"),
    (["static", "--set", "r_i=0.05"], "r_i = 0.05 m must be smaller than r_o = 0.036 m"),
    (["modes", "--elements", "0"], "0 must be >= 1"),
    (["modes", "--elements", "x"], "'x' is not an integer"),
    (["modes", "--bias", "inf"], "is not finite"),
    (["force-displacement", "--z-min", "0.02", "--z-max", "0.01"], "must be smaller than --z-max"),
    (["limits", "--tolerance", "0"], "--tolerance 0.0 must be > 0"),
    (["spl", "--fmin", "100", "--fmax", "10"], "fmax = 10.0 Hz must be > fmin = 100.0 Hz"),
    (["spl", "--fmin", "-5"], "fmin = -5.0 Hz must be > 0"),
    (["spl", "--amplitude", "0"], "Va = 0.0 V must be finite and > 0"),
    (["spl", "--freqs", "100,abc"], "the frequency 'abc' in '100,abc' is not a number"),
    (["spl", "--freqs", "100", "--fmin", "20"], "--freqs cannot be combined with --fmin"),
    (["bode", "--output", "speed"], "invalid choice: 'speed'"),
    (["thd", "--frequency", "0"], "frequency = 0.0 Hz violates frequency > 0"),
    (["thd", "--bias", "0"], "bias = 0.0 V violates bias > 0 (the THD needs a fundamental)"),
    (["thd", "--drive", "sqrt", "--amplitude", "2000"], "the square-rooted drive (Eq. 22) needs Va <= V0"),
    (["thd", "--drive", "sine", "--amplitude", "3000"], "loss of tension"),
    (["thd", "--harmonics", "0"], "harmonics = 0 violates 1 <= harmonics <= 4096"),
    (["thd-sweep", "--fmin", "0"], "need 0 < --fmin <= --fmax"),
    (["thd-sweep", "--drives", "saw"], "unknown drive(s) saw"),
    (["paper", "--only", "fig9"], "unknown figure(s) fig9"),
    (["simulate", "/nonexistent/scene.toml"], "cannot read scene file"),
    (["static", "--plot", "/nonexistent-dir/x.png"], "cannot write the figure"),
    (["sing"], "invalid choice: 'sing'"),
    # issue 13: the true limit, budgets, failures of other libraries on one line, no doubled prefix
    (["static", "--voltage", "1e308"], "no stable equilibrium beyond V = 4115.7"),
    (["static", "--voltage", "1e10"], "no stable equilibrium beyond V = 4115.7"),
    (["spl", "--points", "10000000"], "10000000 points exceed the budget of 100000"),
    (["spl", "--set", "eta=1e308", "--points", "5"], "is singular"),
    (["static", "--set", "l_e=-1e300"], "no stable equilibrium"),
    (["static", "--set", "t0=1e-300"], "no stable equilibrium"),
    (["static", "--set", "n=99999999999999999999"], "exceeds the budget of 100000"),
    (["simulate", "/dev/null/scene.toml"], "cannot read scene file"),
]


def test_the_command_is_named_once_in_an_argument_error(capsys):
    code, out, err = run(capsys, "modes", "--bias")
    assert_one_line_error(code, out, err, "conedea: error: modes: argument --bias: expected one argument")


def test_an_output_folder_that_cannot_be_made_is_one_line(capsys, tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(DRIVER + WANT)
    (tmp_path / "file").write_text("")
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", tmp_path / "file" / "out"),
                          "cannot create the output folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "scene.toml"]


def test_json_is_strict_a_zero_pressure_is_null_not_minus_infinity(capsys):
    code, out, err = run(capsys, "spl", "--bias", "0", "--points", "3", "--json")
    assert code == 0 and err == ""  # no floating-point warning either: -inf dB is the answer
    res = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert res["spl_db"] == [None, None, None]


def test_thd_far_beyond_the_resolved_band_warns_as_spl_does(capsys):
    code, out, err = run(capsys, "thd", "--frequency", "1e6", "--json")
    assert code == 0 and json.loads(out)["frequency_hz"] == 1e6
    assert err.startswith("conedea: warning: frequencies up to 1e+06 Hz exceed the highest resolved frequency")
    assert len(err.strip().splitlines()) == 1


def test_floating_point_warnings_are_one_line_when_the_command_succeeds(capsys, monkeypatch):
    import warnings

    import conedea.cli.common as common

    from conedea.cli.app import build_parser

    build_parser(every=True)  # the CLI imports the commands' modules lazily
    cmd = common._COMMANDS["limits"]

    def noisy(args, params):
        warnings.warn("overflow encountered in multiply", RuntimeWarning)
        return cmd.run(args, params)

    monkeypatch.setitem(common._COMMANDS, "limits", common.Command("limits", cmd.help, cmd.add_arguments, noisy, cmd.text))
    code, out, err = run(capsys, "limits")
    assert code == 0
    assert err.strip().splitlines() == [
        f"conedea: warning: floating-point trouble: overflow encountered in multiply "
        f"(in test_bad_input_catalogue.py, line {noisy.__code__.co_firstlineno + 1}); check the result"]


def test_predistorted_causes_say_how_the_mechanical_part_is_computed(capsys):
    code, out, _ = run(capsys, "thd", "--drive", "predistorted", "--causes")
    assert code == 0
    assert "mechanics alone (the square-rooted drive at the same V0 and Va" in out
    assert "THD due to the mechanics (square-rooted drive)" not in out


@pytest.mark.parametrize("argv,fragment", CLI, ids=[" ".join(a) for a, _ in CLI])
def test_command_line(capsys, argv, fragment):
    assert_one_line_error(*run(capsys, *argv), fragment)


# ------------------------------------------------------------------------------ parameter files
TABLE1_LINES = {
    "r_i": "0.0165", "r_o": "0.036", "t0": "5e-5", "lambda_p": "1.2", "n": "5", "C10": "2.4e5",
    "C20": "-3e4", "C30": "2e4", "eta": "600.0", "epsilon": "2.478e-11", "rho_e": "1230.0", "M_e": "0.005",
    "k_e": "50.0", "l_e": "0.04", "B_zn": "0.65", "h_r": "1.0", "rho0": "1.2", "c0": "343.0",
}


def parameter_file(**changes):
    values = dict(TABLE1_LINES, **changes)
    return "\n".join(f"{k} = {v}" for k, v in values.items() if v is not None) + "\n"


PARAMETER_FILES = [
    (None, "cannot read parameter file"),
    ("this is [not toml", "is not valid TOML"),
    ("base = 'none'\n", "missing parameter 'r_i'"),
    (b"\xff\xfek_e = 80\n", "is not UTF-8 text"),
    ("n = 99999999999999999999\n", "n = 99999999999999999999 elements exceeds the budget of 100000"),
    ("t0 = 1" + "0" * 400 + "\n", "t0 = 10000000... (401 digits) is beyond the range of a float"),
    ("base = 'table2'\n", "cannot read parameter file"),
    ("base = 3\n", "base = 3 in"),
    (parameter_file(t0='{ value = 50, unit = "um" }'), "parameter 't0' is given in 'um'; give it in the SI unit 'm'"),
    (parameter_file(t0='{ value = 5e-5, unti = "m" }'), "parameter 't0' has unknown fields ['unti']"),
    (parameter_file(tt0="1e-5"), "unknown parameter 'tt0' (did you mean t0"),
    ("base = 'none'\n" + parameter_file(M_e=None), "missing parameter 'M_e' (mass of the rigid central disc, in kg)"),
    (parameter_file(t0="-5e-5"), "t0 = -5e-05 m violates t0 > 0"),
    (parameter_file(eta="-1"), "eta = -1 Pa*s violates eta >= 0"),
    (parameter_file(t0='"thin"'), "t0 = 'thin' is not a number"),
    (parameter_file(t0="true"), "t0 = True is not a number"),
    (parameter_file(t0="nan"), "t0 = nan is not finite"),
    (parameter_file(n="2.5"), "n = 2.5 must be an integer"),
    (parameter_file(r_i="0.04"), "r_i = 0.04 m must be smaller than r_o = 0.036 m"),
    (parameter_file() + "[more]\nt0 = 5e-5\n", "parameter 't0' is given twice"),
    (parameter_file(tt0="1e-5").replace("r_i", "base = 'none'\nr_i", 1), "unknown parameter 'tt0'"),
]


@pytest.mark.parametrize("text,fragment", PARAMETER_FILES, ids=[f for _, f in PARAMETER_FILES])
def test_parameter_file(capsys, tmp_path, text, fragment):
    path = tmp_path / "speaker.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    elif text is not None:
        path.write_text(text)
    assert_one_line_error(*run(capsys, "static", "--params", path), fragment)


def test_a_parameter_file_is_an_overlay_on_table1_or_a_named_base(tmp_path, table1):
    """Only what a file names changes: ``k_e = 80`` is Table 1 with a stiffer spring; ``base`` names
    Table 1 or another file (relative to this one), itself an overlay."""
    from conedea_plant import load_parameters

    (tmp_path / "stiff.toml").write_text("k_e = 80\n")
    assert load_parameters(tmp_path / "stiff.toml") == table1.replace(k_e=80.0)
    (tmp_path / "heavy.toml").write_text('base = "stiff.toml"\n[dynamics]\nM_e = { value = 0.006, unit = "kg" }\n')
    assert load_parameters(tmp_path / "heavy.toml") == table1.replace(k_e=80.0, M_e=0.006)
    (tmp_path / "t1.toml").write_text('base = "table1"\n')
    assert load_parameters(tmp_path / "t1.toml") == table1
    (tmp_path / "loop.toml").write_text('base = "loop.toml"\n')
    with pytest.raises(Exception, match="makes a cycle"):
        load_parameters(tmp_path / "loop.toml")


def test_a_parameter_file_reports_every_problem_at_once(tmp_path):
    from conedea_plant import ParameterError, load_parameters

    path = tmp_path / "speaker.toml"
    path.write_text("base = 'none'\n" + parameter_file(t0="-1", eta="-1", M_e=None, tt0="1"))
    with pytest.raises(ParameterError) as err:
        load_parameters(path)
    text = "; ".join(err.value.problems)
    assert "unknown parameter 'tt0'" in text and "missing parameter 'M_e'" in text
    path.write_text(parameter_file(t0="-1", eta="-1", tt0="1"))  # an overlay: all three at once too
    with pytest.raises(ParameterError) as err:
        load_parameters(path)
    assert len(err.value.problems) == 3


def test_the_good_parameter_file_is_table1(tmp_path, table1):
    """The catalogue's base file is valid: each row above breaks exactly what it names."""
    from conedea_plant import load_parameters

    path = tmp_path / "speaker.toml"
    path.write_text(parameter_file())
    assert load_parameters(path) == table1


# ------------------------------------------------------------------------------ scene files
DRIVER = '[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 600.0\nfrequency = 400.0\n'
WANT = '[results]\nwant = ["spl"]\n'
SCENES = [
    (DRIVER.replace("frequency = 400.0", "frequency = 1e308") + '[results]\nwant = ["thd"]\n',
     "[driver] frequency = 1e+308 Hz is outside 0.001 to 1e+08 Hz"),
    (DRIVER + '[results]\nwant = ["spl"]\n[spl]\npoints = 99999999999999999999\n',
     "[spl] points = 99999999999999999999 exceeds the budget of 100000"),
    ("this = [not toml", "is not valid TOML"),
    (WANT, "[driver] kind = None is not one of sine, sqrt, sweep, wav, predistorted"),
    ("driver = 3\n" + WANT, "'driver' must be a table"),
    (DRIVER.replace('"sine"', '"saw"') + WANT, "[driver] kind = 'saw' is not one of"),
    (DRIVER.replace("bias = 1500.0", "bias = -1.0") + WANT, "[driver] bias = -1.0 V violates bias >= 0"),
    (DRIVER.replace("frequency = 400.0", 'frequency = "loud"') + WANT, "[driver] frequency = 'loud' violates frequency > 0"),
    (DRIVER.replace("frequency", "frequncy") + WANT, "unknown key 'frequncy' in [driver] of kind 'sine' (did you mean frequency"),
    (DRIVER.replace('"sine"', '"sqrt"').replace("600.0", "2000.0") + WANT, "the square-rooted drive (Eq. 22) needs Va <= V0"),
    ('[driver]\nkind = "sweep"\nbias = 1500.0\namplitude = 600.0\nduration = 0.0\n' + WANT, "[driver] duration = 0.0 s violates duration > 0"),
    ('[driver]\nkind = "sweep"\nbias = 1500.0\namplitude = 600.0\nmapping = "sqr"\n' + WANT, "[driver] mapping = 'sqr' violates mapping in (sine, sqrt)"),
    ('[driver]\nkind = "wav"\nbias = 1500.0\namplitude = 600.0\n' + WANT, "[driver] file is missing (file: the path of a WAV file)"),
    (DRIVER, "[results] want = [...] names no result"),
    (DRIVER + '[results]\nwant = "spl"\n', "[results] want = 'spl' must be a list of result names"),
    (DRIVER + '[results]\nwant = ["spll"]\n', "unknown result 'spll' (did you mean spl"),
    (DRIVER + WANT + "[simulaton]\n", "unknown section [simulaton] (did you mean simulation"),
    (DRIVER + WANT + "[simulation]\nduration = 0.0\n", "[simulation] duration = 0.0 must be > 0"),
    (DRIVER + WANT + "[simulation]\nrtol = 0.5\n", "[simulation] rtol = 0.5 violates 1e-14 <= rtol <= 0.1"),
    (DRIVER + WANT + '[simulation]\nscheme = "newton"\n', "[simulation] scheme = 'newton' is not allowed; scheme is one of 'gauss-seidel', 'jacobi'"),
    (DRIVER + WANT + '[simulation]\ndisc_radiation = "yes"\n', "[simulation] disc_radiation = 'yes' is not allowed; disc_radiation is true or false"),
    (DRIVER + WANT + '[spl]\nfmin = "low"\n', "[spl] needs numbers 0 < fmin < fmax [Hz] (got fmin = 'low'"),
    (DRIVER + WANT + "[spl]\nfmax = inf\n", "fmax = inf)"),
    (DRIVER + WANT + "[spl]\npoints = 2.5\n", "[spl] points = 2.5 must be an integer >= 1"),
    (DRIVER + WANT + '[thd]\nmethod = "guess"\n', "[thd] method = 'guess' is not allowed; method is one of 'periodic', 'cosim'"),
    (DRIVER + WANT + '[options]\nradiater = "none"\n', "[options] unknown option 'radiater' (did you mean 'radiator'?)"),
    (DRIVER + WANT + '[options]\nintegrator = "rk4"\n', "integrator = 'rk4' is not allowed; integrator is one of"),
    (DRIVER + WANT + '[options]\nrtol = 1e-5\n[simulation]\nrtol = 1e-6\n', "the option rtol given twice"),
    (DRIVER + WANT + '[options]\nradiator = "none"\n', "radiator = 'none' is not available for the linear analysis"),
    (DRIVER + '[results]\nwant = ["pressure"]\n[options]\nradiator = "none"\n', "result 'pressure' needs a radiator"),
    (DRIVER + '[results]\nwant = ["disc_motion"]\n[options]\ndynamics = "linear"\n',
     "dynamics = 'linear' is not available for the co-simulation"),
    (DRIVER + '[results]\nwant = ["thd"]\n[options]\ndynamics = "linear"\nsteady_state = "cosim"\n',
     "dynamics = 'linear' is not available with steady_state = 'cosim' (there: 'nonlinear')"),
    (DRIVER.replace('"sine"', '"sweep"').replace("frequency = 400.0\n", "") + '[results]\nwant = ["thd"]\n',
     "result 'thd' needs a single-tone drive (sine, sqrt, predistorted"),
    (DRIVER + WANT + '[speaker]\nparams = "nowhere.toml"\n', "cannot read parameter file"),
    (DRIVER + WANT + "[speaker]\nset = { t0 = -1.0 }\n", "t0 = -1 m violates t0 > 0"),
    (DRIVER + WANT + "[speaker]\nset = 3\n", "[speaker] set = 3 must be a table"),
    (DRIVER + WANT + "[speaker]\nelements = 0\n", "n = 0 violates integer n >= 1"),
]


@pytest.mark.parametrize("text,fragment", SCENES, ids=[f for _, f in SCENES])
def test_scene_file(capsys, tmp_path, text, fragment):
    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", out), fragment)
    assert not out.exists()  # refused before anything ran


def test_a_scene_reports_every_problem_at_once():
    from conedea.scenes import SceneError, scene_from_mapping

    with pytest.raises(SceneError) as err:
        scene_from_mapping({"driver": {"kind": "sine", "bias": True, "amplitude": 600.0, "frequency": 400.0},
                            "results": {"want": ["spl"]}, "spl": {"points": 0}, "simulation": {"rtol": 1.0}})
    assert len(err.value.problems) == 3  # bias (a boolean is no number), points, rtol


# ------------------------------------------------------------------------------ FMU inputs and parameters
# (FMU, start values, inputs set before the first step, message fragment); "init" problems are
# logged at initialisation and every step is then discarded; step problems discard that step only
FMU_CASES = [
    ("ConeDEADynamics", {"t0": -1.0}, {}, "t0 = -1 m violates t0 > 0"),
    ("ConeDEADynamics", {"rtol": 2.0}, {}, "rtol = 2.0 violates 1e-14 <= rtol <= 0.1"),
    ("ConeDEADynamics", {"h_max": 0.0}, {}, "h_max = 0.0 s violates h_max > 0"),
    ("ConeDEADynamics", {"method": 7}, {}, "method = 7 is not one of 1 (trbdf2), 2 (esdirk3)"),
    ("ConeDEADynamics", {"V": float("nan")}, {}, "input V = nan at initialisation is not finite"),
    ("ConeDEADynamics", {"V": 9000.0}, {}, "no stable equilibrium beyond V = 4115.7"),
    ("ConeDEADynamics", {}, {"V": float("nan")}, "the input V = nan is not finite; step discarded"),
    ("ConeDEADynamics", {}, {"F_ext": float("inf")}, "the input F_ext = inf is not finite"),
    ("ConeDEARadiator", {"c0": -1.0}, {}, "c0 = -1 m/s violates c0 > 0"),
    ("ConeDEARadiator", {"h_r": 0.0}, {}, "h_r = 0 m violates h_r > 0"),
    ("ConeDEARadiator", {}, {"a_n[3]": float("nan")}, "the input a_n[3] = nan is not finite"),
    ("ConeDEADriverSine", {"V0": -1.0}, {}, "V0 = -1.0 V violates V0 >= 0"),
    ("ConeDEADriverSine", {"f": 0.0}, {}, "f = 0.0 Hz violates f > 0"),
    ("ConeDEADriverSine", {"Va": float("nan")}, {}, "Va = nan V violates Va >= 0"),
    ("ConeDEADriverSqrtSine", {"V0": 1500.0, "Va": 2000.0}, {}, "the square-rooted drive (Eq. 22) needs Va <= V0"),
    ("ConeDEADriverSweep", {"duration": 0.0}, {}, "duration = 0.0 s violates duration > 0"),
    ("ConeDEADriverSweep", {"mapping": 3}, {}, "mapping = 3 violates mapping in (1 = sine (Eq. 21), 2 = square-rooted sine (Eq. 22))"),
    ("ConeDEADriverSweep", {"mapping": 2, "Va": 2000.0}, {}, "needs Va <= V0"),
    ("ConeDEADriverWav", {"file": ""}, {}, "file = '' violates file: the path of a WAV file"),
    ("ConeDEADriverWav", {"file": "/nonexistent.wav"}, {}, "audio file '/nonexistent.wav' does not exist"),
]


@pytest.mark.parametrize("name,start,inputs,fragment", FMU_CASES, ids=[f"{c[0]}: {c[3]}" for c in FMU_CASES])
def test_fmu_input_or_parameter(slave_factory, fmus, name, start, inputs, fragment):
    s = slave_factory(fmus[name], start)
    s.set(inputs)
    with pytest.raises(FMICallException) as info:
        s.step(H48)
    assert info.value.status == 2  # fmi2Discard: the host decides, nothing crashed
    assert any(fragment in m for m in s.messages), s.messages[-3:]
    if inputs:  # a bad input spoils one step only: fixed, the same instance goes on
        s.set({k: 0.0 if k != "V" else 1500.0 for k in inputs})
        s.step(H48)


def test_fmu_problems_under_the_master_name_component_and_quantity(fmus, tmp_path):
    from conedea.cosim.master import ComponentSpec, Connection, CoSimulation, CoSimulationError, SystemSpec

    system = SystemSpec("bad", (
        ComponentSpec("driver", fmus["ConeDEADriverSine"], {"V0": 1500.0, "Va": 200.0, "f": -400.0}),
        ComponentSpec("dea", fmus["ConeDEADynamics"], {"t0": 5e-5}),
    ), (Connection(("driver", "V"), ("dea", "V")),))
    with pytest.raises(CoSimulationError) as err:
        CoSimulation(system).run(1e-3, H48, record=[("dea", "z_disc")])
    assert err.value.component == "driver" and err.value.status == 2
    assert any("f = -400.0 Hz violates f > 0" in line for line in err.value.log)


# ------------------------------------------------------------------------------ audio files (play)
def write_audio(path, kind):
    if kind == "empty":
        wavfile.write(path, 8000, np.zeros(0, dtype=np.int16))
    elif kind == "junk":
        path.write_bytes(b"RIFF\x10\x00\x00\x00WAVEjunkjunk")
    elif kind == "text":
        path.write_text("not audio at all")
    elif kind == "nan":
        wavfile.write(path, 8000, np.array([0.0, np.nan, 0.1], dtype=np.float32))
    elif kind == "inf":
        wavfile.write(path, 8000, np.array([0.0, 0.2, np.inf], dtype=np.float32))
    elif kind == "loud":
        wavfile.write(path, 8000, np.array([0.0, 1.5, 0.1], dtype=np.float32))
    elif kind == "folder":
        path.mkdir()


AUDIO = [
    ("missing", "does not exist"),
    ("folder", "is a folder, not a WAV file"),
    ("empty", "has no samples"),
    ("junk", "is not a readable WAV file"),
    ("text", "is not a readable WAV file"),
    ("nan", "sample 1 is not finite (nan)"),
    ("inf", "sample 2 is not finite (inf)"),
    ("loud", "samples reach 1.5, beyond full scale 1"),
]


@pytest.mark.parametrize("kind,fragment", AUDIO, ids=[k for k, _ in AUDIO])
def test_play_audio_file(capsys, tmp_path, kind, fragment):
    src = tmp_path / "in.wav"
    write_audio(src, kind)
    out = tmp_path / "out.wav"
    assert_one_line_error(*run(capsys, "play", src, out), fragment)
    assert not out.exists()


@pytest.mark.parametrize("argv,fragment", [
    (["--drive", "sqrt", "--amplitude", "2000"], "the square-rooted drive (Eq. 22) needs Va <= V0"),
    (["--bias", "-100"], "bias = -100.0 V violates bias >= 0"),
    (["--rtol", "5"], "rtol = 5.0 violates 1e-14 <= rtol <= 0.1"),
])
def test_play_drive_settings(capsys, tmp_path, fmu_env, argv, fragment):
    src = tmp_path / "in.wav"
    wavfile.write(src, 8000, (0.1 * np.sin(np.arange(80))).astype(np.float32))
    assert_one_line_error(*run(capsys, "play", src, tmp_path / "out.wav", *argv), fragment)


def test_play_refuses_an_unwritable_output_before_simulating(capsys, tmp_path, monkeypatch):
    import conedea.cosim.master

    monkeypatch.setattr(conedea.cosim.master.CoSimulation, "run", lambda *a, **k: pytest.fail("simulated in vain"))
    src = tmp_path / "in.wav"
    wavfile.write(src, 8000, np.zeros(80, dtype=np.int16))
    assert_one_line_error(*run(capsys, "play", src, tmp_path / "no" / "such" / "out.wav"), "does not exist")


@pytest.mark.parametrize("rate,dtype", [(11025, np.int16), (22050, np.uint8)])
def test_play_at_an_unusual_rate_keeps_rate_and_length(capsys, tmp_path, fmu_env, rate, dtype):
    """11.025 kHz 16-bit and 22.05 kHz 8-bit PCM work: the pressure comes at the input's rate,
    one sample per input sample (the communication step is the sample period)."""
    n = int(0.02 * rate)
    s = 0.5 * np.sin(2 * np.pi * 440.0 * np.arange(n) / rate)
    data = (s * 32767).astype(np.int16) if dtype == np.int16 else (128 + 100 * s).astype(np.uint8)
    src, out = tmp_path / "in.wav", tmp_path / "out.wav"
    wavfile.write(src, rate, data)
    code, stdout, err = run(capsys, "play", src, out, "--json")
    assert code == 0, err
    got_rate, p = wavfile.read(out)
    assert got_rate == rate and p.size == n and json.loads(stdout)["samples"] == n
    assert np.all(np.isfinite(p)) and np.max(np.abs(p)) > 0
    # nothing arrives before the sound has travelled h_r/c0 = 2.9 ms (less the cone's depth)
    assert np.all(p[: int(2.8e-3 * rate)] == 0)


# ------------------------------------------------------------------------------ nothing computed is lost
def test_a_sweep_with_a_failing_point_keeps_the_good_ones_and_resumes(capsys, tmp_path):
    """At Va = 2650 V (peak 4.15 kV, beyond the 4.12 kV limit) the steady state at 100 Hz loses
    tension and is refused; the one at 400 Hz holds. The sweep fails naming the point, the good
    point is on disk, and a second run takes it from there instead of computing it again."""
    out = tmp_path / "sweep"
    argv = ["thd-sweep", "--fmin", "100", "--fmax", "400", "--points", "2", "--amplitude", "2650",
            "--drives", "sine", "--workers", "1", "--out", out]
    assert_one_line_error(*run(capsys, *argv), "1 sweep point(s) failed, e.g. sine at 100 Hz")
    points = [json.loads(line) for line in (out / "points.jsonl").read_text().splitlines()]
    good = [p for p in points if "error" not in p]
    bad = [p for p in points if "error" in p]
    assert [p["frequency_hz"] for p in good] == [400.0] and np.isfinite(good[0]["thd"])
    assert "loss of tension" in bad[0]["error"]
    code, stdout, _ = run(capsys, "thd-sweep", "--fmin", "400", "--fmax", "400", "--points", "1", "--amplitude",
                          "2650", "--drives", "sine", "--workers", "1", "--out", out, "--json")
    assert code == 0 and json.loads(stdout)["curves"]["sine"]["thd"] == [good[0]["thd"]]
    assert len((out / "points.jsonl").read_text().splitlines()) == len(points)  # resumed, not recomputed


def test_a_scene_failing_half_way_keeps_its_rows_and_earlier_results(capsys, tmp_path, fmu_env):
    """A 14 kV sine passes the 4.12 kV limit about 1.5 ms in, where the membrane loses tension: the
    error names the time, the voltage and the element, the CSV keeps every row until then, and
    scene.json keeps the static result and the error."""
    scene = tmp_path / "fold.toml"
    scene.write_text('[driver]\nkind = "sine"\nbias = 1500.0\namplitude = 14000.0\nfrequency = 20.0\n'
                     '[results]\nwant = ["static", "disc_motion"]\n'
                     '[simulation]\nduration = 0.05\nsample_rate = 10000.0\n')
    out = tmp_path / "out"
    code, stdout, err = run(capsys, "simulate", scene, "--out", out)
    assert_one_line_error(code, stdout, err, "loss of tension: the circumferential stress of element 5")
    from fmpy.util import read_csv

    rows = read_csv(str(out / "timeseries.csv"))
    assert rows.size > 10 and np.all(np.isfinite(rows["dea.z_disc"]))
    failed_at = float(err.split("at t = ")[1].split()[0])  # the start of the refused step
    assert rows["time"][-1] == pytest.approx(failed_at, abs=1e-9)
    assert np.max(rows["driver.V"]) > 4000.0  # it ran up to the limit
    summary = json.loads((out / "scene.json").read_text())
    assert "loss of tension" in summary["error"] and summary["results"]["static"]["z_disc_m"] > 0
    assert (out / "static_profiles.png").exists()


def test_paper_with_a_failing_figure_keeps_the_others(capsys, tmp_path, monkeypatch):
    from conedea.report import paper

    def broken(ctx):
        raise RuntimeError("deliberately broken")

    broken.__name__ = "fig3"
    monkeypatch.setattr(paper, "FIGURES", [paper.fig2, broken])
    code, stdout, _ = run(capsys, "paper", "--quick", "--out", tmp_path, "--json")
    summary = json.loads(stdout)
    assert code == 1  # the command fails (exit 1, after writing the report of the others)
    fig2, fig3 = summary["figures"]
    assert fig2["error"] is None and all((tmp_path / f).stat().st_size > 0 for f in fig2["files"])
    assert "deliberately broken" in fig3["error"]
    assert "This figure failed" in (tmp_path / "report.md").read_text()


# ------------------------------------------------------------------------------ issue 13: nothing lost
def test_play_refuses_to_write_over_its_input(capsys, tmp_path, monkeypatch):
    import conedea.cosim.master

    monkeypatch.setattr(conedea.cosim.master.CoSimulation, "run", lambda *a, **k: pytest.fail("simulated in vain"))
    src = tmp_path / "x.wav"
    wavfile.write(src, 8000, np.zeros(80, dtype=np.int16))
    before = src.read_bytes()
    assert_one_line_error(*run(capsys, "play", src, src), "is the input")
    assert_one_line_error(*run(capsys, "play", src, tmp_path / "." / "x.wav"), "is the input")
    assert src.read_bytes() == before


def test_a_cut_short_or_stereo_input_wav_is_said_on_one_line_each(tmp_path):
    from conedea.report.audio import input_wav_warnings

    src = tmp_path / "in.wav"
    wavfile.write(src, 8000, np.zeros((800, 2), dtype=np.int16))
    assert input_wav_warnings(src) == [f"{src} has 2 channels: they are mixed to mono (their mean)"]
    data = src.read_bytes()
    src.write_bytes(data[: len(data) - 1000])  # the data chunk's header still says 3200 bytes
    problems = input_wav_warnings(src)
    assert len(problems) == 2 and "declares 3200 bytes but the file holds 2200: it is cut short" in problems[1]
    wavfile.write(src, 8000, np.zeros(800, dtype=np.int16))
    assert input_wav_warnings(src) == []


def test_a_sweep_resumes_over_a_cut_short_line_and_recomputes_a_record_without_spl(tmp_path):
    from conedea.analysis.distortion import resume_points

    good = {"drive": "sine", "frequency_hz": 100.0, "thd": 0.1, "spl_db": 60.0}
    points = tmp_path / "points.jsonl"
    points.write_text(json.dumps(good) + "\n" + json.dumps({"drive": "sine", "frequency_hz": 200.0, "thd": 0.2})
                      + "\n" + '{"drive": "sine", "freq')  # the run was killed while writing
    done = resume_points(points)
    assert list(done) == [("sine", 100.0)]  # the record without spl_db is computed again
    assert points.read_text().endswith("}\n")  # the cut line is gone: the next record starts a line
    with open(points, "a") as f:
        f.write(json.dumps(dict(good, frequency_hz=300.0)) + "\n")
    assert list(resume_points(points)) == [("sine", 100.0), ("sine", 300.0)]


def test_a_second_sweep_into_the_same_folder_is_refused_while_the_first_runs(capsys, tmp_path):
    from conedea.io import locked

    with locked(tmp_path, ".sweep.lock"):
        assert_one_line_error(*run(capsys, "thd-sweep", "--points", "2", "--out", tmp_path),
                              "another thd-sweep is writing into")


def test_a_scene_beyond_the_step_budget_is_refused_before_anything_runs(capsys, tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(DRIVER + '[results]\nwant = ["pressure"]\n[simulation]\nduration = 1e9\n')
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", tmp_path / "out"),
                          "duration x sample_rate = 4.8e+13 communication steps exceeds the budget of 1e+08")
    assert not (tmp_path / "out").exists()


def test_a_statement_that_does_not_hold_is_in_the_console_summary():
    """A comparison of NumPy numbers gives a NumPy False, which is not ``False``: such statements
    were missing from the summary (seen with --params, where statements fail)."""
    from conedea.cli.paper import _text
    from conedea.report.paper import Statement

    s = Statement("a claim", "ours", np.float64(1.0) > 2.0)
    assert s.holds is False
    res = {"figures": [{"key": "fig5", "seconds": 1.0, "error": None,
                        "statements": [s.__dict__, {"claim": "another", "ours": "x", "holds": np.False_}]}],
           "out": "results", "seconds": 1.0}
    text = _text(res)
    assert "does not hold: a claim" in text and "does not hold: another" in text and "0/2 statements hold" in text


def _interrupt_when_running(capsys, *argv):
    """``conedea argv`` in this process, with SIGINT sent once its co-simulation has streamed its
    first block (only while SIGINT is deferred, so that it cannot reach pytest)."""
    import os
    import signal
    import threading
    import time

    from conedea import interrupt

    def shoot():
        end = time.monotonic() + 120
        while time.monotonic() < end:
            if interrupt._active is not None and interrupt._active.blocks > 0:
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.01)

    shooter = threading.Thread(target=shoot, daemon=True)
    shooter.start()
    try:
        return run(capsys, *argv)
    finally:
        shooter.join()


@pytest.mark.slow
def test_sigint_ends_play_and_simulate_with_130_keeping_what_was_computed(capsys, tmp_path, fmu_env):
    """Ctrl-C during the co-simulation is no FMU failure: exit 130, 'conedea: interrupted', the WAV
    of the samples computed so far, the CSV and scene.json marked interrupted; no temporary file."""
    rate = 8000
    src = tmp_path / "in.wav"
    wavfile.write(src, rate, (0.3 * np.sin(2 * np.pi * 440 * np.arange(60 * rate) / rate) * 32767).astype(np.int16))
    out = tmp_path / "out.wav"
    code, _, err = _interrupt_when_running(capsys, "play", src, out)
    assert code == 130 and err.strip().splitlines()[-1] == "conedea: interrupted", err
    assert "fatal" not in err and "KeyboardInterrupt" not in err
    got_rate, p = wavfile.read(out)
    assert got_rate == rate and 0 < p.size < 60 * rate and np.max(np.abs(p)) == 1.0
    assert sorted(q.name for q in tmp_path.iterdir()) == ["in.wav", "out.wav"]

    scene = tmp_path / "scene.toml"
    scene.write_text(DRIVER + '[results]\nwant = ["disc_motion", "pressure"]\n[simulation]\nduration = 60.0\n'
                     "sample_rate = 8000.0\n")
    folder = tmp_path / "scene"
    code, _, err = _interrupt_when_running(capsys, "simulate", scene, "--out", folder)
    assert code == 130 and err.strip().splitlines()[-1] == "conedea: interrupted", err
    summary = json.loads((folder / "scene.json").read_text())
    assert summary["interrupted"] is True and "error" not in summary
    assert set(summary["files"]) == {"timeseries.csv", "timeseries.png", "pressure.wav"}
    rows = np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == summary["results"]["timeseries"]["rows"] > 1
    assert wavfile.read(folder / "pressure.wav")[1].size == rows.shape[0]
    assert sorted(q.name for q in folder.iterdir()) == sorted(summary["files"] + ["scene.json", ".scene.lock"])


# -------------------------------------------------- outputs that cannot be written (also as root)
#: commands whose output goes into a folder (``{D}``: one that cannot be written), each refused
#: before any work with one line naming the path; {S}: a scene file, {W}: a WAV file
UNWRITABLE = [
    ["simulate", "{S}", "--out", "{D}/out"],
    ["simulate", "{S}", "--out", "{D}"],
    ["play", "{W}", "{D}/out.wav"],
    ["static", "--plot", "{D}/static.png"],
    ["spl", "--points", "3", "--plot", "{D}/spl.png"],
    ["thd-sweep", "--points", "2", "--out", "{D}/sweep"],
    ["paper", "--out", "{D}/paper"],
    ["build-fmus", "--out", "{D}/fmu"],
]


def _read_only(folder) -> tuple[list[str], str]:
    """A prefix that runs a command in a mount namespace where ``folder`` is a read-only bind mount
    (root: ``unshare -m``; another user: ``unshare -rm``, a user namespace), or why there is none."""
    import os
    import shutil
    import subprocess

    if not shutil.which("unshare"):
        return [], "unshare (util-linux) is not installed"
    script = f'mount --bind "{folder}" "{folder}" && mount -o remount,ro,bind "{folder}" && exec "$@"'
    prefix = ["unshare", "-m" if os.geteuid() == 0 else "-rm", "sh", "-c", script, "sh"]
    probe = subprocess.run(prefix + ["touch", f"{folder}/probe"], capture_output=True, text=True)
    if "Read-only file system" not in probe.stderr:
        return [], f"no read-only bind mount here (mount namespaces not permitted: {probe.stderr.strip()[:120]})"
    return prefix, ""


@pytest.fixture
def shared_tmp():
    """A folder every user may read (pytest's tmp_path is private to its owner)."""
    import os
    import shutil
    import tempfile

    folder = tempfile.mkdtemp(prefix="conedea-ro-")
    os.chmod(folder, 0o755)
    yield __import__("pathlib").Path(folder)
    for sub in __import__("pathlib").Path(folder).rglob("*"):
        if sub.is_dir():
            sub.chmod(0o755)
    shutil.rmtree(folder, ignore_errors=True)


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if not p.is_relative_to(folder / "cache"))


@pytest.mark.parametrize("how", ["no permission", "read-only file system"])
def test_an_output_that_cannot_be_written_is_one_line_naming_it_also_as_root(shared_tmp, how):
    """``--out`` or ``--plot`` in a folder without write permission, or on a read-only file system:
    exit 2, one line naming the path and the true reason, before any work; nothing written
    anywhere (issue 13). As root (CI), the command runs as ``nobody``, or in a mount namespace
    where the folder is mounted read-only."""
    import os
    import subprocess
    import sys

    target = shared_tmp / "target"
    target.mkdir()
    scene, wav = shared_tmp / "scene.toml", shared_tmp / "in.wav"
    scene.write_text(DRIVER + '[results]\nwant = ["pressure"]\n[simulation]\nduration = 0.01\nsample_rate = 8000.0\n')
    wavfile.write(wav, 8000, np.zeros(80, dtype=np.int16))
    if how == "no permission":
        prefix, why_not = unprivileged()
        target.chmod(0o555)
        reason = "Permission denied"
    else:
        prefix, why_not = _read_only(target)
        reason = "Read-only file system"
    if why_not:
        pytest.skip(why_not)
    cache = shared_tmp / "cache"  # numba's, which any user may write (it is no output of the commands)
    cache.mkdir(mode=0o777)
    cache.chmod(0o777)
    before = _tree(shared_tmp)
    env = {**os.environ, "HOME": str(cache), "XDG_CACHE_HOME": str(cache), "NUMBA_CACHE_DIR": str(cache)}
    argvs = [[a.format(D=target, S=scene, W=wav) for a in argv] for argv in UNWRITABLE]
    run_ = subprocess.run(prefix + [sys.executable, "-c", _EACH, json.dumps(argvs)], capture_output=True, text=True,
                          cwd=shared_tmp, env=env, timeout=600)
    assert run_.returncode == 0, run_.stderr
    for argv, (code, out, err) in zip(argvs, json.loads(run_.stdout.strip().splitlines()[-1])):
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1 and out == "", (argv, err)
        assert lines[0].startswith("conedea: error: ") and str(target) in lines[0] and reason in lines[0], argv
    assert _tree(shared_tmp) == before  # not even an empty folder or a temporary file


#: runs ``conedea`` on each command line of argv[1] (JSON) in one process (the imports once);
#: prints [status, stdout, stderr] of each as JSON, a traceback as the stderr of its command
_EACH = """
import contextlib, io, json, sys, traceback
from conedea.cli import main
done = []
for argv in json.loads(sys.argv[1]):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
        except BaseException:
            code = 1
            traceback.print_exc(file=err)
    done.append([code, out.getvalue(), err.getvalue()])
print(json.dumps(done))
"""


# ------------------------------------------- issue 13, the second pass: full disk, locks, SIGINT
@pytest.fixture
def full_disk(tmp_path):
    """A 300 kB tmpfs with about 60 kB free (root only: the mount is the test's own, undone after)."""
    import os
    import subprocess

    mnt = tmp_path / "disk"
    mnt.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mnt)],
                                           capture_output=True).returncode != 0:
        pytest.skip("a small tmpfs needs root and permission to mount (a full disk cannot be made otherwise)")
    try:
        (mnt / "filler").write_bytes(b"\0" * 240_000)
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_full_disk_reports_its_first_failure_and_keeps_what_fits(capsys, full_disk, fmu_env):
    """simulate onto a full disk: one line naming the file that did not fit (the CSV, not the
    scene.json written after it), no temporary file left, scene.json lists only files really written;
    play over a good WAV on a full disk keeps the good WAV."""
    scene = full_disk.parent / "scene.toml"
    scene.write_text(DRIVER + '[results]\nwant = ["disc_motion", "pressure"]\n[simulation]\nduration = 0.5\n'
                     "sample_rate = 8000.0\n")
    folder = full_disk / "scene"
    code, out, err = run(capsys, "simulate", scene, "--out", folder)
    assert_one_line_error(code, out, err, f"cannot write the time series {folder}/timeseries.csv: No space left on device")
    names = {p.name for p in folder.iterdir()}
    assert not any(".tmp" in n for n in names), names
    summary = json.loads((folder / "scene.json").read_text()) if "scene.json" in names else None
    if summary is not None:  # it fitted: it lists no file that is not there
        assert set(summary["files"]) <= names and "timeseries.csv" not in summary["files"]
        assert "No space left on device" in summary["error"]

    src = full_disk.parent / "in.wav"
    wavfile.write(src, 8000, (0.3 * np.sin(np.arange(16000) / 3.0) * 32767).astype(np.int16))
    (full_disk / "filler").unlink()
    good = full_disk / "good.wav"
    assert run(capsys, "play", src, good)[0] == 0
    before = good.read_bytes()
    (full_disk / "filler").write_bytes(b"\0" * 150_000)
    code, out, err = run(capsys, "play", src, good)
    assert_one_line_error(code, out, err, f"{good}: No space left on device")
    assert good.read_bytes() == before and not any(".tmp" in p.name for p in full_disk.iterdir())


def test_a_second_simulate_or_paper_into_the_same_folder_is_refused_while_the_first_runs(capsys, tmp_path):
    from conedea.io import locked

    scene = tmp_path / "scene.toml"
    scene.write_text(DRIVER + WANT)
    folder = tmp_path / "out"
    with locked(folder, ".scene.lock"):  # as a first simulate holds it
        assert_one_line_error(*run(capsys, "simulate", scene, "--out", folder), f"another simulate is writing into {folder}")
    with locked(folder, ".paper.lock"):
        assert_one_line_error(*run(capsys, "paper", "--quick", "--out", folder), f"another paper is writing into {folder}")
    assert sorted(p.name for p in folder.iterdir()) == [".paper.lock", ".scene.lock"]


def test_sigint_during_paper_keeps_the_figures_done_with_a_report_marked_interrupted(capsys, tmp_path, monkeypatch):
    from conedea.report import paper

    def interrupted(ctx):
        raise KeyboardInterrupt

    interrupted.__name__ = "fig3"
    monkeypatch.setattr(paper, "FIGURES", [paper.fig2, interrupted, paper.fig4])
    code, out, err = run(capsys, "paper", "--quick", "--out", tmp_path)
    assert code == 130 and err.strip().splitlines()[-1] == "conedea: interrupted"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True and [f["key"] for f in summary["figures"]] == ["fig2"]
    assert all((tmp_path / f).stat().st_size > 0 for f in summary["figures"][0]["files"])
    assert "Interrupted" in (tmp_path / "report.md").read_text()


def test_play_of_silence_says_so_instead_of_an_spl_of_minus_500_db_and_noise_at_full_scale(capsys, tmp_path, fmu_env):
    """A silent input: the pressure is numerical noise (1e-14 Pa); scaled to its peak, the file would
    play the noise at full scale: a warning says so. A zero pressure has no SPL: null, not -506 dB."""
    src = tmp_path / "silence.wav"
    wavfile.write(src, 8000, np.zeros(800, dtype=np.int16))
    code, out, err = run(capsys, "play", src, tmp_path / "out.wav", "--json")
    assert code == 0 and "below the threshold of hearing" in err and "plays it at full scale" in err
    assert len(err.strip().splitlines()) == 1
    wavfile.write(src, 8000, np.zeros(1, dtype=np.int16))
    code, out, err = run(capsys, "play", src, tmp_path / "one.wav", "--json")
    assert code == 0 and json.loads(out)["spl_db"] is None and json.loads(out)["peak_pa"] == 0.0
    code, out, err = run(capsys, "play", src, tmp_path / "one.wav")
    assert code == 0 and "silent (the pressure is zero throughout)" in out and "-506" not in out


def test_a_figure_in_a_format_matplotlib_does_not_write_is_refused_before_the_work(capsys, tmp_path):
    code, out, err = run(capsys, "static", "--plot", tmp_path / "x.xyz")
    assert_one_line_error(code, out, err, f"cannot write the figure {tmp_path}/x.xyz: the format 'xyz' is not one of")
    assert list(tmp_path.iterdir()) == []


def test_simulate_refuses_an_out_where_it_would_write_over_its_scene_or_its_wav(capsys, tmp_path):
    """scene.json over the scene file, pressure.wav over the driver's WAV: refused, both intact."""
    folder = tmp_path / "out"
    folder.mkdir()
    wav = folder / "pressure.wav"
    wavfile.write(wav, 8000, np.zeros(80, dtype=np.int16))
    scene = folder / "scene.toml"
    scene.write_text('[driver]\nkind = "wav"\nbias = 1500.0\namplitude = 600.0\nfile = "pressure.wav"\n'
                     '[results]\nwant = ["pressure"]\n')
    before = wav.read_bytes()
    assert_one_line_error(*run(capsys, "simulate", scene, "--out", folder), "pressure.wav is the input")
    named_json = folder / "scene.json"
    named_json.write_text(DRIVER + WANT)
    assert_one_line_error(*run(capsys, "simulate", named_json, "--out", tmp_path / "." / "out"), "scene.json is the input")
    assert wav.read_bytes() == before and named_json.read_text() == DRIVER + WANT
    assert sorted(p.name for p in folder.iterdir()) == ["pressure.wav", "scene.json", "scene.toml"]


def test_play_at_a_rate_no_output_wav_can_hold_is_refused_before_simulating(capsys, tmp_path, monkeypatch, fmu_env):
    """2 GHz: the float WAV's byte rate (4 x rate) overflows its 32-bit header field (a traceback
    after the whole run before)."""
    import conedea.cosim.master

    monkeypatch.setattr(conedea.cosim.master.CoSimulation, "run", lambda *a, **k: pytest.fail("simulated in vain"))
    src = tmp_path / "in.wav"
    wavfile.write(src, 2_000_000_000, np.zeros(50, dtype=np.int16))
    code, out, err = run(capsys, "play", src, tmp_path / "out.wav")
    assert_one_line_error(code, out, err, "a WAV of 32-bit samples holds sample rates of 1 to 1073741823 Hz, not 2e+09 Hz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.wav"]


def test_design_and_fit_check_their_parameter_file_before_the_optimisation(capsys, tmp_path, monkeypatch):
    """--out over the --params file (or the measurement) or into a missing folder: refused before
    the work, the input intact."""
    import conedea.design.optimise

    monkeypatch.setattr(conedea.design.optimise, "design", lambda *a, **k: pytest.fail("optimised in vain"))
    params = tmp_path / "p.toml"
    params.write_text("k_e = 80\n")
    base = ["design", "--objective", "flat-spl", "--vary", "k_e"]
    assert_one_line_error(*run(capsys, *base, "--params", params, "--out", params), "p.toml is the input")
    assert_one_line_error(*run(capsys, *base, "--out", tmp_path / "no" / "d.toml"), "the folder")
    measured = tmp_path / "m.csv"
    measured.write_text("f,spl\n100,60\n")
    assert_one_line_error(*run(capsys, "fit", measured, "--vary", "k_e", "--out", measured), "m.csv is the input")
    assert params.read_text() == "k_e = 80\n" and measured.read_text() == "f,spl\n100,60\n"


def test_sigint_during_thd_sweep_keeps_every_point_done_and_a_resume_computes_only_the_rest(capsys, tmp_path,
                                                                                            monkeypatch):
    from conedea.analysis import distortion

    real, calls = distortion._point_task, []

    def point(task):
        calls.append(task[3])
        if len(calls) == 3:
            raise KeyboardInterrupt  # Ctrl-C while the third point runs
        return real(task)

    monkeypatch.setattr(distortion, "_point_task", point)
    argv = ["thd-sweep", "--points", "4", "--drives", "sine", "--workers", "1", "--out", tmp_path]
    code, out, err = run(capsys, *argv)
    assert code == 130 and err.strip().splitlines()[-1] == "conedea: interrupted"
    kept = [json.loads(line) for line in (tmp_path / "points.jsonl").read_text().splitlines()]
    assert [p["frequency_hz"] for p in kept] == calls[:2] and all(np.isfinite(p["thd"]) for p in kept)
    calls.clear()
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0 and len(calls) == 2 and len(json.loads(out)["curves"]["sine"]["thd"]) == 4


def test_a_study_resumes_over_a_line_that_is_not_utf8(capsys, tmp_path):
    """A resumable samples.jsonl with a line of bytes that are not UTF-8 (a traceback before): that
    line is dropped like a cut-short one, the others kept, the file repaired."""
    argv = ["study", "--quantity", "z_disc", "--vary", "k_e=5%", "--samples", "2", "--workers", "1", "--out", tmp_path,
            "--json"]
    code, out, _ = run(capsys, *argv)
    assert code == 0
    first = json.loads(out)
    samples = tmp_path / "samples.jsonl"
    good = samples.read_bytes()
    samples.write_bytes(good + b"\xff\xfe not a record\n")
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    assert json.loads(out)["samples"] == first["samples"] and samples.read_bytes() == good


def test_a_sweep_onto_a_full_disk_names_its_points_file_and_resumes_once_there_is_room(capsys, full_disk):
    (full_disk / "filler").unlink()
    (full_disk / "filler").write_bytes(b"\0" * 299_008)  # two 4 kB pages left: sweep.json and ~6 points
    folder = full_disk / "sweep"
    argv = ["thd-sweep", "--points", "5", "--workers", "1", "--out", folder]
    code, out, err = run(capsys, *argv)
    assert_one_line_error(code, out, err, f"cannot write the sweep's points {folder}/points.jsonl: No space left on device")
    (full_disk / "filler").unlink()
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0 and len(json.loads(out)["curves"]["sqrt"]["thd"]) == 5
    assert len((folder / "points.jsonl").read_text().splitlines()) >= 10


def test_play_filling_the_disk_while_it_runs_is_one_line_naming_its_output(capsys, full_disk, fmu_env):
    """The samples stream to a temporary file beside OUT.wav; when the disk fills during the run,
    the line names OUT.wav and the full disk (not 'component speaker could not be run' with the
    FMU's log), and no temporary file is left."""
    (full_disk / "filler").unlink()
    (full_disk / "filler").write_bytes(b"\0" * 299_008)  # 8 kB left; the first block of samples is 16 kB
    src = full_disk.parent / "in.wav"
    wavfile.write(src, 8000, (0.3 * np.sin(np.arange(4800) / 3.0) * 32767).astype(np.int16))
    code, out, err = run(capsys, "play", src, full_disk / "out.wav")
    assert_one_line_error(code, out, err, f"cannot write {full_disk}/out.wav: No space left on device")
    assert "component" not in err and sorted(p.name for p in full_disk.iterdir()) == ["filler"]
