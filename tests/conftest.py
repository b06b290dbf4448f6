"""Shared helpers of the test suite: finite differences and random admissible configurations."""

import numpy as np
import pytest

from conedea_plant import ConeDEA, default_parameters


def fd_derivative(fun, x, step):
    """Fourth-order central difference of ``fun`` (scalar or vector valued) at ``x``: columns d/dx_i.

    Truncation error O(step^4), round-off O(eps |f| / step): with step ~ 1e-6 of the scale of x the
    result is good to about 1e-9 relative, an independent reference for analytic derivatives.
    """
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = step
        cols.append((-np.asarray(fun(x + 2 * e)) + 8 * np.asarray(fun(x + e))
                     - 8 * np.asarray(fun(x - e)) + np.asarray(fun(x - 2 * e))) / (12 * step))
    return np.stack(cols, axis=-1)


def random_configuration(model, rng, z_disc=0.012, noise=0.15):
    """A straight cone with the disc at ``z_disc`` and every free coordinate perturbed at random by
    ``noise`` times the element length: non-symmetric, but no element folded over."""
    q = model.cone_state(z_disc)
    h = (model.params.r_o - model.params.r_i) / model.n
    q = q + noise * h * rng.uniform(-1.0, 1.0, model.N)
    assert model.geometry_problem(q) is None
    return q


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def table1():
    return default_parameters()


@pytest.fixture(scope="session")
def model5(table1):
    return ConeDEA(table1)
