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
