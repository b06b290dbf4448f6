"""The FMU parameter ``air_loading`` (conedea_plant.air_time) of the DEA and the fused speaker FMUs:
the DEA FMU steps exactly the in-process integrator with the added mass, the fused speaker equals the
separate chain with it, and off it changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from conedea.cosim.master import CoSimulation
from conedea.cosim.speaker import speaker_system
from conedea_plant import ConeDEA, default_parameters, drives
from conedea_plant.integrator import DeaIntegrator
from conedea_plant.options import Options
from conedea_plant.statics import equilibrium

H48 = 1.0 / 48000.0


@pytest.mark.parametrize("air", [False, True])
def test_dea_fmu_steps_the_integrator_with_the_added_mass(slave_factory, fmus, air):
    model = ConeDEA(default_parameters())
    it = DeaIntegrator(model, equilibrium(model, 1500.0).q, rtol=1e-6, h_max=1e-3, air_loading=air)
    slave = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0, "rtol": 1e-6, "air_loading": air})
    z_fmu, z_int = [], []
    for k in range(200):
        V = drives.sine(k * H48, 1500.0, 300.0, 400.0)
        slave.set({"V": V})
        slave.step(H48)
        it.step(H48, V)
        z_fmu.append(slave.get(["z_disc"])[0])
        z_int.append(it.state.q[-1])
    assert z_fmu == z_int  # the same kernels on the same doubles: bit for bit
    if air:  # and the air matters: the disc moves differently in vacuo
        dry = DeaIntegrator(model, equilibrium(model, 1500.0).q, rtol=1e-6, h_max=1e-3)
        for k in range(200):
            dry.step(H48, drives.sine(k * H48, 1500.0, 300.0, 400.0))
        assert abs(dry.state.q[-1] - z_int[-1]) > 1e-3 * np.ptp(z_int)


def test_fused_speaker_with_air_loading_equals_the_separate_chain(table1, fmus):
    fmu_dir = next(iter(fmus.values())).parent
    drive = {"V0": 1500.0, "Va": 600.0, "f": 1000.0}
    steps = 300
    sep = speaker_system(table1, "sine", drive, Options(air_loading=True), fmu_dir=fmu_dir)
    fused = speaker_system(table1, "sine", drive, Options(air_loading=True, fmus="fused"), fmu_dir=fmu_dir)
    dry = speaker_system(table1, "sine", drive, Options(fmus="fused"), fmu_dir=fmu_dir)
    a = CoSimulation(sep).run(steps * H48, H48, record=[("radiator", "p"), ("dea", "z_disc")])
    b = CoSimulation(fused).run(steps * H48, H48, record=[("speaker", "p"), ("speaker", "z_disc")])
    c = CoSimulation(dry).run(steps * H48, H48, record=[("speaker", "p")])
    scale = np.max(np.abs(a["radiator.p"]))
    assert scale > 0.05
    assert np.max(np.abs(b["speaker.p"] - a["radiator.p"])) <= 1e-13 * scale
    assert np.max(np.abs(b["speaker.z_disc"] - a["dea.z_disc"])) <= 1e-13 * np.max(np.abs(a["dea.z_disc"]))
    assert np.max(np.abs(c["speaker.p"] - b["speaker.p"])) > 0.01 * scale


def test_speaker_state_roll_back_with_air_loading_is_bit_exact(slave_factory, fmus):
    """The dense segments of the packed state (M + M_a, its LU, the Newton factor) are saved and
    restored with the rest: stepping again from a restored FMU state repeats the outputs bit for bit."""
    s = slave_factory(fmus["ConeDEASpeaker"], {"V": 1500.0, "air_loading": True})

    def run(count, start):
        rows = []
        for k in range(count):
            s.set({"V": 1500.0 + 600.0 * np.sin(0.13 * (k + start))})
            s.step(H48)
            rows.append(tuple(s.get(["p", "z_disc"])))
        return rows

    run(160, 0)
    state, t_saved = s.fmu.getFMUstate(), s.t
    first = run(30, 160)
    s.fmu.setFMUstate(state)
    s.t = t_saved
    second = run(30, 160)
    s.fmu.freeFMUstate(state)
    assert any(row[0] != 0.0 for row in first) and first == second
