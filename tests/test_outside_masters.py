"""The FMUs in masters we did not write: OSP libcosim (``libcosimpy``), Ecos (``ecospy``) and fmpy's
``simulate_ssp``, on the hand-wired system driver -> DEA -> radiator and on the shipped
``ConeDEASpeaker.ssp``.

References independent of those masters: the static equilibrium at the driver's ``V(t0)`` (the core's
statics), and conedea's own master with the same coupling (Jacobi) and step. The step is
1/50000 s, a whole number of nanoseconds (libcosim's clock is integer nanoseconds; 1/48000 s would
be rounded to 20833 ns).
"""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.statics import equilibrium

H_NS = 20_000  # 1/50000 s in nanoseconds
H = H_NS * 1e-9
STEPS = 1000  # 20 ms
DRIVE = {"V0": 1500.0, "Va": 600.0, "f": 400.0}  # the shipped SSP's drive
N = 5
SIGNALS = [f"{s}[{k}]" for s in ("a_n", "S", "r_mid", "z_mid") for k in range(1, N + 1)] + ["z_disc", "v_disc"]


def _libcosim():
    try:
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError as exc:  # pragma: no cover - CI installs it (the test extra)
        pytest.skip(f"libcosimpy is not installed ({exc})")
    log_output_level(CosimLogLevel.ERROR)


def _ecospy():
    try:
        import ecospy
    except ImportError as exc:  # pragma: no cover
        pytest.skip(f"ecospy is not installed ({exc})")
    except OSError as exc:  # pragma: no cover - its library needs Debian's libtbb12 (.ci/run installs it)
        pytest.skip(f"ecospy's library does not load ({exc}); install libtbb12")
    # the wheel's helper programs may come without their run bit
    for exe in (Path(ecospy.__file__).parent / "binaries").glob("*"):
        if exe.suffix == "" and not exe.stat().st_mode & stat.S_IXUSR and os.access(exe, os.W_OK):
            exe.chmod(exe.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    from ecospy.lib import EcosLib

    EcosLib.set_log_level("warn")


@pytest.fixture(scope="module")
def ssp(fmus):
    from conedea.cosim.package import pack_speaker_ssp

    return pack_speaker_ssp(fmus["ConeDEADynamics"].parent)


@pytest.fixture(scope="module")
def reference(fmus):
    """conedea's master, Jacobi, the same step: ``(z_disc, p)`` at t_0 .. t_STEPS."""
    from conedea.cosim.master import CoSimulation
    from conedea.cosim.speaker import speaker_system

    system = speaker_system(default_parameters(), "sine", DRIVE, fmu_dir=fmus["ConeDEADynamics"].parent)
    res = CoSimulation(system).run(STEPS * H, H, record=[("dea", "z_disc"), ("radiator", "p")], scheme="jacobi")
    return res["dea.z_disc"], res["radiator.p"]


def z_equilibrium():
    return equilibrium(ConeDEA(default_parameters()), DRIVE["V0"]).z_disc  # V(t0) = V0 (sine at t = 0)


def rel_rms(p, ref):
    print(f"relative RMS difference {math.sqrt(np.mean((np.asarray(p) - ref) ** 2) / np.mean(ref ** 2)):.3g}")
    return math.sqrt(np.mean((np.asarray(p) - ref) ** 2) / np.mean(ref ** 2))


# ---------------------------------------------------------------------------- libcosim
def _libcosim_run(execution, idx, vr):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    series = CosimObserver.create_time_series(buffer_size=STEPS + 10)
    execution.add_observer(series)
    for comp, name in (("dea", "z_disc"), ("radiator", "p")):
        series.start_time_series(idx[comp], vr[comp][name], CosimVariableType.REAL)
    assert execution.simulate_until(target_time=STEPS * H_NS)
    out = []
    for comp, name in (("dea", "z_disc"), ("radiator", "p")):
        times, steps, values = series.time_series_real_samples(idx[comp], vr[comp][name], from_step=0,
                                                              sample_count=STEPS + 1)
        assert list(times) == [k * H_NS for k in range(len(times))] and len(times) >= STEPS, len(times)
        out.append(np.array(values))
    return out


def _variables(execution, index):
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def _libcosim_chain(fmus, dea=None, radiator=None):
    """libcosim on the hand-wired driver -> DEA -> radiator (the drive DRIVE; ``dea``, ``radiator``:
    initial values {name: Real or Boolean}); returns ``(z_disc, p)``."""
    _libcosim()
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(step_size=H_NS)
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[model]), instance_name=name))
           for name, model in (("driver", "ConeDEADriverSine"), ("dea", "ConeDEADynamics"),
                               ("radiator", "ConeDEARadiator"))}
    vr = {name: _variables(ex, i) for name, i in idx.items()}
    for name, value in DRIVE.items():
        ex.real_initial_value(idx["driver"], vr["driver"][name], value)
    for comp, values in (("dea", dea or {}), ("radiator", radiator or {})):
        for name, value in values.items():
            (ex.boolean_initial_value if isinstance(value, bool) else ex.real_initial_value)(
                idx[comp], vr[comp][name], value)
    ex.connect_real_variables(idx["driver"], vr["driver"]["V"], idx["dea"], vr["dea"]["V"])
    for name in SIGNALS:
        ex.connect_real_variables(idx["dea"], vr["dea"][name], idx["radiator"], vr["radiator"][name])
    return _libcosim_run(ex, idx, vr)


