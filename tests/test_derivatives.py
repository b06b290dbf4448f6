"""Every analytic gradient, Hessian and Jacobian against fourth-order finite differences, at random
non-symmetric configurations and rates, for few and several elements."""

import numpy as np
import pytest

from conedea_plant import ConeDEA
from conedea_plant.kernels import element_kinematics, nodes_from_q
from conedea_plant.radiator import normal_projection, radiator_geometry

from conftest import fd_derivative, random_configuration

STEP = 1e-6  # m: about 1e-4 of the coordinates; FD error ~1e-9 relative (see fd_derivative)
RTOL = 1e-6  # relative to the largest entry: three orders above the FD error, far below any bug


def close(analytic, reference, rtol=RTOL):
    analytic, reference = np.asarray(analytic), np.asarray(reference)
    scale = np.max(np.abs(reference))
    assert scale > 0
    assert np.max(np.abs(analytic - reference)) <= rtol * scale


@pytest.fixture(params=[1, 2, 5, 9])
def case(request, table1, rng):
    model = ConeDEA(table1.replace(n=request.param))
    q = random_configuration(model, rng)
    v = rng.standard_normal(model.N) * 0.05
    return model, q, v


def test_stretch_jacobian_and_hessian(case):
    model, q, _ = case
    p = model.params

    def stretches(x):
        return np.concatenate(model.stretches(x))

    J = model.stretch_jacobian(q)
    close(J, fd_derivative(stretches, q, STEP))
    r, z = nodes_from_q(q, model.n, p.r_o, p.r_i)
    _, _, _, _, h1 = element_kinematics(r, z, model.H, model.Sig, p.lambda_p)
    for e in range(model.n):  # Hessian of lambda_1 of each element
        def grad_l1(x, e=e):
            rr, zz = nodes_from_q(x, model.n, p.r_o, p.r_i)
            _, _, gg, _, _ = element_kinematics(rr, zz, model.H, model.Sig, p.lambda_p)
            out = np.zeros(model.N)
            for i, g in enumerate(model.dof[e]):
                if g >= 0:
                    out[g] += gg[e, i]
            return out
        H = np.zeros((model.N, model.N))
        for i, gi in enumerate(model.dof[e]):
            for j, gj in enumerate(model.dof[e]):
                if gi >= 0 and gj >= 0:
                    H[gi, gj] += h1[e, i, j]
        if np.any(H):
            close(H, fd_derivative(grad_l1, q, STEP))


@pytest.mark.parametrize("V,F", [(0.0, 0.0), (2500.0, 0.7)])
def test_potential_gradient_and_hessian(case, V, F):
    model, q, _ = case
    value, grad, hess = model.potential(q, V, F)
    close(grad, fd_derivative(lambda x: model.potential(x, V, F, want_hessian=False)[0], q, STEP))
    close(hess.toarray(), fd_derivative(lambda x: model.potential(x, V, F, want_hessian=False)[1], q, STEP))
    np.testing.assert_allclose(hess.toarray(), hess.toarray().T, rtol=0, atol=1e-12 * np.abs(hess.toarray()).max())


def test_elastic_and_capacitance_parts(case):
    model, q, _ = case
    close(model.elastic_gradient(q), fd_derivative(model.elastic_energy, q, STEP))
    close(model.capacitance_gradient(q), fd_derivative(model.capacitance, q, STEP))
    close(model.elastic_hessian(q).toarray(), fd_derivative(model.elastic_gradient, q, STEP))
    close(model.capacitance_hessian(q).toarray(), fd_derivative(model.capacitance_gradient, q, STEP))
    # the combined potential is exactly the sum of its parts
    V = 1800.0
    value, grad, hess = model.potential(q, V)
    assert value == pytest.approx(model.elastic_energy(q) - 0.5 * V**2 * model.capacitance(q), rel=1e-12)


