"""THD points and sweeps through the command line and the sweep runner: JSON, resuming, parallel
processes and a local Dask cluster; the pre-distorted drive against the square root."""

import json

import numpy as np
import pytest

from conedea.cli import main
from conedea.analysis.distortion import ThdError, run_sweep, thd_periodic, thd_voltage_part, voltage_part
from conedea_plant import ConeDEA
from conedea_plant.periodic import periodic_steady_state
from conedea_plant.drives.predistorted import predistorted_drive, swept_volume


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_thd_command_json(capsys, table1):
    code, out, err = run(capsys, "thd", "--bias", "1500", "--amplitude", "600", "--frequency", "400",
                         "--drive", "sqrt", "--json")
    assert code == 0
    res = json.loads(out)
    assert {"thd", "harmonics_pa", "spl_db"} <= set(res) and len(res["harmonics_pa"]) == 10
    p = np.array(res["harmonics_pa"])
    assert res["thd"] == pytest.approx(np.sqrt(np.sum(p[1:] ** 2)) / p[0], rel=1e-12)
    assert res["spl_db"] == pytest.approx(20 * np.log10(p[0] / np.sqrt(2) / 20e-6), rel=1e-12)
    direct = thd_periodic(table1, 1500.0, 600.0, 400.0, "sqrt")
    assert res["thd"] == pytest.approx(direct.thd, rel=1e-12)


def test_the_paper_statements_on_thd(table1):
    """Sect. 4.3: sine THD 10-40 % at 400 Hz and 2-10 % at 2 kHz (V0 = 1.5 kV, Va from 200 V to 1 kV,
    here 600 V); the square root roughly halves it at 400 Hz and quarters it at 2 kHz. A check, not
    a fit: nothing is tuned."""
    s400, q400 = (thd_periodic(table1, 1500, 600, 400, d).thd for d in ("sine", "sqrt"))
    s2k, q2k = (thd_periodic(table1, 1500, 600, 2000, d).thd for d in ("sine", "sqrt"))
    assert 0.10 <= s400 <= 0.40 and 0.02 <= s2k <= 0.10
    assert 1.5 < s400 / q400 < 3.0 and 3.0 < s2k / q2k < 6.0


def test_distortion_by_cause_adds_up_at_small_amplitude(table1, model5):
    """To first order in Va the second harmonic of the sine drive is the sum (as complex amplitudes)
    of the quadratic voltage term's, from the linear plant under the exact load (V^2/2) dC/dq, and
    the mechanics', from the square-rooted drive (the same fundamental load, a pure tone). The
    square-rooted drive has no voltage part."""
    f, Va = 700.0, 20.0
    def complex_harmonics(drive):
        volts = {"sine": lambda t: 1500 + Va * np.sin(2 * np.pi * f * t),
                 "sqrt": lambda t: np.sqrt(1500**2 + Va**2 + 2 * 1500 * Va * np.sin(2 * np.pi * f * t))}[drive]
        h = periodic_steady_state(model5, volts, f, 8).pressure_harmonics()
        return h.amplitudes * np.exp(1j * h.phases)
    sine, sqrt = complex_harmonics("sine"), complex_harmonics("sqrt")
    v = voltage_part(table1, 1500, Va, f, "sine")
    voltage = v.amplitudes * np.exp(1j * v.phases)
    assert voltage[0] == pytest.approx(sine[0], rel=2e-2)  # the fundamental: linear response
    assert sine[1] == pytest.approx(sqrt[1] + voltage[1], rel=0.05)  # first-order superposition
    assert abs(voltage[1]) > 0.2 * abs(sine[1]) and abs(sqrt[1]) > 0.2 * abs(sine[1])  # both matter here
    assert thd_voltage_part(table1, 1500, Va, f, "sqrt") < 1e-9


def test_swept_volume_of_a_straight_cone_is_the_frustum(model5):
    z = 0.01
    p = model5.params
    assert swept_volume(model5, model5.cone_state(z)) == pytest.approx(
        np.pi * z * (p.r_o**2 + p.r_o * p.r_i + p.r_i**2) / 3, rel=1e-13)


def test_predistortion_beats_the_square_root_below_the_first_membrane_mode(model5):
    f = 150.0  # the first membrane mode is at 520 Hz
    drive = predistorted_drive(model5, 1500.0, 600.0, f)
    t = np.linspace(0, 1 / f, 200, endpoint=False)
    v = drive(t)
    assert v.max() == pytest.approx(2100.0, rel=1e-6) and v.min() == pytest.approx(900.0, rel=1e-6)  # same peaks
    pre = periodic_steady_state(model5, drive, f, 12).pressure_harmonics().thd
    sq = thd_periodic(model5.params, 1500, 600, f, "sqrt", 12).thd
    assert pre < 0.7 * sq


def test_bad_drive_settings(capsys):
    code, out, err = run(capsys, "thd", "--drive", "sqrt", "--bias", "500", "--amplitude", "600")
    assert code == 2 and "Va = 600 V exceeds V0 = 500 V" in err
    code, out, err = run(capsys, "thd-sweep", "--drives", "sine,square", "--points", "2")
    assert code == 2 and "unknown drive(s) square" in err


def test_sweep_writes_points_and_resumes(table1, tmp_path):
    freqs = [300.0, 900.0, 2500.0]
    out = tmp_path / "sweep"
    first = run_sweep(table1, 1500, 400, freqs, ["sine", "sqrt"], out, harmonics_count=8, workers=2)
    lines = (out / "points.jsonl").read_text().splitlines()
    assert len(lines) == 6 and len(first) == 6
    # an interrupted sweep: the last point lost, a half-written line left behind
    (out / "points.jsonl").write_text("\n".join(lines[:-1]) + '\n{"drive": "sine", "freq')
    calls = []
    again = run_sweep(table1, 1500, 400, freqs, ["sine", "sqrt"], out, harmonics_count=8, workers=1,
                      progress=lambda done, total: calls.append(done))
    assert calls[0] == 5 and calls[-1] == 6  # five kept, one computed
    for a, b in zip(first, again):
        assert a["thd"] == pytest.approx(b["thd"], rel=1e-12)
    with pytest.raises(ThdError, match="other settings"):
        run_sweep(table1, 1500, 500, freqs, ["sine"], out)


def test_sweep_on_a_local_dask_cluster(table1, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        points = run_sweep(table1, 1500, 400, [500.0, 1500.0], ["sine"], tmp_path / "dask", harmonics_count=8,
                           dask_address=cluster.scheduler_address)
    serial = run_sweep(table1, 1500, 400, [500.0, 1500.0], ["sine"], tmp_path / "serial", harmonics_count=8,
                       workers=1)
    assert [p["thd"] for p in points] == pytest.approx([p["thd"] for p in serial], rel=1e-12)


def test_sweep_command_plot_and_json(capsys, tmp_path):
    png = tmp_path / "fig7.png"
    code, out, err = run(capsys, "thd-sweep", "--fmin", "400", "--fmax", "2000", "--points", "3", "--harmonics", "8",
                         "--out", str(tmp_path / "s"), "--workers", "1", "--plot", str(png), "--json")
    res = json.loads(out)
    assert code == 0 and png.exists()
    assert len(res["frequency_hz"]) == 3 and set(res["curves"]) == {"sine", "sqrt"}
    assert np.all(np.array(res["curves"]["sqrt"]["thd"]) < np.array(res["curves"]["sine"]["thd"]))
