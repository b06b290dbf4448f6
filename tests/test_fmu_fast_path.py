"""The fast get/set paths of the conedea FMUs give the same doubles as the per-variable path.

Three ways of reading and writing a Real variable exist in a conedea FMU (ConedeaSlave): the
per-variable getters and setters (pythonfmu's way; ``CONEDEA_FMU_FAST=0`` at instantiation), the
Python fast path (one NumPy indexing per array of slots, from a plan per list of value references),
and conedea's FMI front in C (while stepping, for calls whose value references are all slots). Each
FMU is run twice side by side through fmpy, fast and per-variable, with the same inputs; every Real
variable is read every step by each path; all must agree bit for bit. Bad value references are
refused with fmi2Error and a log line by the fast instance too, and nothing is set then.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from conftest import Slave, radiator_inputs

H = 1.0 / 48000.0
ERROR = 3
STEPS = 60


def _instances(path, start, monkeypatch, factory):
    monkeypatch.setenv("CONEDEA_FMU_FAST", "0")
    slow = factory(path, start, instance_name="slow")
    monkeypatch.delenv("CONEDEA_FMU_FAST")
    fast = factory(path, start, instance_name="fast")
    return slow, fast


def _fast_entries(slave) -> int:
    fn = slave.fmu.dll.conedea_fmi_fast_entries
    fn.argtypes, fn.restype = [ctypes.c_void_p], ctypes.c_size_t
    return fn(slave.fmu.component)


def _reals(slave, causality=None):
    return [v.name for v in slave.md.modelVariables
            if v.type == "Real" and (causality is None or v.causality in causality)]


def _read_every_way(slave, names, outputs):
    """Every Real variable: in one call, in reverse order, one by one; the outputs in one call."""
    vr = [slave.vr[n] for n in names]
    one = slave.fmu.getReal(vr)
    reverse = slave.fmu.getReal(vr[::-1])[::-1]
    single = [slave.fmu.getReal([r])[0] for r in vr]
    out = slave.fmu.getReal([slave.vr[n] for n in outputs])
    assert one == reverse == single
    assert out == [one[names.index(n)] for n in outputs]
    return one


def _bitwise(a, b):
    return np.array_equal(np.array(a).view(np.int64), np.array(b).view(np.int64))


CASES = {
    "ConeDEADynamics": ({"V": 1500.0}, lambda k: {"V": 1500.0 + 600.0 * math.sin(2 * math.pi * 1000.0 * k * H),
                                                  "F_ext": 1e-3 * k}),
    "ConeDEASpeaker": ({"V": 1500.0}, lambda k: {"V": 1500.0 + 600.0 * math.sin(2 * math.pi * 1000.0 * k * H)}),
    "ConeDEARadiator": ({}, radiator_inputs),
    "ConeDEADriverSine": ({}, lambda k: {}),
}


@pytest.mark.parametrize("model", list(CASES))
def test_the_fast_paths_give_the_per_variable_values_bit_for_bit(model, fmus, monkeypatch, slave_factory):
    start, inputs = CASES[model]
    slow, fast = _instances(fmus[model], start, monkeypatch, slave_factory)
    assert _fast_entries(slow) == 0
    assert _fast_entries(fast) == len(_reals(fast, ("input", "output"))) - (1 if "E_peak" in fast.vr else 0)
    names = _reals(fast)
    outputs = [n for n in _reals(fast, ("output",)) if n != "E_peak"]  # E_peak: not a slot, Python
    for k in range(STEPS):
        values = inputs(k)
        for s in (slow, fast):
            if values and k % 2:  # the inputs one by one
                for name, value in values.items():
                    s.fmu.setReal([s.vr[name]], [value])
            elif values:  # in one call (fast: the C front), in reverse order
                s.fmu.setReal([s.vr[n] for n in values][::-1], list(values.values())[::-1])
            s.step(H)
        a, b = _read_every_way(slow, names, outputs), _read_every_way(fast, names, outputs)
        assert _bitwise(a, b), (model, k, [(n, x, y) for n, x, y in zip(names, a, b) if x != y])
    assert any(x != 0.0 for x in b)  # something moved
    assert not [m for m in fast.messages if "refused" in m or "failed" in m]


def test_the_fast_paths_survive_saved_and_restored_states(fmus, monkeypatch, slave_factory):
    slow, fast = _instances(fmus["ConeDEADynamics"], {"V": 1500.0}, monkeypatch, slave_factory)
    names = _reals(fast, ("output",))
    for s in (slow, fast):
        s.step(H)
        state = s.fmu.getFMUstate()
        t = s.t
        for k in range(5):
            s.fmu.setReal([s.vr["V"]], [1500.0 + 100.0 * k])
            s.step(H)
        s.fmu.setFMUstate(state)
        s.t = t
        s.fmu.setReal([s.vr["V"]], [1700.0])
        s.step(H)
    assert _fast_entries(fast) > 0
    assert _bitwise(slow.get(names), fast.get(names))


@pytest.mark.parametrize("model", ["ConeDEADynamics", "ConeDEARadiator", "ConeDEASpeaker", "ConeDEADriverSine"])
def test_bad_value_references_are_refused_by_the_fast_instance(model, fmus, slave_factory):
    start, inputs = CASES[model]
    s = slave_factory(fmus[model], start)
    s.step(H)
    fmu = s.fmu
    n_vars = len(s.md.modelVariables)
    out = [s.vr[n] for n in _reals(s, ("output",))]
    before = fmu.getReal(out)

    def refused(call, *args):
        count = len(s.messages)
        with pytest.raises(FMICallException) as info:
            call(*args)
        assert info.value.status == ERROR
        return s.messages[count:]

    log = refused(fmu.getReal, out + [n_vars + 7])
    assert any(f"no Real variable has the value reference {n_vars + 7}" in m for m in log), log
    if "n" in s.vr:  # an Integer
        log = refused(fmu.getReal, [out[0], s.vr["n"]])
        assert any(f"no Real variable has the value reference {s.vr['n']}" in m for m in log), log
    log = refused(fmu.setReal, [out[0]], [1.0])  # an output
    assert any("fmi2SetReal refused" in m and "only parameters and inputs are set" in m for m in log), log
    ins = [s.vr[n] for n in _reals(s, ("input",))]
    if ins:
        old = fmu.getReal(ins)
        log = refused(fmu.setReal, ins + [n_vars + 3], [123.0] * (len(ins) + 1))
        assert any(f"no variable has the value reference {n_vars + 3}" in m for m in log), log
        assert fmu.getReal(ins) == old  # nothing set
    assert fmu.getReal(out) == before
    s.step(H)  # the instance goes on
