"""Each per-element formula of conedea_plant.elements against an independent reference: a formula
derived by hand here, finite differences, a quadrature, or a geometric construction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from conedea_plant import elements as el
from conedea_plant.banded import Band
from conftest import equibiaxial_psi_1, fd_derivative, random_configuration

# an element of a cone, edges a (outer) and b (inner), reference radii R_a = 0.05, R_b = 0.04
RA, ZA, RB, ZB = 0.047, 0.002, 0.036, 0.0065
H, SIG, LAM_P = 0.01, 0.09, 1.2
YEOH = (1.2e5, -1.5e3, 40.0)  # C10, C20, C30 [Pa]


def test_stretches_eq1_are_length_and_radius_ratios():
    l1, l2, length, er, ez = el.element_stretches(RA, ZA, RB, ZB, H, SIG, LAM_P)
    slant = math.dist((RA, ZA), (RB, ZB))
    # meridian: deformed over reference length, scaled by the pre-stretch; circumferential: mean
    # deformed over mean reference radius (Eq. 1)
    assert l1 == pytest.approx(LAM_P * slant / H, rel=1e-15)
    assert l2 == pytest.approx(LAM_P * ((RA + RB) / 2) / (SIG / 2), rel=1e-15)
    assert length == pytest.approx(slant, rel=1e-15)
    assert (er, ez) == pytest.approx(((RB - RA) / slant, (ZB - ZA) / slant), rel=1e-15)


def test_yeoh_energy_eq16_and_its_derivatives_by_finite_differences():
    C10, C20, C30 = YEOH
    l1, l2 = 1.31, 1.17
    I3 = l1**2 + l2**2 + 1 / (l1 * l2) ** 2 - 3  # the first invariant of the incompressible membrane
    assert el.yeoh_energy(l1, l2, *YEOH) == pytest.approx(C10 * I3 + C20 * I3**2 + C30 * I3**3, rel=1e-14)
    x = np.array([l1, l2])
    grad = fd_derivative(lambda s: el.yeoh_energy(s[0], s[1], *YEOH), x, 1e-5)
    np.testing.assert_allclose(el.yeoh_gradient(l1, l2, *YEOH), grad, rtol=1e-9)
    hess = fd_derivative(lambda s: np.array(el.yeoh_gradient(s[0], s[1], *YEOH)), x, 1e-5)
    h11, h12, h22 = el.yeoh_hessian(l1, l2, *YEOH)
    np.testing.assert_allclose([[h11, h12], [h12, h22]], hess, rtol=1e-8)
    # the array wrapper is the same function
    np.testing.assert_allclose(el.yeoh([l1], [l2], *YEOH)[:, 0], [el.yeoh_energy(l1, l2, *YEOH),
                               *el.yeoh_gradient(l1, l2, *YEOH), h11, h12, h22], rtol=0, atol=0)


def test_area_eq6_is_the_lateral_surface_of_revolution():
    length = math.dist((RA, ZA), (RB, ZB))
    # 2 pi int r ds along the straight meridian (quadrature, not the frustum formula)
    surface, _ = quad(lambda s: 2 * math.pi * (RA + s * (RB - RA)) * length, 0.0, 1.0)
    assert el.element_area(RA, RB, length) == pytest.approx(surface, rel=1e-14)
    assert el.element_capacitance(2.0e-9, 1.3, 1.1) == pytest.approx(2.0e-9 * (1.3 * 1.1) ** 2, rel=1e-15)


def test_normal_eq12_is_the_unit_normal_towards_the_listener():
    nr, nz = el.element_normal(RA, ZA, RB, ZB)
    t = np.array([RB - RA, ZB - ZA])
    assert math.hypot(nr, nz) == pytest.approx(1.0, rel=1e-15)
    assert abs(nr * t[0] + nz * t[1]) < 1e-16
    assert el.element_normal(0.05, 0.0, 0.04, 0.0) == pytest.approx((0.0, -1.0))  # flat: towards -z
    # normal acceleration: the mean of the edge accelerations along the normal
    acc = np.array([[3.0, -2.0], [1.0, 4.0]])
    got = el.normal_acceleration(RA, ZA, RB, ZB, acc[0, 0], acc[0, 1], acc[1, 0], acc[1, 1])
    assert got == pytest.approx(np.dot(acc.mean(axis=0), (nr, nz)), rel=1e-14)


def test_true_stresses_at_the_prestretch_and_with_the_maxwell_stress(table1):
    p = table1
    lam = p.lambda_p
    s1, s2 = el.true_stresses(lam, lam, 0.0, p.C10, p.C20, p.C30, p.epsilon / p.t0**2)
    # equibiaxial at V = 0: sigma = lambda dPsi/dlambda_1 (hand-derived in conftest)
    assert s1 == pytest.approx(lam * equibiaxial_psi_1(p), rel=1e-13)
    assert s2 == pytest.approx(s1, rel=1e-13)
    V = 2500.0
    E = V * lam * lam / p.t0  # the field in the thinned membrane
    t1, t2 = el.true_stresses(lam, lam, V, p.C10, p.C20, p.C30, p.epsilon / p.t0**2)
    assert s1 - t1 == pytest.approx(p.epsilon * E**2, rel=1e-13)
    assert t1 == t2


def test_least_stress_and_the_one_tension_message(model5, rng):
    q = random_configuration(model5, rng)
    s1, s2 = model5.element_stresses(q, 3000.0)
    s, element, direction = model5.least_stress(q, 3000.0)
    both = np.stack([s1, s2])
    i, k = np.unravel_index(np.argmin(both), both.shape)
    assert (s, element, direction) == (both[i, k], k + 1, i + 1)
    assert el.tension_message(2, 5, -0.0789) == ("loss of tension: the circumferential stress of element 5 "
                                                 "is -0.0789 Pa (a membrane needs > 0)")
    assert model5.tension_problem(q, 0.0) is None


def test_domain_check(model5):
    r = model5.R.copy()
    assert el.domain_code(r) == 0 and el.domain_problem(r) is None
    folded = r.copy()
    folded[2] = folded[1] + 1e-4  # element 2 runs outwards
    assert el.domain_code(folded) == 2 and "element 2 folded over" in el.domain_problem(folded)
    axis = r.copy()
    axis[3:] = [0.01, 0.0, -0.01]
    assert el.domain_code(axis) == 4 and "edge 4 reached the axis" in el.domain_problem(axis)
    assert el.domain_code(np.array([0.05, np.nan, 0.02])) == -1


def test_band_matvec_equals_the_dense_product(model5, rng):
    ab = model5.mass.ab
    x = rng.normal(size=model5.N)
    out = np.empty(model5.N)
    from numba import njit

    njit(lambda ab, x, out: el.band_matvec_into(ab, x, out))(ab, x, out)
    np.testing.assert_allclose(out, Band(ab).toarray() @ x, rtol=1e-14, atol=1e-20)


def test_sources_eq14_are_the_distances_to_the_receptor_and_its_image():
    h_r, rho0, c0, r_disc = 1.0, 1.2, 343.0, 0.02
    a, S = np.array([2.0, -1.0]), np.array([1e-3, 2e-3])
    rm, zm = np.array([0.045, 0.03]), np.array([0.002, 0.006])
    z_disc, v_disc = 0.008, 0.3
    dist, weight = np.empty(8), np.empty(8)
    el.source_list(a, S, rm, zm, z_disc, v_disc, h_r, rho0, c0, True, r_disc, dist, weight)
    receptor, image = np.array([0.0, -h_r]), np.array([0.0, h_r])  # (r, z): in front, mirrored
    for k in range(2):
        ring = np.array([rm[k], zm[k]])  # every point of the mid-ring is at the same distance
        d = (np.linalg.norm(ring - receptor), np.linalg.norm(ring - image))
        assert dist[2 * k: 2 * k + 2] == pytest.approx(d, rel=1e-15)
        assert weight[2 * k: 2 * k + 2] == pytest.approx([rho0 * S[k] * a[k] / (4 * np.pi * x) for x in d],
                                                         rel=1e-14)
    u = -v_disc  # piston pairs: the centre and the rim of the direct and the image disc
    h = (h_r + z_disc, h_r - z_disc)
    assert dist[4:] == pytest.approx([h[0], math.hypot(h[0], r_disc), h[1], math.hypot(h[1], r_disc)])
    assert weight[4:] == pytest.approx(np.array([1, -1, 1, -1]) * 0.5 * rho0 * c0 * u)
    np.testing.assert_allclose(el.distances(rm, zm, h_r), [dist[0:4:2], dist[1:4:2]], rtol=1e-15)


def test_longest_delay_bounds_every_source_of_the_limit_configurations(model5, rng):
    p = model5.params
    bound = el.longest_sound_delay(p.r_o, p.h_r, p.l_e, p.c0)
    for _ in range(20):  # admissible cones with the disc out to |l_e| and beyond
        q = random_configuration(model5, rng, z_disc=abs(p.l_e) * rng.uniform(0.5, 1.5))
        r, z = model5.nodes(q)
        d = el.distances(0.5 * (r[1:] + r[:-1]), 0.5 * (z[1:] + z[:-1]), p.h_r)
        assert max(np.max(d[0]), np.max(d[1])) / p.c0 < bound


def test_spl_eq15():
    # the reference 20 uPa rms is 0 dB; 1 Pa rms is 93.98 dB (20 log10(1 / 20e-6), computed here)
    assert el.spl_of_rms(20e-6) == pytest.approx(0.0, abs=1e-12)
    assert el.spl_of_rms(1.0) == pytest.approx(20 * math.log10(1 / 20e-6), rel=1e-15)
    assert el.spl_of_amplitude(math.sqrt(2.0)) == pytest.approx(el.spl_of_rms(1.0), rel=1e-15)
