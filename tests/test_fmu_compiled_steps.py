"""The compiled steps of the separate chain's FMUs (conedea_plant.fmu_steps): conedea's FMI front
answers fmi2DoStep without Python, and the results are those of the Python path bit for bit.

Each FMU runs side by side with an instance whose fast paths are off (``CONEDEA_FMU_FAST=0``: every
step through pythonfmu and the slave's Python ``doStep``), with the same inputs: over a run that
fills the radiator's history of 256 samples (compacted, or grown where the sound takes longer than
256 steps to arrive), with refused steps (a NaN input, a step at the wrong time), across a saved
and restored FMU state, and after terminate and reset. The slave's clock array counts the steps the
compiled path took: that the front took them is read there (the Python slave object, found in this
process).
"""

from __future__ import annotations

import gc
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from conftest import radiator_inputs

H = 1.0 / 48000.0
STEPS = 300  # > 256: the radiator's history is full once on the way


def _dea_inputs(k):
    return {"V": 1500.0 + 600.0 * math.sin(2 * math.pi * 1000.0 * k * H), "F_ext": 1e-4 * math.cos(0.01 * k)}


#: model -> (start values, inputs of step k, the first input's name)
CASES = {
    "radiator, history compacted": ("ConeDEARadiator", {}, radiator_inputs),
    "radiator, history grown": ("ConeDEARadiator", {"h_r": 2.0}, radiator_inputs),  # 280 steps of delay
    "radiator off the axis": ("ConeDEARadiator", {"theta": 30.0, "disc_radiation": True}, radiator_inputs),
    "DEA": ("ConeDEADynamics", {"V": 1500.0}, _dea_inputs),
    "DEA with the RC line": ("ConeDEADynamics", {"V": 1500.0, "R_sq": 1e6, "R_s": 1e3}, _dea_inputs),
    "DEA with air loading": ("ConeDEADynamics", {"V": 1500.0, "air_loading": True}, _dea_inputs),
}


def _slave_object(s):
    """The Python slave behind the fmpy instance ``s`` (pythonfmu runs it in this process; fmi2Reset
    makes a new one, the old one is terminated)."""
    name = s.fmu.instanceName
    gc.collect()
    found = [o for o in gc.get_objects() if type(o).__name__ in ("ConeDEARadiator", "ConeDEADynamics")
             and getattr(o, "instance_name", None) == name]
    found = [o for o in found if o._mode != "terminated"] or found
    assert len(found) == 1, name
    return found[0]


def _compiled_steps(s) -> int:
    return int(_slave_object(s)._clock[1])


def _outputs(s):
    return [v.name for v in s.md.modelVariables if v.type == "Real" and v.causality == "output"]


def _bitwise(a, b):
    return np.array_equal(np.array(a).view(np.int64), np.array(b).view(np.int64))


def _pair(case, monkeypatch, slave_factory, fmus, tag):
    model, start, inputs = CASES[case]
    monkeypatch.setenv("CONEDEA_FMU_FAST", "0")
    slow = slave_factory(fmus[model], start, instance_name=f"slow-{tag}")
    monkeypatch.delenv("CONEDEA_FMU_FAST")
    fast = slave_factory(fmus[model], start, instance_name=f"fast-{tag}")
    return slow, fast, inputs


def _run(instances, inputs, steps, first=0):
    """Step every instance ``steps`` times from step ``first`` with the same inputs; the outputs of
    each step, per instance."""
    rows = [[] for _ in instances]
    for k in range(first, first + steps):
        for s, out in zip(instances, rows):
            s.set(inputs(k))
            s.step(H)
            out.append(s.get(_outputs(s)))
    return rows


@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_step_gives_the_python_steps_results_bit_for_bit(case, monkeypatch, slave_factory, fmus):
    slow, fast, inputs = _pair(case, monkeypatch, slave_factory, fmus, f"bits-{case}")
    a, b = _run([slow, fast], inputs, STEPS)
    assert _bitwise(a, b), next(k for k in range(STEPS) if not _bitwise(a[k], b[k]))
    assert any(x != 0.0 for row in b for x in row)
    assert _compiled_steps(slow) == 0
    # every step but the one that found the radiator's history full and grew it (Python: make_room;
    # the compiled step compacts a full history itself)
    assert _compiled_steps(fast) == STEPS - (1 if "grown" in case else 0)
    if "grown" in case:
        assert _slave_object(fast)._rad.arrival.shape[0] > 256  # and the compiled step read the new arrays
    assert not [m for m in fast.messages if "refused" in m or "discarded" in m]


