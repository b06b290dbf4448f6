"""The block-banded harmonic balance: against the dense reference, its memory, and its convergence
in the number of elements (observed orders of the THD)."""

import tracemalloc
from dataclasses import replace

import numpy as np
import pytest

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.periodic import PeriodicError, collocation, periodic_steady_state
from conedea_plant.periodic_newton import LINEAR_SOLVERS
from conedea_plant.statics import equilibrium

V0, VA = 1500.0, 600.0


def sine(f):
    return lambda t: V0 + VA * np.sin(2 * np.pi * f * t)


def model_of(n):
    return ConeDEA(replace(default_parameters(), n=n))


@pytest.mark.parametrize("n", [5, 13, 40])
def test_banded_residual_and_newton_step_equal_the_dense_ones(n):
    """At a state off the solution (the static shape plus random harmonics of 2 % of an element's
    length), the compiled
    collocated residual and the banded Newton step agree with the dense reference assembled time by
    time from ConeDEA.generalized_force / force_jacobians (np.linalg.solve), to 1e-10."""
    model, f, H = model_of(n), 2000.0, 8
    rng = np.random.default_rng(n)
    C = np.zeros((2 * H + 1, model.N))
    C[0] = equilibrium(model, V0).q
    C[1:] = 0.02 * (0.0195 / n) * rng.standard_normal((2 * H, model.N)) / np.arange(1, 2 * H + 1)[:, None]
    results = {}
    for solver in LINEAR_SOLVERS:
        colloc, t = collocation(model, f, H, 4 * H, 0.05, solver)
        volts = sine(f)(t)
        R = colloc.residual(C, volts)
        results[solver] = R, colloc.newton_step(C, volts, R)
    (Rb, Sb), (Rd, Sd) = results["banded"], results["dense"]
    np.testing.assert_allclose(Rb, Rd, rtol=0, atol=1e-10 * np.abs(Rd).max())
    np.testing.assert_allclose(Sb, Sd, rtol=0, atol=1e-10 * np.abs(Sd).max())


@pytest.mark.parametrize("f", [400.0, 2000.0])
def test_banded_steady_state_equals_the_dense_one(f):
    model = model_of(5)
    a = periodic_steady_state(model, sine(f), f, linear_solver="banded")
    b = periodic_steady_state(model, sine(f), f, linear_solver="dense")
    scale = np.abs(b.coefficients[1:]).max()
    np.testing.assert_allclose(a.coefficients, b.coefficients, rtol=0, atol=1e-10 * scale)
    assert a.pressure_harmonics().thd == pytest.approx(b.pressure_harmonics().thd, rel=1e-10)


def test_unknown_linear_solver_is_refused():
    with pytest.raises(PeriodicError, match="linear solver 'lu'"):
        periodic_steady_state(model_of(3), sine(400.0), 400.0, linear_solver="lu")


def test_memory_of_a_point_at_200_elements_is_bounded():
    """One THD point at n = 200 (16 harmonics): the dense Newton matrix alone would take
    ((2H+1) N)^2 * 8 B = 1.39 GB; the banded solve and the pressure stay below 250 MB (traced)."""
    model = model_of(200)
    f = 2000.0
    K, N = 33, model.N
    assert (K * N) ** 2 * 8 > 1.3e9
    tracemalloc.start()
    try:
        sol = periodic_steady_state(model, sine(f), f)
        thd = sol.pressure_harmonics().thd
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 250e6, f"peak {peak / 1e6:.0f} MB"
    assert 0.085 < thd < 0.09


def observed_orders(values):
    d = np.diff(values)
    return np.log2(d[:-1] / d[1:])


def test_thd_converges_at_second_order_in_the_elements_at_400_hz():
    """Halving the element length (n = 20, 40, 80, 160) divides the THD's change by 4: the observed
    order is 2 (the second-order elements), within 0.05."""
    f = 400.0
    thd = [periodic_steady_state(model_of(n), sine(f), f, 12).pressure_harmonics().thd for n in (20, 40, 80, 160)]
    orders = observed_orders(thd)
    assert np.all(np.abs(orders - 2.0) < 0.05), orders


def test_thd_converges_at_second_order_in_the_elements_at_2_khz():
    """At 2 kHz the THD (set by the response at 4 kHz) is pre-asymptotic below n = 80, then second
    order: over n = 40, 80, 160, 320 the observed orders rise towards 2, the last within 0.1; the
    THD grows monotonically from n = 40 (by 8 % to n = 320)."""
    f = 2000.0
    thd = np.array([periodic_steady_state(model_of(n), sine(f), f, 12).pressure_harmonics().thd
                    for n in (40, 80, 160, 320)])
    orders = observed_orders(thd)
    assert np.all(np.diff(thd) > 0)
    assert orders[0] < orders[1] and abs(orders[-1] - 2.0) < 0.1, orders
    assert thd[-1] / thd[0] - 1 > 0.07


@pytest.mark.slow
def test_800_elements_run_and_agree_with_the_extrapolated_thd():
    """n = 800 (52 767 unknowns) runs; its THD at 2 kHz lies within 1e-4 (absolute) of the second-order
    Richardson extrapolation of n = 200 and 400."""
    f = 2000.0
    t200, t400, t800 = (periodic_steady_state(model_of(n), sine(f), f).pressure_harmonics().thd for n in (200, 400, 800))
    extrapolated = t400 + (t400 - t200) / 3
    assert abs(t800 - extrapolated) < 1e-4
    assert abs(t800 - extrapolated) < abs(t400 - extrapolated) / 3
