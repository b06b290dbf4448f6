"""The fused speaker FMU (DEA dynamics and radiator in one block) against the separate chain
driver -> radiator -> DEA on the generic master; validation, state roll-back, bad input, parameters."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from conedea.cosim.master import CoSimulation
from conedea.cosim.speaker import speaker_system
from conedea_plant.options import Options

H48 = 1.0 / 48000.0
DISCARD = 2
DRIVE = {"V0": 1500.0, "Va": 600.0, "f": 1000.0}


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


@pytest.mark.parametrize("disc_radiation, theta", [(False, 0.0), (True, 0.0), (True, 50.0), (False, 90.0)])
def test_fused_chain_equals_the_separate_chain(table1, fmu_dir, disc_radiation, theta):
    # 400 steps (8.3 ms): the sound has arrived after ~140 steps; a 600 V drive at 1 kHz; on the axis
    # and at the receptor angle theta [deg] (the radiator's and the speaker's parameter)
    steps = 400
    dea_out = ["z_disc", "v_disc", "a_n[1]", "a_n[5]", "r[2]", "vz[3]", "C", "Q", "i"]
    options = Options(disc_radiation=disc_radiation, theta=theta)
    sep = speaker_system(table1, "sine", DRIVE, options, fmu_dir=fmu_dir)
    fused = speaker_system(table1, "sine", DRIVE, options.replace(fmus="fused"), fmu_dir=fmu_dir)
    if theta:
        assert sep.components[0].start_values["theta"] == theta == fused.components[1].start_values["theta"]
    assert [c.name for c in sep.components] == ["radiator", "driver", "dea"]
    assert [c.name for c in fused.components] == ["driver", "speaker"]
    a = CoSimulation(sep).run(steps * H48, H48, record=[("radiator", "p")] + [("dea", v) for v in dea_out])
    b = CoSimulation(fused).run(steps * H48, H48, record=[("speaker", "p")] + [("speaker", v) for v in dea_out])
    p_sep, p_fused = a["radiator.p"], b["speaker.p"]
    assert np.max(np.abs(p_sep)) > 0.05  # the sound arrived (about 0.3 Pa at 1 m)
    # the same compiled kernels on the same doubles (the FMI round trip of the separate chain copies
    # them exactly): equal to round-off; measured bit for bit
    assert np.max(np.abs(p_fused - p_sep)) <= 1e-13 * np.max(np.abs(p_sep))
    for v in dea_out:
        scale = max(np.max(np.abs(a[f"dea.{v}"])), 1e-300)
        assert np.max(np.abs(b[f"speaker.{v}"] - a[f"dea.{v}"])) <= 1e-13 * scale, v


def test_speaker_validates_clean_and_declares_the_union_of_the_parameters(fmus):
    assert validate_fmu(str(fmus["ConeDEASpeaker"])) == []

    def variables(name):
        return {v.name: v for v in read_model_description(str(fmus[name])).modelVariables}

    spk, dea, rad = variables("ConeDEASpeaker"), variables("ConeDEADynamics"), variables("ConeDEARadiator")
    params = lambda vs: {k for k, v in vs.items() if v.causality == "parameter"}  # noqa: E731
    assert params(spk) == params(dea) | params(rad)
    for name in params(spk):  # the same declarations: names, units, descriptions, start values
        ref = dea.get(name) or rad[name]
        assert (spk[name].unit, spk[name].description, spk[name].start) == (ref.unit, ref.description, ref.start), name
    outputs = lambda vs: {k for k, v in vs.items() if v.causality == "output"}  # noqa: E731
    assert outputs(spk) == outputs(dea) | {"p"}
    assert {k for k, v in spk.items() if v.causality == "input"} == {"V", "F_ext"}


def _run(s, steps, voltage):
    out = []
    for k in range(steps):
        s.set({"V": voltage(k)})
        s.step(H48)
        out.append(s.get(["p", "z_disc", "a_n[2]", "i"]))
    return out


def test_state_roll_back_is_bit_exact(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEASpeaker"], {"V": 1500.0})
    drive = lambda k: 1500.0 + 600.0 * np.sin(0.13 * k)  # noqa: E731
    _run(s, 180, drive)  # past the first arrival of the sound (~140 steps)
    state = s.fmu.getFMUstate()
    t_saved = s.t
    first = _run(s, 40, lambda k: drive(k + 180))
    s.fmu.setFMUstate(state)
    s.t = t_saved
    second = _run(s, 40, lambda k: drive(k + 180))
    s.fmu.freeFMUstate(state)
    assert any(row[0] != 0.0 for row in first)
    assert first == second  # bit for bit: integrator state, Newton factor and radiator history


def test_reset_restarts_from_scratch(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEASpeaker"], {"V": 1500.0})
    fresh = s.get(["z_disc", "C", "p"])
    _run(s, 20, lambda k: 2500.0)
    assert s.get(["z_disc"])[0] != fresh[0]
    s.fmu.reset()
    s._init({"V": 1500.0}, 0.0)
    assert s.get(["z_disc", "C", "p"]) == fresh


def test_non_finite_input_is_discarded_with_a_message(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEASpeaker"], {"V": 1500.0})
    s.step(H48)
    before = s.get(["z_disc", "p"])
    s.set({"V": float("nan")})
    with pytest.raises(FMICallException) as info:
        s.step(H48)
    assert info.value.status == DISCARD
    assert any("V = nan" in m and "not finite" in m for m in s.messages)
    assert s.get(["z_disc", "p"]) == before  # nothing committed
    s.set({"V": 1500.0})
    s.step(H48)  # the master can go on after fixing the input


def test_bad_parameters_and_a_too_long_step_are_reported(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEASpeaker"], {"C10": -5.0, "c0": -1.0})
    assert any("C10 = -5" in m or "c0 = -1" in m for m in s.messages)
    with pytest.raises(FMICallException) as info:
        s.step(H48)
    assert info.value.status == DISCARD
    assert any("cannot step" in m for m in s.messages)
    s = slave_factory(fmus["ConeDEASpeaker"], {"V": 1500.0, "h_r": 0.01})
    with pytest.raises(FMICallException):
        s.step(1e-3)  # the delay is ~0.03 ms
    assert any("shortest sound delay" in m for m in s.messages)
    s.step(H48 / 8)  # nothing was committed: a step shorter than the delay goes on from t = 0


def test_going_back_without_restoring_state_is_discarded(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEASpeaker"], {"V": 1500.0})
    s.step(H48)
    s.t = 0.0
    with pytest.raises(FMICallException):
        s.step(H48)
    assert any("is not where the last step ended" in m for m in s.messages)


def test_fmu_directory_expects_exactly_what_the_build_makes(fmus):
    from conedea.cosim.speaker import FMU_MODELS

    assert sorted(fmus) == sorted(FMU_MODELS)