@pytest.mark.parametrize("case", ["radiator, history compacted", "DEA"])
def test_refused_steps_change_nothing_and_the_instance_goes_on(case, monkeypatch, slave_factory, fmus):
    slow, fast, inputs = _pair(case, monkeypatch, slave_factory, fmus, f"refused-{case}")
    clean = slave_factory(fmus[CASES[case][0]], CASES[case][1], instance_name=f"clean-{case}")
    first = next(iter(inputs(0)))
    _run([slow, fast, clean], inputs, 10)
    for s in (slow, fast):
        s.set({first: float("nan")})
        with pytest.raises(FMICallException):
            s.step(H)
        assert any(f"{first} = nan" in m and "not finite" in m for m in s.messages), s.messages[-3:]
        s.set(inputs(10))
        s.t += 0.5 * H  # not where the last step ended
        with pytest.raises(FMICallException):
            s.step(H)
        s.t -= 0.5 * H
        assert any("is not where the last step ended" in m for m in s.messages), s.messages[-3:]
    before = _compiled_steps(fast)
    rows = _run([slow, fast, clean], inputs, 30, first=10)
    assert _bitwise(rows[0], rows[1]) and _bitwise(rows[1], rows[2])
    assert _compiled_steps(fast) == before + 30  # the compiled path again after the refusals


@pytest.mark.parametrize("case", ["radiator, history grown", "DEA"])
def test_a_state_saved_mid_run_restores_the_compiled_steps_arrays(case, monkeypatch, slave_factory, fmus):
    slow, fast, inputs = _pair(case, monkeypatch, slave_factory, fmus, f"state-{case}")
    _run([slow, fast], inputs, 100)
    states = [s.fmu.getFMUstate() for s in (slow, fast)]
    t = fast.t
    first = _run([slow, fast], inputs, 200, first=100)  # the history grows (radiator) on the way
    for s, state in zip((slow, fast), states):
        s.fmu.setFMUstate(state)
        s.t = t
    before = _compiled_steps(fast)
    again = _run([slow, fast], inputs, 200, first=100)
    for s, state in zip((slow, fast), states):
        s.fmu.freeFMUstate(state)
    assert _bitwise(first[1], again[1]) and _bitwise(first[0], again[0]) and _bitwise(first[0], first[1])
    assert _compiled_steps(fast) >= before + 199


@pytest.mark.parametrize("case", ["radiator, history compacted", "DEA"])
def test_terminate_takes_the_compiled_step_back_and_reset_starts_again(case, monkeypatch, slave_factory, fmus):
    model, start, inputs = CASES[case]
    s = slave_factory(fmus[model], start, instance_name=f"reset-{case}")
    first = _run([s], inputs, 40)[0]
    s.fmu.terminate()
    assert _slave_object(s)._step_table is None
    with pytest.raises(FMICallException):
        s.step(H)
    assert any("not in its stepping mode" in m for m in s.messages)
    s.fmu.reset()
    s._init(start, 0.0)
    before = _compiled_steps(s)
    assert _bitwise(first, _run([s], inputs, 40)[0])
    assert _compiled_steps(s) == before + 40


@pytest.mark.parametrize("case", ["DEA", "DEA with air loading"])
def test_a_failure_of_the_integrator_is_reported_once_and_changes_nothing(case, monkeypatch, slave_factory, fmus):
    """At 5 kV the membrane loses tension: the compiled call fails and records it, the Python step
    reports it with the per-variable instance's message, and both instances go on alike."""
    slow, fast, inputs = _pair(case, monkeypatch, slave_factory, fmus, f"failure-{case}")
    _run([slow, fast], inputs, 20)
    logs = []
    for s in (slow, fast):
        count = len(s.messages)
        s.set({"V": 5000.0})
        with pytest.raises(FMICallException):
            s.step(H)
        logs.append([m.replace(s.fmu.instanceName, "") for m in s.messages[count:]])
    assert logs[0] == logs[1] and len(logs[1]) == 1 and "loss of tension" in logs[1][0], logs
    before = _compiled_steps(fast)
    rows = _run([slow, fast], inputs, 20, first=20)
    assert _bitwise(rows[0], rows[1])
    assert _compiled_steps(fast) == before + 20