def test_libcosim_hand_wired(fmus, reference):
    z, p = _libcosim_chain(fmus)
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)
    assert rel_rms(p, reference[1][:len(p)]) < 1e-3
    assert rel_rms(z, reference[0][:len(z)]) < 1e-6


def test_libcosim_runs_the_shipped_ssp(ssp, reference):
    _libcosim()
    from libcosimpy.CosimExecution import CosimExecution

    ex = CosimExecution.from_ssp_file(str(ssp), step_size=H_NS)
    idx = {info.name.decode(): info.index for info in ex.slave_infos()}
    vr = {name: _variables(ex, i) for name, i in idx.items()}
    z, p = _libcosim_run(ex, idx, vr)
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)
    assert rel_rms(p, reference[1][:len(p)]) < 1e-3


# ---------------------------------------------------------------------------- Ecos
def _ecos_run(sim, parameter_set=None, dea="dea", radiator="radiator"):
    assert sim.init(parameter_set=parameter_set) is not False
    z, p = [sim.get_real(f"{dea}::z_disc")], [sim.get_real(f"{radiator}::p")]
    for _ in range(STEPS):
        sim.step(1)  # step(n), not step_until: that can stop one step early (float time)
        z.append(sim.get_real(f"{dea}::z_disc"))
        p.append(sim.get_real(f"{radiator}::p"))
    assert sim.get_time() == pytest.approx(STEPS * H, rel=1e-12)
    sim.terminate()
    return np.array(z), np.array(p)


def _ecos_chain(fmus, values: dict):
    """Ecos on the hand-wired driver -> DEA -> radiator with the parameter set ``values``."""
    _ecospy()
    from ecospy import EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    for name, model in (("driver", "ConeDEADriverSine"), ("dea", "ConeDEADynamics"), ("radiator", "ConeDEARadiator")):
        structure.add_model(name, str(fmus[model]))
    structure.make_real_connection("driver::V", "dea::V")
    for name in SIGNALS:
        structure.make_real_connection(f"dea::{name}", f"radiator::{name}")
    structure.add_parameter_set("values", values)
    with EcosSimulation(structure=structure, step_size=H) as sim:
        return _ecos_run(sim, "values")


def test_ecos_hand_wired(fmus, reference):
    z, p = _ecos_chain(fmus, {f"driver::{k}": v for k, v in DRIVE.items()})
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)
    assert rel_rms(p, reference[1]) < 1e-3


def test_ecos_runs_the_shipped_ssp_with_every_binding(ssp, reference, tmp_path):
    _ecospy()
    from ecospy import EcosSimulation

    from conedea.cosim.ssp import PARAMETER_SET, read_ssp

    bound = {c.name: c.start_values for c in read_ssp(ssp, tmp_path / "unpacked").components}  # none left in /tmp
    with EcosSimulation(ssp_path=str(ssp), step_size=H) as sim:
        sim.init(parameter_set=PARAMETER_SET)
        # every bound Real parameter of every component is what the SSD says (one named set)
        for comp, values in bound.items():
            for name, value in values.items():
                if isinstance(value, float):
                    assert sim.get_real(f"{comp}::{name}") == value, (comp, name)
        sim.terminate()
    with EcosSimulation(ssp_path=str(ssp), step_size=H) as sim:
        z, p = _ecos_run(sim, PARAMETER_SET)
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)
    assert rel_rms(p, reference[1]) < 1e-3


# ---------------------------------------------------------------------------- fmpy
def test_fmpy_simulate_ssp_runs_the_shipped_ssp(ssp):
    from fmpy.ssp.simulation import simulate_ssp

    # fmpy ignores the SSD's bindings and starts every connector at 0 (so the DEA starts at the
    # 0 V equilibrium): this checks that it runs, with no connector wired where it should not be
    res = simulate_ssp(str(ssp), stop_time=200 * H, step_size=H)
    assert len(res) == 200
    assert (res["dea.F_ext"] == 0.0).all() if "dea.F_ext" in res.dtype.names else True
    assert np.isfinite(res["radiator.p"]).all()
    assert res["dea.z_disc"][0] == pytest.approx(equilibrium(ConeDEA(default_parameters()), 0.0).z_disc, rel=1e-6)


def _option_case(case):
    """The issue 15 option ``case`` as (parameters, conedea options, the DEA's and the radiator's
    initial values {name: Real or Boolean})."""
    from conedea_plant.options import Options

    if case == "air_loading":
        return default_parameters(), Options(air_loading=True), {"air_loading": True}, {}
    if case == "R_sq":
        return default_parameters().replace(R_sq=1e5), Options(), {"R_sq": 1e5}, {}
    return default_parameters(), Options(theta=60.0, disc_radiation=True), {}, {"theta": 60.0, "disc_radiation": True}


