"""Parameter sets: the default is Table 1 as corrected, and every bad entry gets its own message."""

import math

import pytest

from conedea_plant import ParameterError, Parameters, default_parameters, load_parameters
from conedea_plant.parameters import NAMES, SPECS, apply_overrides, parameters_from_mapping


def test_default_is_table1_with_corrections():
    p = default_parameters()
    # Table 1, in SI
    assert (p.r_i, p.r_o, p.t0, p.lambda_p, p.n) == (16.5e-3, 36e-3, 50e-6, 1.2, 5)
    assert (p.C10, p.C20, p.C30, p.eta) == (240e3, -30e3, 20e3, 600.0)
    assert p.epsilon == pytest.approx(2.8 * 8.85e-12, rel=1e-12)
    assert (p.M_e, p.k_e, p.l_e, p.B_zn) == (5e-3, 50.0, 40e-3, 0.65)
    # docs/model.md, misprint 7: 1230 kg/m^3, so the membrane weighs about 0.14 g
    assert p.rho_e == 1230.0
    assert p.membrane_mass == pytest.approx(0.14e-3, rel=0.03)
    assert isinstance(p.n, int)


def _values(**changes):
    values = default_parameters().as_dict()
    values.update(changes)
    return values


BAD = [
    ("r_i", 0.0, "0 < r_i < r_o"),
    ("r_i", -1e-3, "0 < r_i < r_o"),
    ("r_o", 0.01, "must be smaller than r_o"),  # r_o < r_i
    ("t0", 0.0, "t0 > 0"),
    ("lambda_p", 0.9, "lambda_p >= 1"),
    ("n", 0, "integer n >= 1"),
    ("n", 2.5, "must be an integer"),
    ("C10", 0.0, "2*C10 > 0"),
    ("C10", -5.0, "2*C10 > 0"),
    ("eta", -1.0, "eta >= 0"),
    ("epsilon", 0.0, "epsilon > 0"),
    ("rho_e", -1.0, "rho_e > 0"),
    ("M_e", 0.0, "M_e > 0"),
    ("k_e", -1.0, "k_e >= 0"),
    ("B_zn", -0.1, "B_zn >= 0"),
    ("h_r", 0.0, "h_r > 0"),
    ("rho0", 0.0, "rho0 > 0"),
    ("c0", -343.0, "c0 > 0"),
    ("C20", math.nan, "not finite"),
    ("l_e", math.inf, "not finite"),
    ("C30", "abc", "not a number"),
]


@pytest.mark.parametrize("name,value,bound", BAD)
def test_each_invalid_parameter_has_its_message(name, value, bound):
    with pytest.raises(ParameterError) as err:
        parameters_from_mapping(_values(**{name: value}))
    message = str(err.value)
    assert name in message and bound in message


def test_valid_edge_values_are_accepted():
    p = parameters_from_mapping(_values(lambda_p=1.0, k_e=0.0, eta=0.0, B_zn=0.0, C20=0.0, C30=0.0, n=1))
    assert p.lambda_p == 1.0 and p.n == 1


def test_all_problems_reported_at_once():
    with pytest.raises(ParameterError) as err:
        parameters_from_mapping(_values(t0=-1.0, eta=-2.0, M_e=0.0))
    assert len(err.value.problems) == 3


def test_unknown_names_get_suggestions_and_missing_names_are_listed():
    values = _values()
    del values["k_e"]
    values["k_ee"] = 50.0
    values["lambdap"] = 1.2
    with pytest.raises(ParameterError) as err:
        parameters_from_mapping(values)
    text = str(err.value)
    assert "unknown parameter 'k_ee'" in text and "did you mean k_e" in text
    assert "did you mean lambda_p" in text
    assert "missing parameter 'k_e'" in text


def test_constructor_validates_too():
    with pytest.raises(ParameterError, match="t0"):
        Parameters(**_values(t0=-1.0))
    with pytest.raises(ParameterError, match="did you mean M_e"):
        default_parameters().replace(M_ee=1.0)


def test_toml_file_with_sections_units_and_bare_numbers(tmp_path):
    lines = ["[geometry]"]
    for name, value in default_parameters().as_dict().items():
        if name == "r_o":
            lines.append('r_o = { value = 0.04, unit = "m" }')
        else:
            lines.append(f"{name} = {value!r}")
    path = tmp_path / "speaker.toml"
    path.write_text("\n".join(lines))
    p = load_parameters(path)
    assert p.r_o == 0.04 and p.n == 5


def test_toml_unit_must_be_si(tmp_path):
    text = "\n".join(f"{k} = {v!r}" for k, v in default_parameters().as_dict().items() if k != "r_i")
    path = tmp_path / "mm.toml"
    path.write_text(text + '\nr_i = { value = 16.5, unit = "mm" }\n')
    with pytest.raises(ParameterError, match="give it in the SI unit 'm'"):
        load_parameters(path)


def test_bad_files(tmp_path):
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        load_parameters(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("r_i = = 3")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_parameters(bad)
    empty = tmp_path / "empty.toml"
    empty.write_text("base = 'none'\n")  # a complete set asked for: every name missing
    with pytest.raises(ParameterError) as err:
        load_parameters(empty)
    # every name missing but the fidelity parameters, which have defaults
    assert len(err.value.problems) == len([s for s in SPECS if s.default is None])
    empty.write_text("")  # an overlay on Table 1 that changes nothing
    assert load_parameters(empty) == default_parameters()


def test_overrides():
    p = apply_overrides(default_parameters(), ["n=12", "M_e=0.01"])
    assert p.n == 12 and isinstance(p.n, int) and p.M_e == 0.01
    with pytest.raises(ParameterError) as err:
        apply_overrides(default_parameters(), ["foo=1", "t0=-1", "r_i=abc", "novalue"])
    text = str(err.value)
    assert "unknown parameter 'foo'" in text and "t0 = -1" in text
    assert "'abc' is not a number" in text and "NAME=VALUE" in text
