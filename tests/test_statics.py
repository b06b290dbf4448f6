"""Static equilibria (Sect. 4.1): exact states, a one-element analytic solution, the force-displacement
curve against force-controlled equilibria, and clear errors at the limits."""

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import equibiaxial_psi_1
from conedea_plant import ConeDEA, EquilibriumError
from conedea_plant.statics import equilibrium, force_displacement, newton, reference_force


def test_flat_prestretched_state_is_an_exact_equilibrium(table1):
    """docs/model.md, misprint 1: with a slack spring (k_e = 0) and V = F = 0 the flat state has lambda_1 =
    lambda_2 = lambda_p in every element and no net force on any free edge."""
    for n in (1, 5, 37):
        model = ConeDEA(table1.replace(k_e=0.0, n=n))
        q = model.flat_state()
        lam1, lam2 = model.stretches(q)
        np.testing.assert_allclose(lam1, table1.lambda_p, rtol=1e-14)
        np.testing.assert_allclose(lam2, table1.lambda_p, rtol=1e-14)
        grad = model.potential(q, 0.0)[1]
        assert np.max(np.abs(grad)) < 1e-13 * reference_force(model)
        eq = equilibrium(model, 0.0)
        np.testing.assert_allclose(eq.q, q, rtol=0, atol=1e-15)


def test_flat_capacitance_is_the_parallel_plate_value(table1):
    """C = eps A / t with A = pi (r_o^2 - r_i^2), t = t0 / lambda_p^2 in the flat state."""
    model = ConeDEA(table1)
    p = table1
    expected = p.epsilon * np.pi * (p.r_o**2 - p.r_i**2) / (p.t0 / p.lambda_p**2)
    assert model.capacitance(model.flat_state()) == pytest.approx(expected, rel=1e-13)


def _one_element_residual(p, V, z):
    """dPi/dz of the one-element truncated cone, written out from Eqs. 1, 5, 6, 16 by hand."""
    H = p.r_o - p.r_i
    lam_p = p.lambda_p
    length = np.hypot(H, z)
    l1, l2 = lam_p * length / H, lam_p  # the circumferential stretch stays lambda_p: r_0, r_1 fixed
    dl1 = lam_p * z / (H * length)
    volume = np.pi * (p.r_o**2 - p.r_i**2) * p.t0 / lam_p**2
    x = l1**2 + l2**2 + 1 / (l1 * l2) ** 2 - 3
    dpsi_dl1 = (p.C10 + 2 * p.C20 * x + 3 * p.C30 * x**2) * (2 * l1 - 2 / (l1**3 * l2**2))
    dcap_dl1 = 2 * p.epsilon * volume / p.t0**2 * l1 * l2**2
    return volume * dpsi_dl1 * dl1 - p.k_e * (p.l_e - z) - 0.5 * V**2 * dcap_dl1 * dl1


@pytest.mark.parametrize("V", [0.0, 1500.0, 2500.0])
def test_one_element_cone_matches_its_hand_derived_equilibrium(table1, V):
    p = table1.replace(n=1)
    z_exact = brentq(lambda z: _one_element_residual(p, V, z), 1e-4, p.l_e, xtol=1e-15, rtol=1e-15)
    eq = equilibrium(ConeDEA(p), V)
    assert eq.z_disc == pytest.approx(z_exact, rel=1e-10)


def test_equilibrium_is_converged_stable_and_moves_out_with_voltage(model5):
    z_prev = 0.0
    for V in (0.0, 1000.0, 2000.0, 2500.0, 3500.0):
        eq = equilibrium(model5, V)
        g = model5.potential(eq.q, V)[1]
        assert np.max(np.abs(g)) <= 1e-10 * reference_force(model5)
        assert eq.stiffness().is_positive_definite()
        assert eq.z_disc > z_prev  # the voltage relaxes the membrane: the spring pushes the disc out
        z_prev = eq.z_disc
    # continuation from a start at another voltage reaches the same state
    eq_a = equilibrium(model5, 2500.0)
    eq_b = equilibrium(model5, 2500.0, start=equilibrium(model5, 1000.0))
    np.testing.assert_allclose(eq_a.q, eq_b.q, rtol=1e-9, atol=1e-14)


def test_zero_bias_flat_state_stays_exact_until_its_analytic_loss_of_tension(table1):
    """Without the spring the uniform flat state stays an equilibrium at any voltage (the Maxwell
    stress is uniform: d(sigma t r)/dr = sigma t holds), until the equibiaxial true stress
    lambda_p Psi_1(lambda_p, lambda_p) - eps (V lambda_p^2 / t0)^2 reaches zero at
    V* = (t0 / lambda_p^2) sqrt(lambda_p Psi_1 / eps): the zero-bias limit, by hand."""
    p = table1.replace(k_e=0.0)
    model = ConeDEA(p)
    lam = p.lambda_p
    psi_1 = equibiaxial_psi_1(p)
    v_star = p.t0 / lam**2 * np.sqrt(lam * psi_1 / p.epsilon)
    eq = equilibrium(model, 0.98 * v_star)
    np.testing.assert_allclose(eq.q, model.flat_state(), rtol=0, atol=1e-12 * p.r_o)
    with pytest.raises(EquilibriumError) as err:
        equilibrium(model, 1.05 * v_star)
    assert err.value.voltage_reached == pytest.approx(v_star, rel=1e-3)


