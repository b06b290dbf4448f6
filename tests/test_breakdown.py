"""Breakdown margin (issue 15 item 4): the field V lambda1 lambda2 / t0 against the dielectric strength E_b.

References: the field recomputed by hand from the stretches of the equilibrium on either side of the
breakdown voltage (a bracket, not a replay); the incompressible thickness t = t0/(lambda1 lambda2)
measured from the element volume and area; the FMU's output against the plant's equilibrium.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from conedea.cli.app import main
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.parameters import parameters_from_mapping
from conedea_plant.statics import breakdown_voltage, equilibrium, limit_point


def test_field_is_voltage_over_the_deformed_thickness(model5):
    eq = equilibrium(model5, 2000.0)
    lam1, lam2 = eq.stretches
    # the deformed thickness from the volume and the lateral area (Eq. 6: Omega = S t)
    t = model5.Omega / model5.element_areas(eq.q)
    assert model5.element_fields(eq.q, 2000.0) == pytest.approx(2000.0 / t, rel=1e-12)
    assert t == pytest.approx(model5.params.t0 / (lam1 * lam2), rel=1e-12)


@pytest.fixture(scope="module")
def limit():
    return limit_point(ConeDEA(default_parameters()), tolerance=0.5)


def test_breakdown_voltage_brackets_the_strength(limit):
    params = default_parameters().replace(E_b=100e6)
    model = ConeDEA(params)
    v_b = breakdown_voltage(model, limit, tolerance=0.5)
    assert v_b is not None and 0.0 < v_b < limit.voltage
    below, above = (equilibrium(model, v) for v in (v_b - 0.5, v_b + 0.5))
    lam1, lam2 = below.stretches
    assert max((v_b - 0.5) * lam1 * lam2 / params.t0) < 100e6
    lam1, lam2 = above.stretches
    assert max((v_b + 0.5) * lam1 * lam2 / params.t0) >= 100e6


def test_no_check_without_strength_and_none_beyond_the_limit(limit):
    assert breakdown_voltage(ConeDEA(default_parameters()), limit) is None  # E_b = 0: no check
    lam1, lam2 = limit.last.stretches
    strong = default_parameters().replace(E_b=1.01 * max(limit.voltage * lam1 * lam2) / 50e-6)
    assert breakdown_voltage(ConeDEA(strong), limit) is None


def test_limits_command_names_what_comes_first(capsys):
    assert main(["limits", "--json", "--set", "E_b=100e6", "--tolerance", "2"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["first"] == "breakdown" and res["breakdown_field_V_per_m"] == 100e6
    assert res["breakdown_voltage_V"] < res["limit_voltage_V"]
    assert main(["limits", "--json", "--tolerance", "2"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["first"] == "limit" and res["breakdown_voltage_V"] is None and res["breakdown_field_V_per_m"] is None


def test_fidelity_parameters_may_be_left_out_and_are_bounded():
    values = default_parameters().as_dict()
    del values["E_b"], values["I_e"]
    p = parameters_from_mapping(values)
    assert (p.E_b, p.I_e) == (0.0, 0.0) and p.breakdown_field == np.inf
    assert p.disc_inertia == pytest.approx(p.M_e * p.r_i**2 / 4)
    with pytest.raises(ValueError, match="E_b = -1 V/m violates E_b >= 0"):
        default_parameters().replace(E_b=-1.0)


def test_periodic_peak_field_covers_the_period(model5):
    from conedea_plant.periodic import periodic_steady_state

    f = 400.0
    volts = lambda t: 1500.0 + 600.0 * np.sin(2 * np.pi * f * t)  # noqa: E731
    sol = periodic_steady_state(model5, volts, f, harmonics_count=8)
    peak, element, t_peak = sol.peak_field(256)
    # the swing reaches beyond the static field at the bias; the reported time and element are where
    # the field, recomputed from the series there, is that large
    assert peak > max(model5.element_fields(equilibrium(model5, 1500.0).q, 1500.0))
    assert peak == pytest.approx(max(model5.element_fields(sol.coordinates(np.array([t_peak]))[0],
                                                          volts(t_peak))), rel=1e-12)
    assert 1 <= element <= model5.n


@pytest.mark.parametrize("fmu", ["ConeDEADynamics", "ConeDEASpeaker"])
def test_plant_fmus_report_peak_field_and_warn_once(slave_factory, fmus, fmu):
    s = slave_factory(fmus[fmu], {"V": 2000.0, "E_b": 60e6})
    model = ConeDEA(default_parameters())
    eq = equilibrium(model, 2000.0)
    (E0,) = s.get(["E_peak"])
    assert E0 == pytest.approx(max(model.element_fields(eq.q, 2000.0)), rel=1e-12)
    assert E0 > 60e6  # already past E_b at rest
    for _ in range(3):
        s.step(1e-4)
    warnings = [m for m in s.messages if "dielectric strength" in m]
    assert len(warnings) == 1 and "breakdown" in warnings[0]


def test_dea_fmu_refuses_a_negative_strength(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"E_b": -1.0})
    assert any("E_b = -1 V/m violates E_b >= 0" in m for m in s.messages)
