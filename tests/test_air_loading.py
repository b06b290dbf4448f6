"""Air loading (issue 15, item 1) against independent references: the baffled piston's radiation
impedance (Struve H1) and added mass 8 rho0 a^3 / 3, the far-field radiated power, reciprocity of the
quadrature and the Courant-Fischer bound of the added mass."""

import numpy as np
import pytest
import scipy.linalg as sla

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.air_loading import (Segments, _static_block, air_load, dynamic_matrix, impedance_sum,
                                       modes_in_air, piston_added_mass, piston_impedance, static_matrix)
from conedea_plant.directivity import ring_kernel
from conedea_plant.linear import linearize, modes

RHO0, C0, A = 1.2, 343.0, 0.036


def _disc(rings):
    return Segments.polyline(np.linspace(A, 0.0, rings + 1), np.zeros(rings + 1))


@pytest.mark.parametrize("rings, tol", [(1, 1e-4), (3, 1e-5), (8, 2e-6)])
def test_piston_impedance_of_a_flat_disc_in_uniform_motion(rings, tol):
    ka = np.array([0.05, 0.3, 1.0, 2.0, 3.0])
    omega = ka * C0 / A
    Z = impedance_sum(_disc(rings), omega, RHO0, C0).sum(axis=(1, 2))  # every ring at unit velocity
    ref = piston_impedance(omega, A, RHO0, C0)
    assert np.max(np.abs(Z / ref - 1)) < tol


def test_piston_impedance_converges_with_the_sub_rings():
    omega = np.array([3.0 * C0 / A])
    ref = piston_impedance(omega, A, RHO0, C0)[0]
    seg = _disc(2)
    D0 = static_matrix(seg)
    errors = [abs(1j * omega[0] * RHO0 * (D0 + dynamic_matrix(seg, omega, C0, ns=ns)[0]).sum() / ref - 1)
              for ns in (4, 8, 16, 32)]
    assert all(b < a / 4 for a, b in zip(errors, errors[1:]))  # about third order
    assert errors[-1] < 1e-6


def test_piston_added_mass_converges_with_the_quadrature():
    ref = piston_added_mass(A, RHO0)  # 8 rho0 a^3 / 3
    errors = [abs(RHO0 * static_matrix(_disc(4), ns=ns).sum() / ref - 1) for ns in (4, 8, 16)]
    assert errors[-1] < 1e-8
    assert errors[0] > errors[1] > errors[2]


def _cone_geometry(n=5, V0=1500.0):
    model = ConeDEA(default_parameters().replace(n=n))
    lin = linearize(model, V0)
    return model, lin, air_load(model, lin.equilibrium.q)


def test_static_quadrature_is_reciprocal_on_the_cone():
    """Receiver-on-k and receiver-on-l quadratures of int_k int_l 1/d are independent computations
    of the same number (the singular self, neighbour, image and frame-corner terms included)."""
    _, _, air = _cone_geometry()
    seg = air.segments
    for src in (seg, seg.mirrored()):
        D = _static_block(seg, src, 16, 11)
        assert np.max(np.abs(D - D.T)) < 1e-7 * np.max(np.abs(D))
    fine = static_matrix(seg, ns=32, nt=15)
    assert np.max(np.abs(air.static - fine)) < 1e-7 * np.max(np.abs(fine))


def test_many_frequencies_are_interpolated_to_round_off():
    _, _, air = _cone_geometry()
    omega = 2 * np.pi * np.geomspace(20, 3000, 200)
    direct = dynamic_matrix(air.segments, omega[::19], air.c0)
    assert np.max(np.abs(air.dynamic(omega)[::19] - direct)) < 1e-12 * np.max(np.abs(direct))