def test_force_displacement_agrees_with_force_controlled_equilibria(model5):
    V = 2500.0
    eq = equilibrium(model5, V)
    z = np.array([0.006, eq.z_disc, 0.016, 0.02])
    forces = force_displacement(model5, V, z, start=eq)
    assert forces[1] == pytest.approx(0.0, abs=1e-10)  # the free equilibrium needs no force
    assert np.all(np.diff(forces) > 0)  # a stable DEA: pushing it further out needs more force
    for zi, Fi in zip(z, forces):
        held = equilibrium(model5, V, Fi)  # a second formulation: the disc free, loaded by F
        assert held.z_disc == pytest.approx(zi, rel=1e-9)


def test_force_displacement_slope_is_the_condensed_stiffness(model5):
    """dF/dz_n at the free equilibrium equals K_nn - K_nr K_rr^-1 K_rn (static condensation of Eq. 18)."""
    eq = equilibrium(model5, 0.0)
    h = 1e-6
    f = force_displacement(model5, 0.0, np.array([eq.z_disc - h, eq.z_disc + h]), start=eq)
    K = eq.stiffness().toarray()
    k_cond = K[-1, -1] - K[-1, :-1] @ np.linalg.solve(K[:-1, :-1], K[:-1, -1])
    assert (f[1] - f[0]) / (2 * h) == pytest.approx(k_cond, rel=1e-6)


def test_voltage_beyond_the_limit_is_refused_with_the_voltage_reached(model5):
    with pytest.raises(EquilibriumError) as err:
        equilibrium(model5, 8000.0)
    reached = err.value.voltage_reached
    assert 2500.0 < reached < 8000.0
    assert f"V = {reached:.6g} V" in str(err.value)
    assert "tension" in str(err.value) or "instability" in str(err.value)
    # just below the limit a stable equilibrium still exists
    eq = equilibrium(model5, 0.99 * reached)
    assert eq.stiffness().is_positive_definite()


def test_negative_voltage_acts_like_positive(model5):
    """The voltage enters squared (Eq. 10)."""
    np.testing.assert_allclose(equilibrium(model5, -2000.0).q, equilibrium(model5, 2000.0).q, rtol=1e-12)


def test_non_finite_inputs_are_refused(model5):
    with pytest.raises(EquilibriumError, match="finite"):
        equilibrium(model5, float("nan"))
    with pytest.raises(EquilibriumError, match="finite"):
        force_displacement(model5, 0.0, np.array([0.01, np.inf]))


def test_newton_refuses_a_folded_start(model5):
    q = model5.cone_state(0.01)
    q[0] = model5.params.r_o + 1e-3  # edge 1 outside the frame: element 1 folded over
    assert "element 1 folded over" in model5.geometry_problem(q)
    assert newton(model5, q, 0.0, 0.0) is None


@pytest.mark.parametrize("n", [1, 2, 400])
def test_few_and_many_elements(table1, n):
    """The extremes of the discretisation reach a converged, stable equilibrium at 2.5 kV, within
    the discretisation error of the n = 5 answer (about 0.1 mm, see test_convergence)."""
    model = ConeDEA(table1.replace(n=n))
    eq = equilibrium(model, 2500.0)
    assert eq.relative_residual <= 1e-10
    assert eq.stiffness().is_positive_definite()
    assert abs(eq.z_disc - 11.9e-3) < 0.5e-3


def test_limit_point_of_the_zero_bias_membrane_is_the_analytic_loss_of_tension(table1):
    from conedea_plant.statics import limit_point

    p = table1.replace(k_e=0.0)
    lam = p.lambda_p
    psi_1 = equibiaxial_psi_1(p)
    v_star = p.t0 / lam**2 * np.sqrt(lam * psi_1 / p.epsilon)
    lp = limit_point(ConeDEA(p), tolerance=0.1)
    assert lp.voltage == pytest.approx(v_star, abs=2.0)  # the limit is where K or the tension gives out
    assert lp.tolerance <= 0.1
    with pytest.raises(EquilibriumError, match="no stable equilibrium beyond"):
        equilibrium(ConeDEA(p), lp.voltage + 5.0)


def test_limits_command(capsys):
    from conedea.cli import main

    code = main(["limits", "--json"])
    import json

    res = json.loads(capsys.readouterr().out)
    assert code == 0 and 3000 < res["limit_voltage_V"] < 6000 and res["reason"]
    # just beyond the limit the static command refuses with the voltage reached
    code = main(["static", "--voltage", str(res["limit_voltage_V"] * 1.01)])
    err = capsys.readouterr().err
    assert code == 2 and "no stable equilibrium beyond V =" in err
