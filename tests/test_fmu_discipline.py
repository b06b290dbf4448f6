"""Strict FMI 2.0 call discipline of every conedea FMU: a call out of place is refused with fmi2Error
(or fmi2Discard) and a log message, never fmi2Fatal, and the instance goes on afterwards."""

from __future__ import annotations

import ctypes

import pytest
from fmpy.fmi1 import FMICallException

from conftest import Slave

H = 1.0 / 48000.0
ERROR = 3
MODELS = ["ConeDEADynamics", "ConeDEARadiator", "ConeDEASpeaker", "ConeDEADriverSine",
          "ConeDEADriverSqrtSine", "ConeDEADriverSweep"]
START = {"ConeDEADynamics": {"V": 1500.0}, "ConeDEASpeaker": {"V": 1500.0}}


def refused(call, *args):
    with pytest.raises(FMICallException) as info:
        call(*args)
    return info.value.status


@pytest.fixture(params=MODELS)
def slave(request, fmus, slave_factory):
    return slave_factory(fmus[request.param], START.get(request.param, {}))


def test_steps_at_the_wrong_time_or_of_a_bad_size_are_refused(slave):
    slave.step(H)
    first = slave.get([slave.md.outputs[0].variable.name])
    fmu = slave.fmu
    for t, h in ((slave.t + H, H), (slave.t - H, H), (0.0, H), (slave.t, 0.0), (slave.t, -H),
                 (slave.t, float("nan")), (slave.t, float("inf")), (float("nan"), H)):
        n = len(slave.messages)
        assert refused(fmu.doStep, t, h) == ERROR, (t, h)
        assert any("doStep refused" in m for m in slave.messages[n:]), slave.messages[n:]
    assert slave.get([slave.md.outputs[0].variable.name]) == first  # nothing changed
    slave.step(H)  # the instance goes on where it was


def test_fixed_parameters_cannot_change_after_initialisation(slave):
    name = next(v.name for v in slave.md.modelVariables
                if v.causality == "parameter" and v.type == "Real" and v.variability == "fixed")
    vr = slave.vr[name]
    before = slave.fmu.getReal([vr])
    assert refused(slave.fmu.setReal, [vr], [before[0] * 2 + 1]) == ERROR
    assert any(f"{name} is a fixed parameter" in m for m in slave.messages)
    assert slave.fmu.getReal([vr]) == before
    slave.step(H)


def test_outputs_and_constants_cannot_be_set(fmus, slave_factory):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    assert refused(s.fmu.setInteger, [s.vr["n"]], [7]) == ERROR
    assert any("n is a constant" in m for m in s.messages)
    assert s.fmu.getInteger([s.vr["n"]]) == [5]
    assert refused(s.fmu.setReal, [s.vr["z_disc"]], [0.0]) == ERROR
    assert refused(s.fmu.getReal, [10_000]) == ERROR  # no such value reference
    s.step(H)


def test_foreign_and_freed_states_are_refused(fmus, slave_factory):
    a = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0}, instance_name="a")
    b = slave_factory(fmus["ConeDEADynamics"], {"V": 2000.0}, instance_name="b")
    state = a.fmu.getFMUstate()
    zb = b.get(["z_disc"])
    assert refused(b.fmu.setFMUstate, state) == ERROR  # a's state in b
    assert b.get(["z_disc"]) == zb
    a.step(H)
    a.fmu.setFMUstate(state)
    a.t -= H
    stale = ctypes.c_void_p(state.value)  # the host keeps the pointer it freed
    a.fmu.freeFMUstate(state)
    assert state.value is None  # fmi2FreeFMUstate sets the host's pointer to NULL
    assert refused(a.fmu.setFMUstate, stale) == ERROR  # freed already
    assert refused(a.fmu.freeFMUstate, stale) == ERROR
    assert any("not a state of this instance" in m for m in a.messages)
    a.step(H)
    b.step(H)


def test_state_serialisation_is_refused_with_an_error(fmus, slave_factory):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    assert 'canSerializeFMUstate="false"' in _description(fmus["ConeDEADynamics"])
    state = s.fmu.getFMUstate()
    assert refused(s.fmu.serializeFMUstate, state) == ERROR
    assert any("cannot be serialised" in m for m in s.messages)
    s.fmu.freeFMUstate(state)
    s.step(H)


def test_a_discarded_step_is_not_a_request_to_terminate(fmus, slave_factory):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    s.set({"V": float("nan")})
    assert refused(s.step, H) == 2  # discard: the input is not finite
    assert s.fmu.getBooleanStatus(3) is False  # fmi2Terminated: the master may go on
    s.set({"V": 1500.0})
    s.step(H)


def _description(path) -> str:
    import zipfile

    return zipfile.ZipFile(path).read("modelDescription.xml").decode()


def test_errors_never_break_the_instance_for_a_later_run(fmus):
    """The refusals above, then a fresh instance of the same FMU in the same process runs."""
    s = Slave(fmus["ConeDEADriverSine"], {})
    assert refused(s.fmu.doStep, 1.0, H) == ERROR
    s.close()
    again = Slave(fmus["ConeDEADriverSine"], {"V0": 1000.0, "Va": 0.0})
    again.step(H)
    assert again.get(["V"]) == [1000.0]
    again.close()