def _far_field_power(seg: Segments, v, omega, distance=200.0, n_theta=64, n_sub=12):
    """The power through a far hemisphere of the surfaces' Rayleigh field (sub-rings of each segment)."""
    xs, ws = np.polynomial.legendre.leggauss(n_sub)
    s, ws = 0.5 * (xs + 1), 0.5 * ws
    r, z = seg.points(s)
    area = (2 * np.pi * seg.length[:, None] * r * ws)
    x, w = np.polynomial.legendre.leggauss(n_theta)
    th, wt = 0.25 * np.pi * (x + 1), 0.25 * np.pi * w
    total = 0.0
    for t, wi in zip(th, wt):
        G = ring_kernel(r.ravel(), z.ravel(), [omega], distance, t, C0, n_phi=48)[0].reshape(r.shape)
        p = 1j * omega * RHO0 * np.sum(G * area * v[:, None])
        total += wi * np.sin(t) * abs(p) ** 2 / (2 * RHO0 * C0)
    return 2 * np.pi * distance ** 2 * total


def test_radiation_resistance_is_the_far_field_power_of_the_cone():
    _, _, air = _cone_geometry()
    rng = np.random.default_rng(3)
    v = rng.normal(size=air.segments.size) + 1j * rng.normal(size=air.segments.size)
    for f in (300.0, 2500.0):
        omega = 2 * np.pi * f
        Z = impedance_sum(air.segments, [omega], RHO0, C0)[0]
        near = 0.5 * np.real(np.conj(v) @ Z @ v)
        far = _far_field_power(air.segments, v, omega)
        assert near == pytest.approx(far, rel=2e-4)


def test_power_balance_of_the_air_loaded_linear_response():
    """Electrical-mechanical input power = viscous loss + the far field's power (independent)."""
    from conedea.analysis.linear import LinearPlant

    model = ConeDEA(default_parameters())
    plant = LinearPlant.at_bias(model, 1500.0, air_loading=True)
    for f in (450.0, 1800.0):
        omega = 2 * np.pi * f
        dq = plant.node_response([omega])[0, :, 0]
        v = 1j * omega * dq
        p_in = 0.5 * np.real(plant.lin.d_voltage @ np.conj(v))
        p_visc = 0.5 * np.real(np.conj(v) @ plant.lin.damping.toarray() @ v)
        p_rad = _far_field_power(plant.air.segments, plant.air.projection @ v, omega)
        assert p_in - p_visc == pytest.approx(p_rad, rel=3e-4)


def test_modes_in_air_solve_the_frequency_dependent_problem_and_lie_below_in_vacuo():
    model, lin, air = _cone_geometry()
    assert np.all(np.linalg.eigvalsh(air.static) > 0)  # the added mass is positive definite
    vac = modes(lin)
    wet = modes_in_air(lin, air)
    K, M = lin.stiffness.toarray(), lin.mass.toarray()
    Ma, _ = air.mass_and_resistance(wet.angular_frequencies)
    for i, w in enumerate(wet.angular_frequencies):
        phi = wet.shapes[:, i]
        res = K @ phi - w ** 2 * (M + Ma[i]) @ phi
        assert np.linalg.norm(res) < 1e-8 * np.linalg.norm(K @ phi)
    # Courant-Fischer: a positive semi-definite added mass lowers every eigenvalue (here M_a(w) >= M_a(0)
    # would not be needed: the bound is checked against the added-mass limit, then the iterate)
    w2_limit = sla.eigh(K, M + air.added_mass(), eigvals_only=True)
    assert np.all(np.sqrt(w2_limit) <= vac.angular_frequencies * (1 + 1e-12))
    assert np.all(wet.frequencies_hz < vac.frequencies_hz)


