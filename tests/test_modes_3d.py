"""Three-dimensional modes of circumferential order m (issue 15 item 5).

References, each independent of the module under test:
- m = 0 against the axisymmetric model (kernels.py, a second formulation): the same K and M;
- the order-m stiffness against a finite-difference Hessian of the nonlinear energy of a 3-D
  discretisation written here in Cartesian coordinates, the disc moved by an exact rigid rotation;
- the flat annulus with the disc held (k_e = 0, l_e = 0, V = 0, a very heavy disc): transverse
  frequencies converge at second order to the roots of J_m(k r_i) Y_m(k r_o) - J_m(k r_o) Y_m(k r_i),
  k = omega / c, c^2 = tension / areal density = lambda_p Psi_1(lambda_p, lambda_p) / rho_e.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import jv, yv

from conedea.cli.app import main
from conedea_plant import ConeDEA, default_parameters
from conedea_plant.circumferential import OrderError, order_matrices, order_modes
from conedea_plant.linear import linearize, modes
from conedea_plant.statics import equilibrium

from conftest import equibiaxial_psi_1


def test_order_zero_is_the_axisymmetric_model(model5):
    lin = linearize(model5, 1500.0)
    K, M, names = order_matrices(model5, lin.equilibrium.q, 1500.0, 0)
    assert names == model5.state_names()
    Kr, Mr = lin.stiffness.toarray(), lin.mass.toarray()
    assert np.max(np.abs(K - Kr)) <= 1e-12 * np.max(np.abs(Kr))
    assert np.max(np.abs(M - Mr)) <= 1e-14 * np.max(np.abs(Mr))
    ref, mine = modes(lin), order_modes(model5, lin.equilibrium.q, 1500.0, 0)
    assert mine.frequencies_hz == pytest.approx(ref.frequencies_hz, rel=1e-10)
    assert mine.kinds == ref.kinds


def _cartesian_energy(model, q0, V0, m, names, amps, n_theta=16):
    """The membrane's energy (Yeoh minus V^2 C / 2, plus the spring for m = 0) of the 3-D field
    u = U cos(m th), v = V cos(m th), w = W sin(m th) on each edge, the rim moved rigidly by (X, beta)
    for m = 1; elements linear in R, evaluated at the mid-radius, trapezoidal in theta."""
    p, n = model.params, model.n
    r0, z0 = model.nodes(q0)
    U, Vz, W = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    X = beta = 0.0
    for name, a in zip(names, amps):
        if name == "x_disc":
            X = a
        elif name == "tilt":
            beta = a
        else:
            kind, j = name[:-1].split("[")
            {"r": U, "z": Vz, "theta": W}[kind][int(j)] += a
    th = 2 * np.pi * np.arange(n_theta) / n_theta
    c, s, cm, sm = np.cos(th), np.sin(th), np.cos(m * th), np.sin(m * th)
    P, dP = [], []
    for j in range(n + 1):
        if j == n and m == 1:
            ri = p.r_i
            P.append(np.array([X + ri * c * np.cos(beta), ri * s, z0[n] - ri * c * np.sin(beta)]))
            dP.append(np.array([-ri * s * np.cos(beta), ri * c, ri * s * np.sin(beta)]))
            continue
        rho, drho = r0[j] + U[j] * cm, -m * U[j] * sm
        wf, dwf = W[j] * sm, m * W[j] * cm
        P.append(np.array([rho * c - wf * s, rho * s + wf * c, z0[j] + Vz[j] * cm]))
        dP.append(np.array([drho * c - rho * s - dwf * s - wf * c, drho * s + rho * c + dwf * c - wf * s,
                            -m * Vz[j] * sm]))
    kappa = V0**2 * p.epsilon / (2 * p.t0**2)
    energy = 0.0
    for e in range(n):
        a1 = (P[e + 1] - P[e]) / (model.R[e + 1] - model.R[e])
        a2 = 0.5 * (dP[e] + dP[e + 1]) / (0.5 * model.Sig[e])
        c11, c12, c22 = (p.lambda_p**2 * np.sum(x * y, axis=0) for x, y in ((a1, a1), (a1, a2), (a2, a2)))
        det = c11 * c22 - c12**2
        x = c11 + c22 + 1 / det - 3
        w = p.C10 * x + p.C20 * x**2 + p.C30 * x**3 - kappa * det
        energy += model.Omega[e] * np.mean(w)
    if m == 0:
        energy += 0.5 * p.k_e * (p.l_e - z0[n] - Vz[n]) ** 2
    return energy


@pytest.mark.parametrize("m", [0, 1, 2, 3])
def test_stiffness_is_the_hessian_of_the_3d_energy(m):
    model = ConeDEA(default_parameters().replace(n=3))
    V0 = 2000.0
    q0 = equilibrium(model, V0).q
    K, _, names = order_matrices(model, q0, V0, m)
    if m == 0:  # the Cartesian energy is the axisymmetric one
        assert _cartesian_energy(model, q0, V0, 0, names, np.zeros(len(names))) == pytest.approx(
            model.potential(q0, V0, want_hessian=False)[0], rel=1e-13)
    h = np.array([2e-6 / model.params.r_i if name == "tilt" else 2e-6 for name in names])
    E = lambda a: _cartesian_energy(model, q0, V0, m, names, a)  # noqa: E731
    N = len(names)
    K_fd = np.empty((N, N))
    for i in range(N):
        for j in range(N):
            ei, ej = np.eye(N)[i] * h[i], np.eye(N)[j] * h[j]
            K_fd[i, j] = (E(ei + ej) - E(ei - ej) - E(ej - ei) + E(-ei - ej)) / (4 * h[i] * h[j])
    scale = np.sqrt(np.outer(np.diag(np.abs(K)), np.diag(np.abs(K))))
    assert np.max(np.abs(K - K_fd) / scale) < 1e-5


def _flat_annulus(n):
    return ConeDEA(default_parameters().replace(n=n, k_e=0.0, l_e=0.0, M_e=1e6))


def _bessel_roots(m, p, count):
    f = lambda k: jv(m, k * p.r_i) * yv(m, k * p.r_o) - jv(m, k * p.r_o) * yv(m, k * p.r_i)  # noqa: E731
    ks = np.linspace(1.0, 2000.0, 20000)
    vals = f(ks)
    roots = [brentq(f, a, b) for a, b, fa, fb in zip(ks[:-1], ks[1:], vals[:-1], vals[1:]) if fa * fb < 0]
    return np.array(roots[:count])


@pytest.mark.parametrize("m", [1, 2, 3])
def test_flat_annulus_converges_at_second_order_to_bessel(m):
    p = default_parameters()
    c = np.sqrt(p.lambda_p * equibiaxial_psi_1(p) / p.rho_e)
    exact = c * _bessel_roots(m, p, 3) / (2 * np.pi)
    errors = []
    for n in (8, 16, 32):
        model = _flat_annulus(n)
        md = order_modes(model, model.flat_state(), 0.0, m)
        f = md.frequencies_hz[[k == "transverse" for k in md.kinds]][:3]
        errors.append(np.abs(f - exact) / exact)
    errors = np.array(errors)
    orders = np.log2(errors[:-1] / errors[1:])
    assert errors[-1].max() < 5e-3  # measured: 0.04 % (m = 1, first root) to 0.36 % (third) at n = 32
    assert np.all((orders > 1.9) & (orders < 2.1)), orders  # measured 1.999 .. 2.008


def test_rocking_and_lateral_modes_of_the_default_speaker():
    model = ConeDEA(default_parameters())
    q0 = equilibrium(model, 1500.0).q
    md = order_modes(model, q0, 1500.0, 1)
    assert set(md.kinds[:2]) == {"rocking", "lateral"} and np.all(md.disc_energy_fraction[:2] > 0.98)

    def rocking(factor):
        heavy = ConeDEA(default_parameters().replace(I_e=factor * model.params.disc_inertia))
        md = order_modes(heavy, q0, 1500.0, 1)
        return md.frequencies_hz[md.kinds.index("rocking")]

    # a disc much heavier in tilt than the membrane is a rigid body on the membrane's tilt stiffness,
    # decoupled from the lateral mode: its frequency goes as I_e^-1/2
    assert rocking(100.0) / rocking(400.0) == pytest.approx(2.0, rel=2e-3)


def test_modes_command_with_order(capsys):
    assert main(["modes", "--bias", "1500", "--order", "2", "--json", "--fmax", "1200"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) >= {"frequencies_hz", "kinds", "shapes", "coordinates"}
    assert res["order"] == 2 and "theta[1]" in res["coordinates"]
    assert res["kinds"][0] == "transverse" and max(res["frequencies_hz"]) < 1200
    assert main(["modes", "--order", "-1"]) == 2
    assert "--order" in capsys.readouterr().err
    with pytest.raises(OrderError):
        order_matrices(ConeDEA(default_parameters()), ConeDEA(default_parameters()).flat_state(), 0.0, 1.5)