def _conedea_reference(fmus, params, options):
    from conedea.cosim.master import CoSimulation
    from conedea.cosim.speaker import speaker_system

    system = speaker_system(params, "sine", DRIVE, options, fmu_dir=fmus["ConeDEADynamics"].parent)
    part = "speaker" if options.fmus == "fused" else None
    rec = [(part or "dea", "z_disc"), (part or "radiator", "p")]
    res = CoSimulation(system).run(STEPS * H, H, record=rec, scheme="jacobi")
    return res[f"{rec[0][0]}.z_disc"], res[f"{rec[1][0]}.p"]


def _check_option_run(fmus, z, p, ref):
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)  # the static equilibrium: no option moves it
    assert rel_rms(p, ref[1][:len(p)]) < 1e-3  # issue 12's criterion
    # z_disc: 8e-8 (air loading), 2e-9 (theta), 1.1e-6 with the RC line in libcosim; about 2e-16 in Ecos,
    # whose pressure is within 5e-13..7e-13 of conedea's (measured)
    assert rel_rms(z, ref[0][:len(z)]) < 1e-5
    # and the option does something: the pressure differs from the paper's model
    from conedea_plant.options import Options

    p0 = _conedea_reference(fmus, default_parameters(), Options())[1]
    assert rel_rms(p, p0[:len(p)]) > 1e-2


@pytest.mark.parametrize("case", ["air_loading", "R_sq", "theta_disc"])
def test_libcosim_hand_wired_with_the_options_beyond_the_paper(fmus, case):
    """The FMU parameters of issue 15 set by libcosim as initial values (Boolean and Real): its run
    equals conedea's master with the same options (Jacobi, same step)."""
    params, options, dea, rad = _option_case(case)
    ref = _conedea_reference(fmus, params, options)
    z, p = _libcosim_chain(fmus, dea, rad)
    _check_option_run(fmus, z, p, ref)


@pytest.mark.parametrize("case", ["air_loading", "R_sq", "theta_disc"])
def test_ecos_hand_wired_with_the_options_beyond_the_paper(fmus, case):
    """The same options as one Ecos parameter set (Real and Boolean values)."""
    params, options, dea, rad = _option_case(case)
    ref = _conedea_reference(fmus, params, options)
    values = {f"driver::{k}": v for k, v in DRIVE.items()}
    values |= {f"dea::{k}": v for k, v in dea.items()} | {f"radiator::{k}": v for k, v in rad.items()}
    z, p = _ecos_chain(fmus, values)
    _check_option_run(fmus, z, p, ref)


# ---------------------------------------------------------------------------- the fused speaker FMU
def _fused_reference(fmus):
    from conedea_plant.options import Options

    return _conedea_reference(fmus, default_parameters(), Options(fmus="fused"))


def test_libcosim_runs_the_fused_speaker(fmus, reference):
    """driver -> the fused speaker FMU in libcosim: its start and its pressure are conedea's master's
    (Jacobi, same step), and equal the separate chain's."""
    _libcosim()
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    ref = _fused_reference(fmus)
    ex = CosimExecution.from_step_size(step_size=H_NS)
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[model]), instance_name=name))
           for name, model in (("driver", "ConeDEADriverSine"), ("speaker", "ConeDEASpeaker"))}
    vr = {name: _variables(ex, i) for name, i in idx.items()}
    for name, value in DRIVE.items():
        ex.real_initial_value(idx["driver"], vr["driver"][name], value)
    ex.connect_real_variables(idx["driver"], vr["driver"]["V"], idx["speaker"], vr["speaker"]["V"])
    series = CosimObserver.create_time_series(buffer_size=STEPS + 10)
    ex.add_observer(series)
    for name in ("z_disc", "p"):
        series.start_time_series(idx["speaker"], vr["speaker"][name], CosimVariableType.REAL)
    assert ex.simulate_until(target_time=STEPS * H_NS)
    z, p = (np.array(series.time_series_real_samples(idx["speaker"], vr["speaker"][name], from_step=0,
                                                     sample_count=STEPS + 1)[2]) for name in ("z_disc", "p"))
    assert len(p) >= STEPS
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)
    assert rel_rms(p, ref[1][:len(p)]) < 1e-3
    assert rel_rms(z, ref[0][:len(z)]) < 1e-6
    assert rel_rms(ref[1], reference[1]) < 1e-12  # the fused block is the separate chain


def test_ecos_runs_the_fused_speaker(fmus):
    _ecospy()
    from ecospy import EcosSimulation, EcosSimulationStructure

    ref = _fused_reference(fmus)
    structure = EcosSimulationStructure()
    structure.add_model("driver", str(fmus["ConeDEADriverSine"]))
    structure.add_model("speaker", str(fmus["ConeDEASpeaker"]))
    structure.make_real_connection("driver::V", "speaker::V")
    structure.add_parameter_set("drive", {f"driver::{k}": v for k, v in DRIVE.items()})
    with EcosSimulation(structure=structure, step_size=H) as sim:
        z, p = _ecos_run(sim, "drive", "speaker", "speaker")
    assert z[0] == pytest.approx(z_equilibrium(), rel=1e-9)
    assert rel_rms(p, ref[1]) < 1e-3
