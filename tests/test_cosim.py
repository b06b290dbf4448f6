"""The loudspeaker co-simulation (driver, DEA and radiator FMUs on the generic master) against the
in-process references: the linear frequency response at small amplitude, the periodic solver's THD."""

import numpy as np
import pytest

from conedea.analysis.distortion_cosim import thd_cosim
from conedea.analysis.linear import LinearPlant
from conedea.cosim.master import CoSimulation
from conedea.cosim.speaker import speaker_system
from conedea_plant.options import Options
from conedea.analysis.distortion import thd_periodic
from conedea_plant import ConeDEA
from conedea_plant.distortion import harmonics


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


def _small_signal_error(table1, fmu_dir, f, sample_rate, scheme="gauss-seidel"):
    """Relative amplitude error and phase error [rad] of the co-simulated pressure's fundamental
    against the linear plant's p_hat/dV (Eq. 18 and the exact-delay kernel), Va = 5 V about 1.5 kV."""
    V0, Va = 1500.0, 5.0
    m = int(round(sample_rate / f))
    h = 1 / (f * m)
    system = speaker_system(table1, "sine", {"V0": V0, "Va": Va, "f": f}, Options(rtol=1e-8), fmu_dir=fmu_dir)
    periods = int(np.ceil(0.12 * f))  # the pumping transient (34 Hz, zeta 0.3) decays by e^-8
    res = CoSimulation(system).run(periods * m * h, h, record=[("radiator", "p")], scheme=scheme)
    last = res[-m:]
    hm = harmonics(last["time"], last["radiator.p"], f, count=3)
    H = LinearPlant.at_bias(ConeDEA(table1), V0).spl_curve(np.array([f]), Va).pressure_per_volt[0]
    # V = V0 + Va sin(wt) -> p = |H| Va sin(wt + arg H)
    return hm.amplitudes[0] / (abs(H) * Va) - 1, np.angle(np.exp(1j * (hm.phases[0] - np.angle(H))))


@pytest.mark.parametrize("f", [300.0, 2000.0])
def test_small_signal_cosimulation_matches_the_linear_response(table1, fmu_dir, f):
    """At 48 kHz the amplitude agrees to 0.3 % and the phase to 1 mrad. The voltage V(t_{k+1}) held
    over [t_k, t_{k+1}] advances the motion by half a step, and the DEA's mean acceleration over the
    step (its value at mid-step) is stamped with the step's end: the two half steps cancel, so what
    remains is of second order in the step. At 192 kHz (a quarter of the step) the phase error is at
    least 3.5 times smaller and the amplitude error at least 2.5 times; measured at 300 Hz: amplitude
    -4.5e-4 -> -2.7e-5, phase -4.2e-5 -> -2.2e-6 rad; at 2 kHz -1.7e-3 -> -1.4e-4 and -2.3e-4 ->
    -5.3e-5 rad. (With the end-of-step acceleration the DEA output before, the phase error was of
    first order, ~ w h/2, and the amplitude at 100 Hz half the true one: tests/test_thd_reference.py.)"""
    amp48, ph48 = _small_signal_error(table1, fmu_dir, f, 48000.0)
    assert abs(amp48) < 3e-3 and abs(ph48) < 1e-3
    amp192, ph192 = _small_signal_error(table1, fmu_dir, f, 192000.0)
    assert abs(amp192) < max(abs(amp48) / 2.5, 2e-4)  # 2e-4: the floor of the integrator at rtol 1e-8
    assert abs(ph192) < abs(ph48) / 3.5


def test_jacobi_and_gauss_seidel_converge_to_each_other(table1, fmu_dir):
    """Issue 5: the two schemes differ by O(h) (the held voltage is V(t_k) or V(t_k+1))."""
    f = 1000.0
    gaps = []
    for rate in (48000.0, 192000.0):
        gs = _small_signal_error(table1, fmu_dir, f, rate, "gauss-seidel")
        ja = _small_signal_error(table1, fmu_dir, f, rate, "jacobi")
        gaps.append(abs(gs[1] - ja[1]))
    assert gaps[1] < gaps[0] / 3.5


@pytest.mark.parametrize("f,drive", [(400.0, "sine"), (2000.0, "sqrt")])
def test_cosimulation_and_periodic_solver_agree_on_thd(table1, fmu_dir, f, drive):
    """Issue 6: THD within 1 % relative and SPL within 0.1 dB; the co-simulation runs until its
    harmonics stop changing (steady state detected, not guessed)."""
    cosim = thd_cosim(table1, 1500.0, 600.0, f, drive, fmu_dir=fmu_dir)
    periodic = thd_periodic(table1, 1500.0, 600.0, f, drive)
    assert cosim.thd == pytest.approx(periodic.thd, rel=0.01)
    assert cosim.spl_db == pytest.approx(periodic.spl_db, abs=0.1)
    assert cosim.settings["periods"] > 10


def test_the_build_packs_a_speaker_ssp_that_the_master_runs(table1, fmu_dir, tmp_path):
    """The SSP of the build (SSP 1.0, validated by fmpy's schema reader) runs to the same pressure as
    the system made in Python: the bindings in the SSD carry every parameter."""
    from conedea.cosim.package import pack_speaker_ssp
    from conedea.cosim.ssp import read_ssp

    archive = pack_speaker_ssp(fmu_dir)
    system = read_ssp(archive, tmp_path / "ssp")
    assert [c.name for c in system.components] == ["radiator", "driver", "dea"]
    assert system.components[2].start_values["rho_e"] == 1230.0
    h = 1 / 48000
    a = CoSimulation(system).run(0.005, h, record=[("radiator", "p")])
    b = CoSimulation(speaker_system(table1, "sine", {"V0": 1500.0, "Va": 600.0, "f": 400.0},
                                    fmu_dir=fmu_dir)).run(0.005, h, record=[("radiator", "p")])
    np.testing.assert_array_equal(a["radiator.p"], b["radiator.p"])
    assert np.max(np.abs(a["radiator.p"])) > 0.01


def test_cosimulated_thd_does_not_move_when_its_tolerances_are_halved(table1, fmu_dir):
    """Issue 6: halving the integrator's rtol and the steady-state tolerance changes the THD by less
    than the tolerance budget (1e-3 relative: the co-simulation's own accuracy floor at 48 kHz, see
    docs/accuracy.md)."""
    a = thd_cosim(table1, 1500.0, 600.0, 400.0, "sine", rtol=2e-6, tol=2e-5, fmu_dir=fmu_dir)
    b = thd_cosim(table1, 1500.0, 600.0, 400.0, "sine", rtol=1e-6, tol=1e-5, fmu_dir=fmu_dir)
    assert b.thd == pytest.approx(a.thd, rel=1e-3)
    assert b.spl_db == pytest.approx(a.spl_db, abs=0.01)
