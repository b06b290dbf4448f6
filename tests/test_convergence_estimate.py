"""Converged answers with an error bar: the observed-order estimate and Richardson extrapolation on
sequences with a known limit, and the estimate against the true error of three model quantities."""

import json
import math
import warnings

import numpy as np
import pytest

from conedea.analysis.convergence import AccuracyWarning, Level, assess, refine
from conedea.cli import main
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.linear import linearize, modes
from conedea_plant.statics import equilibrium


def levels_of(fun, ns):
    return [Level(n, np.atleast_1d(fun(n)), 0.0) for n in ns]


def test_second_order_sequence_is_extrapolated_and_its_error_bounded():
    """v(n) = 1 + 3/n^2 - 5/n^3: the observed order tends to 2, the estimate of the finest value
    covers its true error, and the extrapolation (more accurate) is the answer."""
    fun = lambda n: 1.0 + 3.0 / n**2 - 5.0 / n**3
    res = assess(levels_of(fun, [10, 20, 40, 80, 160]))
    assert res.observed_order == pytest.approx(2.0, abs=0.05)
    assert res.extrapolated and abs(res.value[0] - 1.0) <= res.error_estimate
    plain = assess(levels_of(fun, [10, 20, 40, 80, 160])[:3])
    assert not plain.extrapolated and abs(plain.value[0] - 1.0) <= plain.error_estimate
    assert res.error_estimate < abs(fun(160) - 1.0)  # better than the finest level itself


def test_pre_asymptotic_sequence_gets_the_conservative_factor():
    """An order far from 2 (here the differences shrink by 1.5, order 0.58) is not extrapolated and its
    estimate (factor 3, the observed order) still covers the true error of the finest value."""
    fun = lambda n: 2.0 - n ** -0.585
    res = assess(levels_of(fun, [4, 8, 16]))
    assert not res.extrapolated and res.observed_order == pytest.approx(0.585, abs=0.01)
    assert abs(res.value[0] - 2.0) <= res.error_estimate


def test_refinement_stops_at_the_target_and_warns_at_the_bound():
    calls = []
    fun = lambda n: calls.append(n) or 5.0 * (1 + 1.0 / n**2)
    res = refine(fun, 1e-4, 4, 1024)
    assert res.reached and res.error_estimate <= 1e-4 and abs(res.value[0] / 5.0 - 1) <= res.error_estimate
    assert calls == [4 * 2**k for k in range(len(calls))] and len(calls) >= 3
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = refine(lambda n: 5.0 * (1 + 1.0 / n**2 + 3.0 / n**3), 1e-12, 4, 32)
    assert not res.reached and any(issubclass(w.category, AccuracyWarning) for w in caught)


def run_json(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def richardson(fine, finer):
    return finer + (finer - fine) / 3.0


def test_estimate_covers_the_true_error_of_the_disc_position(capsys):
    res = run_json(capsys, "static", "--voltage", "2500", "--accuracy", "1e-4")
    p = default_parameters()
    z = [equilibrium(ConeDEA(p.replace(n=n)), 2500.0).z_disc for n in (1280, 2560)]
    truth = richardson(*z)
    assert abs(z[1] - z[0]) / abs(truth) < 1e-6  # the reference is converged far beyond the target
    assert abs(res["z_disc_m"] / truth - 1) <= res["error_estimate"] <= 1e-4


def test_estimate_covers_the_true_error_of_the_eigenfrequencies(capsys):
    res = run_json(capsys, "modes", "--bias", "1500", "--accuracy", "1e-3")
    p = default_parameters()
    f = [modes(linearize(ConeDEA(p.replace(n=n)), 1500.0), count=8).frequencies_hz for n in (2560, 5120)]
    truth = richardson(*f)
    assert np.max(np.abs(f[1] / truth - 1)) < 1e-5
    err = np.max(np.abs(np.array(res["frequencies_hz"][:8]) / truth - 1))
    assert err <= res["error_estimate"] <= 1e-3


@pytest.mark.slow
def test_estimate_covers_the_true_error_of_the_thd_at_2_khz(capsys):
    """THD at 2 kHz (pre-asymptotic below n = 80): 1 % asked; the reference is the Richardson
    extrapolation of n = 320 and 640 (their observed order is 2.01, tests/test_periodic_banded.py)."""
    res = run_json(capsys, "thd", "--frequency", "2000", "--accuracy", "1e-2")
    from conedea.analysis.distortion import thd_periodic

    t = [thd_periodic(default_parameters().replace(n=n), 1500, 600, 2000.0).thd for n in (320, 640)]
    truth = richardson(*t)
    assert abs(t[1] / truth - 1) < 1e-3
    assert abs(res["thd"] / truth - 1) <= res["error_estimate"] <= 1e-2
    assert math.isfinite(res["accuracy"]["observed_order"])
