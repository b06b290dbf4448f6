"""Intermodulation distortion under the two-tone drive (IEC 60268-5 modulation distortion): the
periodic solver over the common period against the co-simulation of the two-tone driver FMU, the
orders of d2 and d3 as the amplitude goes to zero, the series' convergence, and the refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conedea.analysis.intermodulation import imd_cosim, imd_periodic
from conedea.cli import main

# f2/f1 = 5/2: common period 1/200 Hz, side-bands at 200, 600, 1400 and 1800 Hz (harmonics 1, 3, 7, 9
# of 200 Hz: none a harmonic of f1); a short series (15 harmonics) keeps the tests quick
F1, F2 = 400.0, 1000.0


def test_small_amplitude_orders(table1):
    """As Va -> 0 the side-bands f2 +- f1 come from products of the two tones (second order in Va,
    over P(f2) ~ Va: d2 ~ Va) and f2 +- 2 f1 from third-order products (d3 ~ Va^2): the observed
    log2 slopes over doublings of Va are 1 and 2 (to 0.01: the next terms are O(Va^2) smaller,
    measured within 1e-4 of 1 and 2 over 10 -> 20 -> 40 V, tests/benchmarks/imd_agreement.py)."""
    points = [imd_periodic(table1, 1500.0, va, F1, F2) for va in (10.0, 20.0, 40.0)]
    for a, b in zip(points, points[1:]):
        assert np.log2(b.d2 / a.d2) == pytest.approx(1.0, abs=0.01)
        assert np.log2(b.d3 / a.d3) == pytest.approx(2.0, abs=0.01)
    assert points[-1].imd == pytest.approx(points[-1].d2 + points[-1].d3, rel=1e-12)


@pytest.fixture(scope="module")
def periodic_300(table1):
    return imd_periodic(table1, 1500.0, 300.0, F1, F2)


def test_the_series_is_long_enough(table1, periodic_300):
    """Half as many harmonics again change the IMD by less than 1e-4 relative."""
    a = periodic_300
    b = imd_periodic(table1, 1500.0, 300.0, F1, F2, harmonics_count=int(1.5 * a.settings["harmonics"]))
    assert b.imd == pytest.approx(a.imd, rel=1e-4)
    assert a.settings["common_frequency_hz"] == 200.0 and a.settings["harmonics"] == 15


def test_cosimulation_and_periodic_solver_agree_on_imd(table1, fmus, periodic_300):
    """The co-simulation of the two-tone driver FMU with the DEA and radiator FMUs (48 kHz, run
    until the side-bands stop changing) against the harmonic balance: IMD within 3 %."""
    fmu_dir = next(iter(fmus.values())).parent
    cosim = imd_cosim(table1, 1500.0, 300.0, F1, F2, fmu_dir=fmu_dir)
    periodic = periodic_300
    assert cosim.imd == pytest.approx(periodic.imd, rel=0.03)
    assert cosim.tones_pa["f2"] == pytest.approx(periodic.tones_pa["f2"], rel=0.03)
    assert cosim.settings["periods"] > 10


def test_imd_command_json_and_plot(capsys, tmp_path):
    code = main(["imd", "--bias", "1500", "--amplitude", "100", "--f1", "400", "--f2", "1000", "--json",
                 "--plot", str(tmp_path / "imd.png")])
    res = json.loads(capsys.readouterr().out)
    assert code == 0 and res["method"] == "periodic" and (tmp_path / "imd.png").stat().st_size > 0
    assert set(res["sidebands_pa"]) == {"f2-2f1", "f2-f1", "f2+f1", "f2+2f1"}
    side = res["sidebands_pa"]
    assert res["imd"] == pytest.approx(sum(side.values()) / res["tones_pa"]["f2"], rel=1e-12)


@pytest.mark.parametrize("argv,fragment", [
    (["--f2", str(250 * 2 ** 0.5 * 3)], "is not a fraction p/q with q <= 16: the tones have no common period"),
    (["--f2", "2000"], "f2 / f1 = 8 is an integer: the side-bands f2 +- k f1 fall on harmonics of f1"),
    (["--f2", "400"], "f2 = 400.0 Hz violates f2 > 2 f1 = 500 Hz"),
    (["--f2", "200"], "f1 = 250.0 Hz violates f1 < f2 = 200.0 Hz"),
    (["--ratio", "0"], "ratio = 0.0 violates ratio > 0"),
    (["--bias", "0"], "bias = 0.0 V violates bias > 0 (the IMD needs the tone f2)"),
])
def test_bad_two_tone_settings_are_refused_in_one_line(capsys, argv, fragment):
    code = main(["imd", "--f1", "250", "--f2", "2125", *argv])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and err.count("\n") == 1, err
