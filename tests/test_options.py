"""The fidelity options object: one frozen table of allowed values, "did you mean" on typos, and the
table's value lists equal to the registries of the code that implements each value."""

import pickle

import pytest

from conedea_plant.options import DEFAULT, OPTIONS, OptionError, Options, option


def test_defaults_come_from_the_table_and_given_values_override_them():
    opts = Options(radiator="far-field", rtol=1e-6)
    assert opts.radiator == "far-field" and opts["rtol"] == 1e-6
    assert opts.integrator == OPTIONS["integrator"].default
    assert opts.given() == {"radiator": "far-field", "rtol": 1e-6}
    assert set(dict(opts)) == set(OPTIONS)
    assert DEFAULT.to_dict() == {name: spec.default for name, spec in OPTIONS.items()}


def test_options_are_frozen_hashable_and_picklable():
    opts = Options(dynamics="linear")
    with pytest.raises(OptionError, match="frozen"):
        opts.dynamics = "nonlinear"
    assert opts == Options({"dynamics": "linear"}) and hash(opts) == hash(Options(dynamics="linear"))
    assert pickle.loads(pickle.dumps(opts)) == opts
    assert opts.replace(dynamics=None) == DEFAULT


def test_with_defaults_never_overrides_a_given_value():
    opts = Options(rtol=1e-3)
    filled = opts.with_defaults(rtol=1e-7, h_max=1e-4)
    assert filled.rtol == 1e-3 and filled.h_max == 1e-4


@pytest.mark.parametrize("kwargs, message", [
    ({"radiater": "none"}, "unknown option 'radiater' (did you mean 'radiator'?); the options are elements, radiator"),
    ({"radiator": "retard"}, "radiator = 'retard' is not allowed (did you mean 'retarded'?); "
                             "radiator is one of 'retarded', 'far-field', 'none'"),
    ({"integrator": "esdirk"}, "(did you mean 'esdirk3'?)"),
    ({"disc_radiation": "yes"}, "disc_radiation = 'yes' is not allowed; disc_radiation is true or false"),
    ({"rtol": 5.0}, "rtol = 5.0 violates 1e-14 <= rtol <= 0.1"),
    ({"elements": 0}, "elements = 0 violates 1 <= elements <= 100000"),
    ({"elements": 2.5}, "elements is an integer 1 <= elements <= 100000"),
    ({"elements": True}, "elements = True is not allowed"),
    ({"step": float("nan")}, "step is a number 1e-09 <= step <= 1 [s]"),
])
def test_a_bad_name_or_value_is_one_line_naming_the_option_and_its_allowed_values(kwargs, message):
    with pytest.raises(OptionError) as info:
        Options(**kwargs)
    text = str(info.value)
    assert message in text and "\n" not in text


def test_parse_reads_command_line_strings_through_the_same_checks():
    opts = Options.parse(["radiator=none", "disc_radiation=true", "elements=8", "rtol=1e-5"])
    assert opts.given() == {"radiator": "none", "disc_radiation": True, "elements": 8, "rtol": 1e-5}
    with pytest.raises(OptionError, match="must be NAME=VALUE"):
        Options.parse(["radiator"])
    with pytest.raises(OptionError, match="'x' is not a number"):
        Options.parse(["harmonics=x"])


def test_require_names_what_a_path_supports():
    with pytest.raises(OptionError, match=r"radiator = 'far-field' is not available for the co-simulation "
                                          r"\(there: 'retarded', 'none'\)"):
        Options(radiator="far-field").require("radiator", ("retarded", "none"), "the co-simulation")


def test_elements_apply_to_a_parameter_set(table1):
    assert Options(elements=7).apply(table1).n == 7
    assert Options().apply(table1) is table1


def test_the_value_lists_are_the_registries_of_the_implementing_code():
    """Each choice names exactly what the code behind it implements (the table is checked, not trusted)."""
    from conedea_plant.integrator import METHOD_CODES, RTOL_RANGE
    from conedea_plant.radiator import LEVELS

    from conedea.analysis.linear import SOLVERS

    assert set(option("integrator").values) == set(METHOD_CODES)
    assert set(option("radiator").values) == set(LEVELS) | {"none"}
    assert set(option("solver").values) == {"auto", *SOLVERS}
    assert (option("rtol").low, option("rtol").high) == RTOL_RANGE


def test_the_module_examples_hold():
    import doctest

    import conedea_plant.options as module

    assert doctest.testmod(module).failed == 0


