"""Eigenmodes at large n: the shift-invert Lanczos solve against the dense one, the Sturm count of
modes below a frequency, convergence at n = 5000, and the refusal of requests that would not fit."""

from dataclasses import replace

import numpy as np
import pytest

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.linear import ModesError, linearize, modes, modes_below

V0 = 1500.0


def lin_of(n, V=V0):
    return linearize(ConeDEA(replace(default_parameters(), n=n)), V)


@pytest.fixture(scope="module")
def lin200():
    return lin_of(200)


@pytest.mark.parametrize("request_", [{"count": 20}, {"fmax": 3000.0}, {"fmax": 20000.0}, {"count": 5, "fmax": 20000.0}])
def test_sparse_modes_equal_the_dense_ones(lin200, request_):
    sparse = modes(lin200, method="sparse", **request_)
    dense = modes(lin200, method="dense", **request_)
    assert sparse.frequencies_hz.size == dense.frequencies_hz.size > 0
    np.testing.assert_allclose(sparse.frequencies_hz, dense.frequencies_hz, rtol=1e-8)
    np.testing.assert_allclose(sparse.shapes, dense.shapes, rtol=0, atol=1e-6 * np.abs(dense.shapes).max())
    assert sparse.kinds == dense.kinds
    np.testing.assert_allclose(sparse.disc_energy_fraction, dense.disc_energy_fraction, atol=1e-9)
    if "fmax" in request_:
        assert dense.frequencies_hz.max() < request_["fmax"]
        every = modes(lin200, method="dense")
        assert dense.frequencies_hz.size == min(request_.get("count", 10**9), int(np.sum(every.frequencies_hz < request_["fmax"])))


def test_sturm_count_equals_the_number_of_dense_eigenvalues_below():
    lin = lin_of(50)
    every = modes(lin, method="dense").frequencies_hz
    for f in (10.0, 100.0, 1000.0, 5000.0, 1e5, 1e7):
        assert modes_below(lin, f) == int(np.sum(every < f))


def test_5000_elements_converge_at_second_order():
    """n = 1250, 2500, 5000 with --fmax 3000 (9 modes each, up to 2.5 kHz): each frequency's change
    falls by 4 when n doubles (observed order 2 within 0.1, modes 2-9; the pumping mode changes by
    less than 1e-9 relative)."""
    f = [modes(lin_of(n), fmax=3000.0).frequencies_hz for n in (1250, 2500, 5000)]
    assert f[0].size == f[1].size == f[2].size == 9
    d1, d2 = f[1] - f[0], f[2] - f[1]
    orders = np.log2(d1[1:] / d2[1:])
    assert np.all(np.abs(orders - 2.0) < 0.1), orders
    assert abs(f[2][0] / f[1][0] - 1) < 1e-9


def test_requests_that_would_not_fit_are_refused():
    lin = lin_of(5000)
    with pytest.raises(ModesError, match=r"N = 9999 coordinates needs 2.4 GB, more than the bound"):
        modes(lin)
    with pytest.raises(ModesError, match="more than the bound"):
        modes(lin, count=9000)
    with pytest.raises(ModesError, match="fmax = -1.0 Hz"):
        modes(lin, fmax=-1.0)
    with pytest.raises(ModesError, match="method 'qr'"):
        modes(lin, count=2, method="qr")


def test_cli_modes_at_large_n(capsys):
    """``conedea modes`` reports the first 20 modes by default, every mode below --fmax with it, and
    refuses with one line (status 2) what would not fit in memory."""
    import json

    from conedea.cli import main

    assert main(["modes", "--elements", "400", "--bias", "1500", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert len(res["frequencies_hz"]) == 20 and len(res["shapes"][0]) == 799
    assert main(["modes", "--elements", "400", "--bias", "1500", "--fmax", "3000", "--json"]) == 0
    f = json.loads(capsys.readouterr().out)["frequencies_hz"]
    assert len(f) == 9 and max(f) < 3000
    np.testing.assert_allclose(f, res["frequencies_hz"][:9], rtol=1e-9)
    assert main(["modes", "--elements", "5000", "--count", "9999"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "more than the bound of 2 GB" in err
