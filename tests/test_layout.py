"""The output layout table (conedea_plant.layout): the offsets it generates read the quantities
they name, computed here independently from the state (nodes from q, Eq. 6 areas, the capacitance
of the model), and the FMU declarations and the integrator codes follow it."""

from __future__ import annotations

import numpy as np
import pytest

from conedea_plant import ConeDEA, layout
from conedea_plant.integrator import METHOD_CODES, DeaIntegrator, charge_outputs, plant_outputs
from conedea_plant.statics import equilibrium


@pytest.mark.parametrize("n", [1, 3, 5])
def test_offsets_read_the_quantities_they_name(table1, rng, n):
    from conedea_plant import ConeDEA
    from conftest import random_configuration

    model = ConeDEA(table1.replace(n=n))
    q = random_configuration(model, rng) if n > 1 else model.cone_state(0.012)
    v, a = rng.normal(size=model.N), rng.normal(size=model.N)
    y = np.full(layout.output_size(n, charge=True), np.nan)
    p = model.params
    plant_outputs(q, v, a, n, p.r_o, p.r_i, model.H, model.Sig, model.Omega, model.cap, p.lambda_p, y)
    off = layout.offsets(n)
    r, z = model.nodes(q)
    vr, vz = model.edge_displacements(v)
    ar, az = model.edge_displacements(a)
    # hand-written: a frustum's lateral area pi (r_a + r_b) L, its outward normal (towards z < 0)
    L = np.hypot(np.diff(r), np.diff(z))
    nr, nz = -np.diff(z) / L, np.diff(r) / L
    expected = {"r": r, "z": z, "vr": vr, "vz": vz, "S": np.pi * (r[:-1] + r[1:]) * L,
                "r_mid": 0.5 * (r[:-1] + r[1:]), "z_mid": 0.5 * (z[:-1] + z[1:]),
                "a_n": 0.5 * (nr * (ar[:-1] + ar[1:]) + nz * (az[:-1] + az[1:])),
                "C": [model.capacitance(q)]}
    for name, value in expected.items():
        np.testing.assert_allclose(y[off[name]], value, rtol=1e-12, atol=1e-300, err_msg=name)
    # charge and mean current: Q = C V, i = dQ/dt over the step
    y[off["Q"]] = 0.25
    charge_outputs(y, n, 1500.0, 1e-3)
    assert y[off["Q"]] == pytest.approx(expected["C"][0] * 1500.0, rel=1e-15)
    assert y[off["i"]] == pytest.approx((expected["C"][0] * 1500.0 - 0.25) / 1e-3, rel=1e-12)
    assert layout.output_size(n, charge=True) == off["i"].stop == 8 * n + 7


def test_fmu_declarations_cover_the_array_once(model5):
    n = model5.n
    rows = layout.fmu_outputs(n)
    names = [name for name, _, _ in rows]
    assert len(names) == len(set(names))
    indices = sorted({i for _, i, _ in rows})
    assert indices == list(range(layout.output_size(n, charge=True)))  # every entry declared
    by_name = {name: i for name, i, _ in rows}
    off = layout.offsets(n)
    assert by_name["z_disc"] == by_name[f"z[{n}]"] == off["z"].start + n
    assert by_name["v_disc"] == by_name[f"vz[{n}]"]
    assert by_name["a_n[1]"] == 0 and by_name["C"] == off["C"].start
    # the published declaration order: aliases, edges interleaved, elements interleaved, scalars
    assert names[:6] == ["z_disc", "v_disc", "r[0]", "z[0]", "vr[0]", "vz[0]"]
    assert names[-3:] == ["C", "Q", "i"]
    radiator = [name for name, _ in layout.radiator_inputs(n)]
    assert radiator == ([f"{f}[{k}]" for f in ("a_n", "S", "r_mid", "z_mid") for k in range(1, n + 1)]
                        + ["z_disc", "v_disc"])
    assert set(radiator) <= set(names)