# ------------------------------------------------------------------ the options reach the paths
def test_linear_dynamics_of_a_square_rooted_drive_are_free_of_distortion(table1):
    """V^2 of the square-rooted drive is a pure tone (Eq. 22), so the linearised mechanics under the
    exact load (V^2/2) dC/dq radiate its fundamental only: THD 0 to rounding. The sine drive's
    V^2 = V0^2 + Va^2/2 + 2 V0 Va sin(wt) - (Va^2/2) cos(2wt) has a second harmonic, so its linear
    THD is not 0."""
    from conedea.analysis.distortion import thd_point

    linear = Options(dynamics="linear")
    sqrt = thd_point(table1, 1500.0, 600.0, 400.0, "sqrt", linear)
    sine = thd_point(table1, 1500.0, 600.0, 400.0, "sine", linear)
    assert sqrt.method == "linear" and sqrt.thd < 1e-12
    assert sine.thd > 0.01


def test_the_command_line_reads_the_options_it_offers(capsys):
    from conedea.analysis.linear import LinearPlant
    from conedea.cli import main
    from conedea_plant import ConeDEA, default_parameters
    import json
    import numpy as np

    assert main(["spl", "--freqs", "100,1000", "--radiator", "far-field", "--json"]) == 0
    far = json.loads(capsys.readouterr().out)
    plant = LinearPlant.at_bias(ConeDEA(default_parameters()), 1500.0)
    want = plant.spl_curve(np.array([100.0, 1000.0]), 200.0, level="far-field").spl_db
    assert far["radiator"] == "far-field" and np.allclose(far["spl_db"], want, rtol=0, atol=1e-12)
    assert main(["thd", "--dynamics", "linear", "--drive", "sqrt", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["thd"] < 1e-12
    # an option a command does not read is not offered
    assert main(["static", "--integrator", "trbdf2"]) == 2
    assert "unrecognized arguments: --integrator" in capsys.readouterr().err
    assert main(["spl", "--radiator", "none"]) == 2
    assert "radiator = 'none' is not available for the linear analysis's pressure" in capsys.readouterr().err


def test_commands_with_nothing_to_draw_do_not_offer_plot(capsys):
    from conedea.cli import main

    for argv in (["build-fmus", "--plot", "x.png"], ["paper", "--plot", "x.png"]):
        assert main(argv) == 2
        assert "unrecognized arguments: --plot" in capsys.readouterr().err


def test_a_scene_chooses_the_integrator_and_the_fmus_get_it(tmp_path):
    from conedea.cosim.speaker import speaker_system
    from conedea.scenes import _cosim_options, scene_from_mapping
    from conedea_plant.integrator import METHOD_CODES

    scene = scene_from_mapping({"driver": {"kind": "sine", "bias": 1500.0, "amplitude": 600.0, "frequency": 400.0},
                                "results": {"want": ["disc_motion"]},
                                "options": {"integrator": "trbdf2", "h_max": 1e-4}})
    options = _cosim_options(scene)
    assert options.radiator == "none" and options.rtol == 1e-6  # no pressure wanted; the scene's rtol
    system = speaker_system(scene.params, "sine", {"V0": 1500.0, "Va": 600.0, "f": 400.0}, options, fmu_dir=tmp_path)
    dea = next(c for c in system.components if c.name == "dea")
    assert [c.name for c in system.components] == ["driver", "dea"]
    assert dea.start_values["method"] == METHOD_CODES["trbdf2"] and dea.start_values["h_max"] == 1e-4


def test_a_scene_with_air_loading_gets_the_modes_in_air():
    """The [options] table reaches the linear analysis: the pumping mode in air equals what the air
    loading module computes directly, and lies below the one in vacuo (added mass)."""
    from conedea.scenes import _modes, _Run, scene_from_mapping
    from conedea_plant import ConeDEA
    from conedea_plant.air_loading import air_load, modes_in_air
    from conedea_plant.linear import linearize, modes

    base = {"driver": {"kind": "sine", "bias": 1500.0, "amplitude": 200.0, "frequency": 400.0},
            "results": {"want": ["modes"]}}
    scene = scene_from_mapping({**base, "options": {"air_loading": True}})
    got = _modes(_Run(scene, None, {}, None, None, {}))["frequencies_hz"]
    model = ConeDEA(scene.params)
    lin = linearize(model, 1500.0)
    assert got == modes_in_air(lin, air_load(model, lin.equilibrium.q)).frequencies_hz.tolist()
    assert got[1] < modes(lin).frequencies_hz[1]
