"""Convergence in the number of elements (5 ... 200): the disc position and the eigenfrequencies of the
default speaker settle at the order of the linear elements, observed from successive refinements."""

import numpy as np
import pytest

from conedea_plant import ConeDEA
from conedea_plant.linear import linearize, modes
from conedea_plant.statics import equilibrium

NS = [5, 10, 20, 40, 80, 160]  # doubling, so that orders come from successive differences


def observed_orders(values):
    """p_i = log2(|x_n - x_2n| / |x_2n - x_4n|) for a doubling sequence (no reference needed)."""
    d = np.abs(np.diff(values, axis=0))
    return np.log2(d[:-1] / d[1:])


@pytest.fixture(scope="module")
def refinement(table1):
    z = {0.0: [], 2500.0: []}
    freqs = []
    for n in NS + [200]:
        model = ConeDEA(table1.replace(n=n))
        eq0 = equilibrium(model, 0.0)
        z[0.0].append(eq0.z_disc)
        z[2500.0].append(equilibrium(model, 2500.0, start=eq0).z_disc)
        # the pumping mode and the first three transverse modes, picked by kind (their order in
        # frequency shifts as radial modes are resolved)
        md = modes(linearize(model, 1500.0, start=equilibrium(model, 1500.0, start=eq0)))
        transverse = md.frequencies_hz[[k == "transverse" for k in md.kinds]][:3]
        freqs.append(np.concatenate([[md.frequencies_hz[0]], transverse]))
    return {k: np.array(v) for k, v in z.items()}, np.array(freqs)


def test_disc_position_converges_at_second_order(refinement):
    z, _ = refinement
    for V, values in z.items():
        orders = observed_orders(values[: len(NS)])
        print(f"\nz_disc at {V:g} V [mm]:", np.round(values * 1e3, 6), " observed orders:", np.round(orders, 3))
        assert np.all(np.abs(orders[1:] - 2.0) < 0.15)
        # n = 5 is within 0.1 mm of the converged position (n = 200)
        assert abs(values[0] - values[-1]) < 1e-4


def test_eigenfrequencies_converge_at_second_order(refinement):
    _, freqs = refinement
    orders = observed_orders(freqs[: len(NS)])
    print("\nf [Hz] (pumping, transverse 1-3):")
    for n, f in zip(NS + [200], freqs):
        print(f"  n = {n:3d}:", np.round(f, 2))
    print("  observed orders:\n", np.round(orders, 3))
    assert np.all(np.abs(orders[2:] - 2.0) < 0.2)
    np.testing.assert_allclose(freqs[-2], freqs[-1], rtol=2e-3)  # n = 160 against n = 200
