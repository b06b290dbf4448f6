"""Designer tools (issue 16): sensitivities against exact scaling laws and a second formulation,
fits that recover known parameters within their error bars, design optimisation that improves its
objective within its constraints, and Monte Carlo studies reproducible from their seed."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conedea.cli import main
from conedea.design.fit import fit, model_level
from conedea.design.measurement import Measurement, read_measurement, write_rew
from conedea.design.optimise import _objective_gradient, _objective_value, constraint_values, design
from conedea.design.quantities import DesignError, QuantitySpec, evaluate
from conedea.design.sensitivity import sensitivities
from conedea.design.study import draw, parse_tolerances, run_study
from conedea_plant import default_parameters

P = default_parameters()
LN10 = math.log(10.0)
STIFFNESS = ["C10", "C20", "C30", "k_e", "epsilon"]  # every term of the potential (Eqs. 2, 5, 10)


def test_direct_sensitivities_agree_with_central_differences():
    # two formulations: implicit function theorem + Hellmann-Feynman against finite differences of
    # whole solves; the difference is the O(h^2) = 1e-8 truncation of the central differences
    names = ["t0", "lambda_p", "C10", "k_e", "l_e", "r_i"]
    for q in ("z_disc", "modes"):
        spec = QuantitySpec(q, count=5)
        a = sensitivities(P, spec, names, "direct")
        b = sensitivities(P, spec, names, "central")
        for k in names:
            scale = np.max(np.abs(b.derivatives[k]))
            assert np.max(np.abs(a.derivatives[k] - b.derivatives[k])) < 1e-5 * scale, (q, k)


def test_sensitivities_obey_the_scaling_laws():
    # Pi = U_m + spring - V^2 C / 2 is linear in (C10, C20, C30, k_e, epsilon): scaling all of them by s
    # leaves the equilibrium where it is and scales K by s, so f scales as sqrt(s) (Euler's theorem
    # for homogeneous functions: the sensitivities sum to 0 and to f/2)
    z = sensitivities(P, QuantitySpec("z_disc"), STIFFNESS, "direct")
    assert abs(sum(z.derivatives[k][0] for k in STIFFNESS)) < 1e-9 * max(abs(z.derivatives[k][0]) for k in STIFFNESS)
    md = sensitivities(P, QuantitySpec("modes", count=6), STIFFNESS + ["M_e", "rho_e"], "direct")
    f = md.values
    np.testing.assert_allclose(sum(md.derivatives[k] for k in STIFFNESS), f / 2, rtol=1e-6)
    # every mass scaled by s (the disc and the membrane): f scales as 1/sqrt(s)
    np.testing.assert_allclose(md.derivatives["M_e"] + md.derivatives["rho_e"], -f / 2, rtol=1e-6)


def test_spl_sensitivity_to_air_density_is_exact():
    # p is proportional to rho0 (Eq. 11) and nothing else depends on it: dSPL/d ln rho0 = 20/ln 10 dB
    spec = QuantitySpec("spl", frequencies=tuple(np.geomspace(50, 2500, 30).tolist()))
    s = sensitivities(P, spec, ["rho0", "M_e"])
    np.testing.assert_allclose(s.derivatives["rho0"], 20 / LN10, rtol=1e-7)
    assert np.all(np.isfinite(s.derivatives["M_e"]))


def test_central_differences_converge_at_second_order(monkeypatch):
    import conedea.design.sensitivity as sens

    spec = QuantitySpec("spl", frequencies=(300.0, 700.0))
    exact = sensitivities(P, spec, ["t0"]).derivatives["t0"]  # h = 1e-4 as the reference
    errors = []
    for h in (0.08, 0.04):
        monkeypatch.setitem(sens.STEP, "spl", h)
        errors.append(np.max(np.abs(sensitivities(P, spec, ["t0"]).derivatives["t0"] - exact)))
    order = math.log2(errors[0] / errors[1])
    assert 1.8 < order < 2.2, order


def test_sensitivity_refusals_name_the_problem():
    with pytest.raises(DesignError, match="direct method applies"):
        sensitivities(P, QuantitySpec("spl", frequencies=(100.0,)), ["t0"], "direct")
    with pytest.raises(DesignError, match="integer"):
        sensitivities(P, QuantitySpec("z_disc"), ["n"])
    with pytest.raises(DesignError, match="logarithm"):
        sensitivities(P.replace(C20=0.0), QuantitySpec("z_disc"), ["C20"])


def _synthetic(true, kind="spl", noise=0.3, seed=1):
    f = np.geomspace(50, 3000, 120)
    level, phase = model_level(true, kind, f, 1500.0, 200.0)
    noisy = level + np.random.default_rng(seed).normal(0, noise, f.size)
    value = noisy if kind == "spl" else 10 ** (noisy / 20)
    return Measurement(f, value, np.degrees(phase), "synthetic")


@pytest.mark.parametrize("kind, names", [("spl", ["t0", "k_e"]), ("admittance", ["t0", "epsilon"])])
def test_fit_recovers_known_parameters_within_its_error_bars(kind, names):
    factors = {"t0": 1.15, "k_e": 0.85, "epsilon": 1.1}
    true = P.replace(**{k: getattr(P, k) * factors[k] for k in names})
    res = fit(P, _synthetic(true, kind), names, kind=kind)
    for k in names:
        err = getattr(res.fitted, k) - getattr(true, k)
        assert abs(err) < 3.5 * res.standard_errors[k], (k, err, res.standard_errors[k])
        lo, hi = res.intervals_95[k]
        assert lo < getattr(res.fitted, k) < hi
    assert 0.2 < res.rms_residual_db < 0.4  # the 0.3 dB noise, no systematic misfit


def test_fit_error_bars_shrink_with_the_noise():
    true = P.replace(t0=P.t0 * 1.1)
    loud, quiet = (fit(P, _synthetic(true, noise=s), ["t0"], starts=1).standard_errors["t0"] for s in (0.4, 0.1))
    assert 3.0 < loud / quiet < 5.0  # proportional to the noise (4x)


def test_measurement_readers(tmp_path):
    f = np.geomspace(20, 2000, 8)
    write_rew(tmp_path / "m.txt", f, 60 + 0 * f, 10 + 0 * f)
    m = read_measurement(tmp_path / "m.txt")
    np.testing.assert_allclose(m.frequency_hz, f, rtol=1e-6)
    np.testing.assert_allclose(m.phase_deg, 10.0)
    csv = tmp_path / "m.csv"
    csv.write_text("Phase [deg],Frequency [Hz],SPL [dB]\n" + "".join(f"{5},{x},{70 + i}\n" for i, x in enumerate(f[::-1])))
    m = read_measurement(csv)
    assert np.all(np.diff(m.frequency_hz) > 0) and m.value[0] == 77 and m.phase_deg[0] == 5
    for text, match in [("freq,spl\n1,2\n", "at least 3"), ("a,b\n1,2\n2,3\n3,4\n", "no frequency column"),
                        ("1 2\n2 3\nhello\n3 4\n", "line 3"), ("1 2\n1 3\n3 4\n", "twice"), ("0 2\n1 3\n3 4\n", "> 0 Hz")]:
        bad = tmp_path / "bad.txt"
        bad.write_text(text)
        with pytest.raises(DesignError, match=match):
            read_measurement(bad)
    bad.write_bytes(b"\xff\xfe1 2\n")
    with pytest.raises(DesignError, match="not UTF-8"):
        read_measurement(bad)


def test_design_objective_gradient_matches_finite_differences():
    spec = QuantitySpec("spl", frequencies=tuple(np.geomspace(100, 3000, 40).tolist()))
    names = ["k_e", "M_e"]
    sens = sensitivities(P, spec, names)
    d = np.array([sens.derivatives[k] for k in names])
    h = 1e-4
    for objective in ("flat-spl", "max-spl"):
        g = _objective_gradient(objective, sens.values, d)
        for j, k in enumerate(names):
            up = _objective_value(objective, evaluate(P.replace(**{k: getattr(P, k) * math.exp(h)}), spec))
            down = _objective_value(objective, evaluate(P.replace(**{k: getattr(P, k) * math.exp(-h)}), spec))
            assert abs(g[j] - (up - down) / (2 * h)) < 1e-5 * max(1.0, abs(g[j])), (objective, k)


def test_design_improves_its_objective_and_keeps_the_constraints():
    res = design(P, "flat-spl", ["k_e", "M_e"], 100.0, 3000.0, points=40)
    assert res.objective_after < res.objective_before - 0.5  # dB of standard deviation
    assert min(res.constraints.values()) >= -1e-6
    assert all(P.k_e / 5 - 1e-9 <= res.after.k_e <= 5 * P.k_e + 1e-9 for _ in [0])
    # a start beyond the limit point (4116 V) is refused with one line naming the voltage
    with pytest.raises(DesignError, match="4500 V"):
        design(P, "max-spl", ["k_e"], 100.0, 3000.0, bias=4000.0, amplitude=500.0)


def test_constraints_see_the_loss_of_tension():
    ok = constraint_values(P, 3000.0)
    assert ok["tension"] > 0 and ok["stability"] > 0
    beyond = constraint_values(P, 4300.0)  # past the 4115.7 V limit of Table 1
    assert min(beyond.values()) < 0


def test_study_is_reproducible_from_its_seed_serially_in_processes_and_on_dask():
    spec = QuantitySpec("z_disc")
    tol = parse_tolerances("t0=5%,k_e=40:60")
    serial = run_study(P, spec, tol, 24, seed=7, workers=1)
    pooled = run_study(P, spec, tol, 24, seed=7, workers=2)
    np.testing.assert_array_equal(serial.values, pooled.values)
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, processes=False, dashboard_address=None) as cluster:
        on_dask = run_study(P, spec, tol, 24, seed=7, dask_address=cluster.scheduler_address)
    np.testing.assert_array_equal(serial.values, on_dask.values)
    other = run_study(P, spec, tol, 24, seed=8, workers=1)
    assert not np.array_equal(serial.values, other.values)
    # the draws themselves: normal with 5 % and uniform on 40..60
    rows = draw(P, tol, 4000, seed=1)
    t0 = np.array([r["t0"] for r in rows]) / P.t0 - 1
    k = np.array([r["k_e"] for r in rows])
    assert abs(t0.std() - 0.05) < 0.003 and 40 <= k.min() and k.max() <= 60 and abs(k.mean() - 50) < 0.5


def test_study_statistics_and_a_parameter_without_effect():
    # rho0 does not enter the statics: every sample has the nominal z_disc, the spread is zero
    res = run_study(P, QuantitySpec("z_disc"), parse_tolerances("rho0=1.0:1.4"), 10, workers=1)
    st = res.statistics()
    assert st["std"][0] == pytest.approx(0.0, abs=1e-15)
    assert st["mean"][0] == pytest.approx(res.nominal[0], rel=1e-9)


def test_study_resumes_after_an_interruption(tmp_path):
    spec = QuantitySpec("z_disc")
    tol = parse_tolerances("t0=3%")
    full = run_study(P, spec, tol, 12, seed=2, out=tmp_path, workers=1)
    lines = (tmp_path / "samples.jsonl").read_text().splitlines()
    (tmp_path / "samples.jsonl").write_text("\n".join(lines[:5]) + "\n" + lines[5][:17])  # cut mid-line
    seen = []
    again = run_study(P, spec, tol, 12, seed=2, out=tmp_path, workers=1, progress=lambda d, t: seen.append(d))
    np.testing.assert_array_equal(full.values, again.values)
    assert seen[0] == 5  # five samples kept, the cut one and the rest computed again
    assert all(json.loads(line) for line in (tmp_path / "samples.jsonl").read_text().splitlines())
    with pytest.raises(DesignError, match="other settings"):
        run_study(P, spec, tol, 13, seed=2, out=tmp_path, workers=1)


def test_tolerance_parsing_refuses_bad_entries():
    for text, match in [("t0", "NAME=P%"), ("t0=0%", "> 0 %"), ("k_e=5:1", "LO < HI"), ("t0=x%", "numbers"), ("", "no tolerance")]:
        with pytest.raises(DesignError, match=match):
            parse_tolerances(text)


def test_commands_end_to_end(tmp_path, capsys):
    true = P.replace(t0=P.t0 * 1.1)
    m = _synthetic(true)
    write_rew(tmp_path / "meas.txt", m.frequency_hz, m.value, m.phase_deg)
    fitted = tmp_path / "fitted.toml"
    assert main(["fit", str(tmp_path / "meas.txt"), "--vary", "t0", "--out", str(fitted), "--plot",
                 str(tmp_path / "fit.png"), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert abs(res["parameters"]["t0"] / true.t0 - 1) < 0.01 and (tmp_path / "fit.png").stat().st_size > 10_000
    from conedea_plant import load_parameters

    assert load_parameters(fitted).t0 == pytest.approx(res["parameters"]["t0"], rel=1e-15)
    assert main(["sensitivity", "--quantity", "modes", "--wrt", "t0,k_e", "--json", "--plot", str(tmp_path / "s.png")]) == 0
    res = json.loads(capsys.readouterr().out)
    assert len(res["sensitivities"]["t0"]) == 9 and res["method"] == "direct"
    assert main(["study", "--samples", "3", "--vary", "t0=2%", "--quantity", "z_disc", "--json", "--workers", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["succeeded"] == 3
    for argv in (["sensitivity", "--wrt", "nope"], ["fit", str(tmp_path / "missing.txt"), "--vary", "t0"],
                 ["design", "--objective", "flat-spl", "--vary", "k_e", "--bounds", "k_e=9:1"],
                 ["study", "--samples", "2", "--vary", "t0=200%"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("conedea: error:"), err