def test_capacitance_is_the_sum_of_parallel_plate_elements(case):
    """C = sum eps S_k^2 / Omega_k (Eq. 6), with S_k the truncated-cone lateral area, computed here
    from the node coordinates directly."""
    model, q, _ = case
    p = model.params
    r, z = model.nodes(q)
    S = np.pi * (r[:-1] + r[1:]) * np.hypot(np.diff(r), np.diff(z))
    assert model.capacitance(q) == pytest.approx(np.sum(p.epsilon * S**2 / model.Omega), rel=1e-12)
    np.testing.assert_allclose(model.element_areas(q), S, rtol=1e-14)


def test_viscous_force_matrix_and_jacobian(case):
    model, q, v = case
    f, B, dq = model.viscous(q, v)
    np.testing.assert_allclose(f, B @ v, rtol=1e-12, atol=1e-18)
    # the element assembly equals the global product J^T D J of Eq. 9
    J = model.stretch_jacobian(q)
    np.testing.assert_allclose(B.toarray(), J.T @ np.diag(model.viscous_coefficients(q)) @ J, rtol=1e-12,
                               atol=1e-12 * np.abs(B.toarray()).max())
    close(dq.toarray(), fd_derivative(lambda x: model.viscous(x, v)[0], q, STEP))
    # Eq. 8: the dissipated power is eta sum Omega (ldot1^2/l1 + ldot2^2/l2), with ldot by differences
    lam = np.concatenate(model.stretches(q))
    ldot = fd_derivative(lambda x: np.concatenate(model.stretches(x)), q, STEP) @ v
    n = model.n
    power = model.params.eta * np.sum(np.concatenate([model.Omega, model.Omega]) * ldot**2 / lam)
    assert v @ f == pytest.approx(power, rel=1e-8)


def test_force_and_first_order_jacobians(case):
    model, q, v = case
    V, F = 2100.0, -0.3
    x = np.concatenate([q, v])
    dfdq, dfdv, dfdu = model.force_jacobians(q, v, V, F)
    close(dfdq.toarray(), fd_derivative(lambda y: model.generalized_force(y, v, V, F), q, STEP))
    close(dfdv.toarray(), fd_derivative(lambda y: model.generalized_force(q, y, V, F), v, STEP))
    close(dfdu[:, 0], fd_derivative(lambda u: model.generalized_force(q, v, u[0], F), np.array([V]), 1e-2)[:, 0])
    close(dfdu[:, 1], fd_derivative(lambda u: model.generalized_force(q, v, V, u[0]), np.array([F]), 1e-3)[:, 0])
    jac = model.rhs_jacobian(0.0, x, (V, F))
    close(jac.toarray(), fd_derivative(lambda y: model.rhs(0.0, y, (V, F)), x, STEP))
    close(jac.input_matrix()[:, 0], fd_derivative(lambda u: model.rhs(0.0, x, (u[0], F)), np.array([V]), 1e-2)[:, 0])
    # the O(N) Newton solve equals the dense one
    gamma = 3e-5
    b = np.arange(2 * model.N, dtype=float) - model.N
    dense = np.linalg.solve(np.eye(2 * model.N) - gamma * jac.toarray(), b)
    np.testing.assert_allclose(jac.solve_shifted(gamma, b), dense, rtol=1e-9, atol=1e-12 * np.abs(dense).max())


def test_rhs_is_mass_inverse_times_force(case):
    model, q, v = case
    x = np.concatenate([q, v])
    xdot = model.rhs(0.0, x, (1000.0, 0.1))
    np.testing.assert_array_equal(xdot[: model.N], v)
    M = model.mass.toarray()
    np.testing.assert_allclose(M @ xdot[model.N:], model.generalized_force(q, v, 1000.0, 0.1), rtol=1e-10,
                               atol=1e-12 * np.abs(model.generalized_force(q, v, 1000.0, 0.1)).max())


def test_normal_acceleration_projection(case):
    """a_k = n_k . (a_{k-1} + a_k)/2 from the geometry, checked edge by edge."""
    model, q, v = case
    A = normal_projection(model, q)
    geo = radiator_geometry(model, q)
    dr, dz = model.edge_displacements(v)
    expected = geo.normal[:, 0] * 0.5 * (dr[:-1] + dr[1:]) + geo.normal[:, 1] * 0.5 * (dz[:-1] + dz[1:])
    np.testing.assert_allclose(A @ v, expected, rtol=1e-12, atol=1e-15)