def test_periodic_solver_with_air_loading_matches_the_linear_analysis_at_small_amplitude():
    """Harmonic balance of the nonlinear plant (collocated forces, the air on every harmonic) against
    the linear frequency response with Z(w), at 1 V amplitude: the fundamental of every coordinate."""
    from conedea.analysis.linear import LinearPlant
    from conedea_plant.periodic import periodic_steady_state

    model = ConeDEA(default_parameters())
    V0, Va, f = 1500.0, 1.0, 600.0
    sol = periodic_steady_state(model, lambda t: V0 + Va * np.sin(2 * np.pi * f * t), f, harmonics_count=3,
                                air_loading=True, tol=1e-12)
    first = sol.coefficients[1] - 1j * sol.coefficients[2]  # q_1 = Re(first e^{jwt})
    plant = LinearPlant.at_bias(model, V0, air_loading=True)
    linear = plant.node_response([2 * np.pi * f])[0, :, 0] * (-1j * Va)  # sin(wt) = Re(-j e^{jwt})
    assert np.max(np.abs(first - linear)) < 1e-6 * np.max(np.abs(linear))  # measured 2.5e-8
    vacuo = LinearPlant.at_bias(model, V0).node_response([2 * np.pi * f])[0, :, 0] * (-1j * Va)
    assert np.max(np.abs(vacuo - linear)) > 0.1 * np.max(np.abs(linear))  # the air matters here


def test_added_mass_state_space_approaches_the_full_impedance_at_low_frequency():
    """The time-domain realisation of the linear analysis (its state space with M + M_a(0)) against
    the frequency-domain response with the full Z(w): equal in the low-frequency limit, apart above."""
    from conedea.analysis.linear import LinearPlant

    plant = LinearPlant.at_bias(ConeDEA(default_parameters()), 1500.0, air_loading=True)
    ss, N = plant.state_space(), plant.model.N
    errors = []
    for f in (20.0, 80.0, 320.0):
        w = 2 * np.pi * f
        x = ss.C @ np.linalg.solve(1j * w * np.eye(ss.nstates) - ss.A, ss.B[:, 0])
        full = 1j * w * plant.node_response([w])[0, :, 0]  # node velocities per volt
        errors.append(np.max(np.abs(x[1:1 + N] / full - 1)))
    assert errors[0] < 1e-3 and errors[0] < errors[1] < errors[2]


def test_scene_air_loading_reaches_the_linear_path_and_the_cosimulation(tmp_path):
    from conedea.cosim.speaker import speaker_system
    from conedea.scenes import run_scene, scene_from_mapping

    base = {"driver": {"kind": "sine", "bias": 1500.0, "amplitude": 200.0, "frequency": 400.0},
            "simulation": {"air_loading": True}}
    scene = scene_from_mapping({**base, "results": {"want": ["modes"]}})
    summary = run_scene(scene, tmp_path / "out", progress=None)
    wet = summary["results"]["modes"]["frequencies_hz"]
    model = ConeDEA(default_parameters())
    lin = linearize(model, 1500.0)
    assert wet == pytest.approx(modes_in_air(lin, air_load(model, lin.equilibrium.q)).frequencies_hz.tolist(), rel=1e-12)
    # a timed result is accepted, and its co-simulation gives the DEA FMU the parameter (conedea_plant.air_time)
    timed = scene_from_mapping({**base, "results": {"want": ["pressure"]}})
    system = speaker_system(timed.params, "sine", {"V0": 1500.0, "Va": 200.0, "f": 400.0}, timed.options,
                            fmu_dir=tmp_path)
    assert next(c for c in system.components if c.name == "dea").start_values["air_loading"] is True


def test_thd_sweep_air_loading_reaches_every_point(tmp_path):
    from conedea.analysis.distortion import run_sweep, thd_periodic

    params = default_parameters()
    point = run_sweep(params, 1500.0, 600.0, [500.0], ["sine"], tmp_path / "sw", harmonics_count=4, workers=1,
                      air_loading=True)[0]
    wet = thd_periodic(params, 1500.0, 600.0, 500.0, harmonics_count=4, air_loading=True)
    dry = thd_periodic(params, 1500.0, 600.0, 500.0, harmonics_count=4)
    assert point["thd"] == pytest.approx(wet.thd, rel=1e-12) and abs(wet.thd - dry.thd) > 0.01
