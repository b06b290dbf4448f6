"""FMI 2.0 initialisation as standard masters do it: outputs are read in initialisation mode, before
``exitInitializationMode``, and must be true there (for the parameters and inputs set so far); the
model structure declares which outputs feed through (none) and what the initial unknowns depend on."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.statics import equilibrium


class Raw:
    """An instance in initialisation mode (setup, enter), nothing else done."""

    def __init__(self, path, t0=0.0, name="raw"):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=True)
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()

    def set(self, **values):
        for name, value in values.items():
            self.fmu.setReal([self.vr[name]], [value])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture
def raw():
    made = []

    def make(*args, **kwargs):
        made.append(Raw(*args, **kwargs))
        return made[-1]

    yield make
    for r in made:
        r.close()


def test_dea_outputs_in_initialisation_mode_follow_the_inputs(raw, fmus):
    model = ConeDEA(default_parameters())
    dea = raw(fmus["ConeDEADynamics"])
    for V, F in ((1500.0, 0.0), (2000.0, 0.0), (2000.0, 0.05)):
        dea.set(V=V, F_ext=F)
        eq = equilibrium(model, V, F)
        z, r1, C, Q, a1 = dea.get("z_disc", "r[1]", "C", "Q", "a_n[1]")
        # the same core routine: equal to the Newton tolerance (1e-10 relative), here to 1e-12 m
        assert z == pytest.approx(eq.z_disc, abs=1e-12)
        assert r1 == pytest.approx(eq.nodes[0][1], abs=1e-12)
        assert C == pytest.approx(eq.capacitance, rel=1e-12)
        assert Q == pytest.approx(eq.capacitance * V, rel=1e-12)
        assert abs(a1) < 1e-6  # at rest: the equilibrium's acceleration is zero to Newton's tolerance
    dea.fmu.exitInitializationMode()
    assert dea.get("z_disc")[0] == pytest.approx(equilibrium(model, 2000.0, 0.05).z_disc, abs=1e-12)


def test_dea_parameter_change_in_initialisation_mode_moves_the_equilibrium(raw, fmus):
    dea = raw(fmus["ConeDEADynamics"])
    dea.set(V=1500.0, k_e=2 * default_parameters().k_e)
    eq = equilibrium(ConeDEA(default_parameters().replace(k_e=2 * default_parameters().k_e)), 1500.0)
    assert dea.get("z_disc")[0] == pytest.approx(eq.z_disc, abs=1e-12)


def test_speaker_outputs_in_initialisation_mode(raw, fmus):
    sp = raw(fmus["ConeDEASpeaker"])
    sp.set(V=1500.0)
    eq = equilibrium(ConeDEA(default_parameters()), 1500.0)
    z, p = sp.get("z_disc", "p")
    assert z == pytest.approx(eq.z_disc, abs=1e-12)
    assert p == 0.0  # at rest before t0: no sound has arrived


@pytest.mark.parametrize("t0", [0.0, 1.3e-3])
def test_driver_voltage_at_t0_in_initialisation_mode(raw, fmus, t0):
    drv = raw(fmus["ConeDEADriverSine"], t0=t0)
    drv.set(V0=1400.0, Va=300.0, f=250.0, t_start=1e-4)
    expected = 1400.0 + 300.0 * math.sin(2 * math.pi * 250.0 * (t0 - 1e-4)) if t0 > 1e-4 else 1400.0
    assert drv.get("V")[0] == pytest.approx(expected, rel=1e-14)
    drv.set(V0=1000.0)
    assert drv.get("V")[0] == pytest.approx(expected - 400.0, rel=1e-14)


def test_model_structure_declares_no_feed_through_and_the_initial_knowns(fmus):
    for name, path in fmus.items():
        md = read_model_description(str(path))
        for unknown in md.outputs:
            assert unknown.dependencies == [], (name, unknown.variable.name)
        initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
        calculated = {v.name for v in md.modelVariables
                      if v.causality == "output" and v.initial in (None, "calculated")}
        assert set(initial) == calculated, name
        if name in ("ConeDEADynamics", "ConeDEASpeaker"):
            assert {"V", "F_ext", "k_e", "lambda_p"} <= initial["z_disc"]
            assert "rtol" not in initial["z_disc"]
        if name.startswith("ConeDEADriver"):
            assert {"V0", "Va", "t_start"} <= initial["V"]


def test_master_starts_the_dea_on_the_equilibrium_at_the_drivers_first_voltage(fmus):
    from conedea.cosim.speaker import speaker_system

    params = default_parameters()
    system = speaker_system(params, "sine", {"V0": 1500.0, "Va": 600.0, "f": 400.0, "t_start": -2.5e-4},
                            fmu_dir=fmus["ConeDEADynamics"].parent)
    from conedea.cosim.master import CoSimulation

    V_t0 = 1500.0 + 600.0 * math.sin(2 * math.pi * 400.0 * 2.5e-4)
    z_eq = equilibrium(ConeDEA(params), V_t0).z_disc
    for scheme in ("jacobi", "gauss-seidel"):
        res = CoSimulation(system).run(1e-4, 2e-5, record=[("driver", "V"), ("dea", "z_disc")], scheme=scheme)
        assert res["driver.V"][0] == pytest.approx(V_t0, rel=1e-14)
        assert res["dea.z_disc"][0] == pytest.approx(z_eq, rel=1e-9)
        assert np.isfinite(res["dea.z_disc"]).all()