def test_integrator_codes_are_the_published_ones(model5):
    """Published FMUs keep their meaning: 1 = trbdf2, 2 = esdirk3 (a new method takes a new code)."""
    assert METHOD_CODES == {"trbdf2": 1, "esdirk3": 2}
    eq = equilibrium(model5, 0.0)
    for name in METHOD_CODES:
        assert DeaIntegrator(model5, eq.q, method=name).method == name


def test_packed_state_segments_follow_the_table(model5):
    """The integrator's packed state: every segment where the table puts it, of the table's size."""
    from conedea_plant.integrator import state_views

    eq = equilibrium(model5, 1500.0)
    it = DeaIntegrator(model5, eq.q, method="trbdf2")
    n, N, s = model5.n, model5.N, 3
    sl = layout.state_slices(it.ib)
    assert [k for k in sl] == [seg.name for seg in layout.STATE]
    for seg in layout.STATE:
        assert sl[seg.name].stop - sl[seg.name].start == (0 if seg.dense or seg.rc else seg.size(n, s)), seg.name
    assert it.fb.size == sl["stress"].stop  # without air loading and RC line their segments are empty
    wet = DeaIntegrator(model5, eq.q, method="trbdf2", air_loading=True)
    sl = layout.state_slices(wet.ib)
    for seg in layout.STATE:
        assert sl[seg.name].stop - sl[seg.name].start == (0 if seg.rc else seg.size(n, s)), seg.name
    assert wet.fb.size == sl["W_dense"].stop
    wet_views = state_views(wet.fb, wet.ib)
    assert wet_views.Md.shape == (N, N) and np.shares_memory(wet_views.Md, wet.fb)
    np.testing.assert_allclose(wet_views.Md, model5.mass.toarray() + wet.added_mass, rtol=1e-15)
    lossy = ConeDEA(model5.params.replace(R_sq=1e5))  # the electrodes' RC line: its segments
    line = DeaIntegrator(lossy, eq.q, method="trbdf2", V0=1500.0)
    sl = layout.state_slices(line.ib)
    for seg in layout.STATE:
        assert sl[seg.name].stop - sl[seg.name].start == (0 if seg.dense else seg.size(n, s)), seg.name
    assert line.fb.size == sl["work_rc"].stop
    assert state_views(line.fb, line.ib).W_rc.shape == (3 * n - 1, 13)
    views = state_views(it.fb, it.ib)
    np.testing.assert_array_equal(views.q, eq.q)
    np.testing.assert_array_equal(views.mass_ab, model5.mass.ab)
    np.testing.assert_array_equal(views.dof, model5.dof)
    assert views.A.shape == (s, s) and views.y.size == layout.output_size(n, charge=True)
    assert np.shares_memory(views.q, it.fb) and np.shares_memory(it.state.q, it.fb)


def test_fused_block_commits_like_the_integrator(model5):
    """The fused speaker steps the DEA with the integrator's committed step: a drive that compresses
    the membrane (3000 V about 1500 V at 400 Hz, cf. test_extremes) is refused by both at the same
    communication point with the same message, and neither keeps the refused state."""
    from conedea_plant.fused import FusedSpeaker
    from conedea_plant.integrator import LOST_TENSION, IntegrationError

    eq = equilibrium(model5, 1500.0)
    it = DeaIntegrator(model5, eq.q, rtol=1e-6)
    p = model5.params
    fused = FusedSpeaker(DeaIntegrator(model5, eq.q, rtol=1e-6), p.h_r, p.rho0, p.c0, V=1500.0)
    h = 1 / 48000
    volts = lambda t: 1500.0 + 3000.0 * np.sin(2 * np.pi * 400.0 * t)  # noqa: E731
    for k in range(240):
        V = float(volts((k + 1) * h))
        before = fused.state_vector
        part, code, info = fused.step(k * h, h, V)
        try:
            it.step(h, V)
        except IntegrationError as exc:
            assert (part, code, info) == ("dea", LOST_TENSION, exc.element)
            assert fused.dea_failure(code, info) in str(exc)
            np.testing.assert_array_equal(fused.state_vector, before)
            np.testing.assert_array_equal(before, np.concatenate([it.state.q, it.state.v]))
            break
        assert part is None
    else:
        raise AssertionError("the compressed membrane was not refused")
