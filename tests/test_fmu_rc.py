"""The electrodes' RC line in the FMUs and the co-simulation (issue 15 item 2): the DEA FMU's motion,
element voltages and mean current against an independent solution of the voltage form
(:func:`conedea_plant.electrodes.rc_rhs` by scipy's Radau); the fused speaker equal to the separate
chain; the state roll-back; the parameters and outputs declared; bad input in one line."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from scipy.integrate import solve_ivp

from conedea.cosim.master import CoSimulation
from conedea.cosim.speaker import speaker_system
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.electrodes import element_capacitance_gradients, rc_rhs
from conedea_plant.options import Options
from conedea_plant.statics import equilibrium

H48 = 1.0 / 48000.0
LINE = {"R_sq": 1e6, "R_s": 1e3}


def test_dea_fmu_against_the_voltage_form(slave_factory, fmus):
    model = ConeDEA(default_parameters().replace(**LINE))
    N, n = model.N, model.n
    eq = equilibrium(model, 1500.0)
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0, "rtol": 1e-8, **LINE})
    names = ["z_disc", "i", "Q"] + [f"V_el[{k}]" for k in range(1, n + 1)]
    s.set({"V": 2000.0})  # the amplifier's open-circuit voltage steps to 2000 V
    x = np.concatenate([eq.q, np.zeros(N), np.full(n, 1500.0)])
    charge = lambda x: element_capacitance_gradients(model, x[:N])[0] @ x[2 * N:]  # noqa: E731
    worst, travel = np.zeros(3), 0.0
    Q_before = charge(x)
    for _ in range(24):
        s.step(H48)
        out = s.get(names)
        x = solve_ivp(lambda t, y: rc_rhs(model, y, 2000.0), (0.0, H48), x, method="Radau", rtol=1e-11,
                      atol=1e-14).y[:, -1]
        Q = charge(x)
        travel = max(travel, abs(x[N - 1] - eq.q[-1]))
        worst = np.maximum(worst, [abs(out[0] - x[N - 1]),
                                   abs(out[1] - (Q - Q_before) / H48) / abs(out[1]),
                                   np.max(np.abs(np.array(out[3:]) - x[2 * N:])) / 500.0])
        Q_before = Q
    worst[0] /= travel
    # the disc's travel, the mean current over each step (from the charge: exact) and the element
    # voltages (of the 500 V step) within 1e-6 (measured 5e-9, 1.1e-7, 1.5e-7)
    assert np.all(worst < 1e-6), worst


def test_without_resistance_the_element_voltages_are_the_source(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    s.set({"V": 1700.0})
    s.step(H48)
    assert s.get(["V_el[1]", "V_el[5]"]) == [1700.0, 1700.0]


def test_a_source_resistance_needs_a_sheet_resistance(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0, "R_s": 100.0})
    assert any("R_sq > 0" in m for m in s.messages), s.messages


def test_parameters_and_outputs_are_declared(fmus):
    for model in ("ConeDEADynamics", "ConeDEASpeaker"):
        by_name = {v.name: v for v in read_model_description(str(fmus[model])).modelVariables}
        assert by_name["R_sq"].causality == "parameter" and by_name["R_sq"].start in ("0", "0.0")
        assert by_name["R_s"].unit == "Ohm" and by_name["R_s"].causality == "parameter"
        assert by_name["V_el[1]"].causality == "output" and "[V]" in by_name["V_el[5]"].description


def test_roll_back_is_bit_for_bit(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0, **LINE})
    names = ["z_disc", "i", "Q", "V_el[1]", "V_el[5]"]
    for k in range(3):
        s.set({"V": 1500.0 + 100 * k})
        s.step(H48)
    state, t_saved = s.fmu.getFMUstate(), s.t
    runs = []
    for _ in range(2):
        out = []
        for k in range(6):
            s.set({"V": 1500.0 + 300.0 * np.sin(k)})
            s.step(H48)
            out.append(s.get(names))
        runs.append(out)
        s.fmu.setFMUstate(state)
        s.t = t_saved
    s.fmu.freeFMUstate(state)
    assert runs[0] == runs[1]


def test_fused_equals_the_separate_chain(fmus):
    params = default_parameters().replace(**LINE)
    fmu_dir = next(iter(fmus.values())).parent
    drive = {"V0": 1500.0, "Va": 400.0, "f": 2000.0}
    names = ["z_disc", "i", "V_el[1]", "V_el[5]"]
    sep = speaker_system(params, "sine", drive, Options(), fmu_dir=fmu_dir)
    fused = speaker_system(params, "sine", drive, Options(fmus="fused"), fmu_dir=fmu_dir)
    a = CoSimulation(sep).run(200 * H48, H48, record=[("radiator", "p")] + [("dea", v) for v in names])
    b = CoSimulation(fused).run(200 * H48, H48, record=[("speaker", "p")] + [("speaker", v) for v in names])
    assert np.max(np.abs(a["radiator.p"])) > 0.01
    np.testing.assert_array_equal(a["radiator.p"], b["speaker.p"])
    for v in names:
        np.testing.assert_array_equal(a[f"dea.{v}"], b[f"speaker.{v}"])
    # the line at work: the inner element lags the outer one
    assert np.max(np.abs(a["dea.V_el[1]"] - a["dea.V_el[5]"])) > 1.0


def test_air_loading_with_the_line_is_refused(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0, "R_sq": 1e5, "air_loading": True})
    assert any("not both" in m for m in s.messages), s.messages
    from conedea_plant.options import OptionError

    with pytest.raises(OptionError, match="not both"):
        speaker_system(default_parameters().replace(R_sq=1e5), "sine", {"V0": 1500.0, "Va": 100.0, "f": 400.0},
                       Options(air_loading=True), fmu_dir=next(iter(fmus.values())).parent)
