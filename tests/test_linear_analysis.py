"""Tests of the linear analysis (Sect. 4.2, Eqs. 11-15, 17-19) against references we did not produce.

References: a dense complex solve of ``(K - w^2 M + j w B) x = d`` (Eq. 18 in the frequency domain),
finite differences of the capacitance (Eq. 6) for the motional current, the exact swept volume of
the profile for the far-field pressure of a baffled source, exact linearity (+6.02 dB per doubling
of the amplitude), completeness of the modes, Pade convergence, and the paper's statements on
Fig. 4a. Every tolerance says where it comes from.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from conedea.analysis import linear as la
from conedea.cli import main
from conedea_plant import ConeDEA, ConedeaError, default_parameters
from conedea_plant.linear import PUMPING, TRANSVERSE

BIAS = 1500.0  # V, Fig. 4a
RHO0, C0, H_R = 1.2, 343.0, 1.0  # docs/model.md conventions (the defaults of the parameter set)


def _plant(n: int, bias: float = BIAS) -> la.LinearPlant:
    return la.LinearPlant.at_bias(ConeDEA(default_parameters().replace(n=n)), bias)


@pytest.fixture(scope="module")
def plant5():
    return _plant(5)


@pytest.fixture(scope="module")
def plant3():
    return _plant(3)


def _dense_solve(plant, omega):
    """Reference: Eq. 18 in the frequency domain, one dense complex solve per frequency."""
    K, M, B = (m.toarray() for m in (plant.lin.stiffness, plant.lin.mass, plant.lin.damping))
    d = np.column_stack([plant.lin.d_voltage, plant.lin.d_force])
    return np.stack([np.linalg.solve(K - w * w * M + 1j * w * B, d) for w in omega])


def _geometry(model, q):
    """Element normals (Eq. 12), areas (Eq. 6) and the edge velocity averaging, written out here."""
    r, z = model.nodes(q)
    L = np.hypot(np.diff(r), np.diff(z))
    normal = np.column_stack([z[:-1] - z[1:], r[1:] - r[:-1]]) / L[:, None]
    area = np.pi * (r[:-1] + r[1:]) * L
    return normal, area


def _normal_velocity(model, q0, v):
    """Element normal velocities from coordinate velocities ``v`` (F, N): mean of the edges along n_k."""
    normal, _ = _geometry(model, q0)
    out = []
    for vf in v:
        dr, dz = model.edge_displacements(vf.real)
        dri, dzi = model.edge_displacements(vf.imag)
        dr, dz = dr + 1j * dri, dz + 1j * dzi
        out.append(0.5 * (normal[:, 0] * (dr[:-1] + dr[1:]) + normal[:, 1] * (dz[:-1] + dz[1:])))
    return np.array(out)


def _capacitance_gradient_fd(model, q0, h=1e-8):
    """Central differences of C(q) (Eq. 6); error ~ h^2 C''' / C' ~ (h / element size)^2 ~ 1e-11."""
    return np.array([(model.capacitance(q0 + h * e) - model.capacitance(q0 - h * e)) / (2 * h)
                     for e in np.eye(model.N)])


def _swept_volume(model, q):
    """Volume [m^3] between the baffle plane z = 0 and the membrane + disc surface (exact for the
    piecewise-straight profile): pi r_i^2 z_n + sum_k int 2 pi r z(r) dr."""
    r, z = model.nodes(q)
    ra, rb, za, zb = r[1:], r[:-1], z[1:], z[:-1]
    return np.pi * r[-1] ** 2 * z[-1] + np.sum(2 * np.pi * (rb - ra) * ((ra * za + rb * zb) / 3 + (ra * zb + rb * za) / 6))


def _ss_response(sys, omega):
    return np.stack([sys(1j * w) for w in omega])  # (F, outputs, inputs), python-control's own evaluation


# ------------------------------------------------------------------------ state space vs direct solve
def test_state_space_equals_direct_complex_solve(plant5):
    model = plant5.model
    omega = 2 * np.pi * np.geomspace(5.0, 10e3, 80)
    sys = plant5.state_space()
    H = _ss_response(sys, omega)
    X = _dense_solve(plant5, omega)  # (F, N, 2)
    out = sys.output_labels
    # K - w^2 M + j w B has condition numbers up to ~1e7 here (radial modes ~100x stiffer than the
    # pumping mode), so both solves carry ~1e7 * eps ~ 1e-9 relative error.
    tol = 1e-8
    for j in range(2):  # inputs dV, dF
        x = X[:, :, j]
        v = 1j * omega[:, None] * x
        ref = {"dz_disc": x[:, model.disc]}
        for i, name in enumerate(model.state_names()):
            ref[f"v_{name}"] = v[:, i]
        vn = _normal_velocity(model, plant5.q0, v)
        for k in range(model.n):
            ref[f"v_n[{k + 1}]"] = vn[:, k]
        ref["Q"] = vn @ _geometry(model, plant5.q0)[1]
        ref["i_mot"] = BIAS * v @ _capacitance_gradient_fd(model, plant5.q0)
        for name, r in ref.items():
            got = H[:, out.index(name), j]
            scale = np.max(np.abs(r))
            # i_mot: the finite-difference gradient adds its ~1e-7 relative error (h = 1e-8 m against
            # round-off of C ~ 3e-9 F: eps C / h ~ 1e-16, relative ~1e-7)
            assert np.max(np.abs(got - r)) <= (1e-6 if name == "i_mot" else tol) * scale, name


@pytest.mark.parametrize("method", ["banded", "modal", "auto"])
@pytest.mark.parametrize("n", [5, 30])
def test_fast_solvers_equal_dense_solve(method, n):
    plant = _plant(n)
    omega = 2 * np.pi * np.geomspace(10.0, 5e3, 60)
    X = plant.node_response(omega, method)
    ref = _dense_solve(plant, omega)
    # banded LU: same conditioning as the dense solve (~1e-9); modal: cond(eigenvectors) ~1e4-1e6
    # times eps on top, still < 1e-9 relative to the largest response.
    for j in range(2):
        assert np.max(np.abs(X[:, :, j] - ref[:, :, j])) <= 1e-8 * np.max(np.abs(ref[:, :, j]))


def test_unknown_solver_is_refused(plant5):
    with pytest.raises(la.AnalysisInputError, match="unknown solver method 'lu'"):
        plant5.node_response(np.array([1.0]), "lu")


# ------------------------------------------------------------------------ transfer functions, modal form
def test_transfer_functions_modal_form_and_state_space_agree(plant3, plant5):
    omega = 2 * np.pi * np.geomspace(5.0, 10e3, 60)
    for plant, tf_tol in ((plant3, 1e-5), (plant5, 1e-4)):
        sys = plant.state_space()
        H = _ss_response(sys, omega)
        mf = la.modal_form(sys)
        Hm = _ss_response(mf.system, omega)
        # a similarity transform with cond(T) ~ 1e4: measured <= 5e-13 relative
        assert np.max(np.abs(Hm - H)) <= 1e-10 * np.max(np.abs(H))
        assert np.allclose(np.sort_complex(np.concatenate([mf.poles, np.conj(mf.poles[mf.poles.imag > 0])])),
                           np.sort_complex(np.linalg.eigvals(sys.A)), rtol=1e-9)
        for out in ("dz_disc", "i_mot", "Q"):
            i = sys.output_labels.index(out)
            ref = H[:, i, 0]
            tf = la.transfer_function(sys, out, "dV")
            # polynomial coefficients spanning ~60 decades (poles 1e2..1e6 rad/s) lose digits with the
            # state count: measured worst (i_mot) 8.5e-7 for 10 states and 5.8e-6 for 18; bound x10
            # (this is why transfer_function() refuses more than MAX_SS2TF_STATES states)
            assert np.max(np.abs(tf(1j * omega) - ref)) <= tf_tol * np.max(np.abs(ref)), out
            parts = mf.transfer_functions(out, "dV")
            total = sum(t(1j * omega) for t in parts)
            # the residues of the strongly overdamped radial poles (up to ~1e6 rad/s) are large and
            # cancel at high frequency: measured worst 2.3e-7 of the largest response (i_mot, n = 5)
            assert np.max(np.abs(total - ref)) <= 2e-6 * np.max(np.abs(ref)), out


def test_ss2tf_refused_for_large_state_counts():
    sys = _plant(10).state_space()
    with pytest.raises(la.AnalysisInputError, match="38 states is ill-conditioned"):
        la.transfer_function(sys, "dz_disc", "dV")


def test_admittance_transfer_function_and_response(plant3):
    """``Y = j w C0 + j w V0 grad C . x``: the capacitive and the motional current (i = d(CV)/dt)."""
    model = plant3.model
    f = np.geomspace(5.0, 10e3, 50)
    omega = 2 * np.pi * f
    X = _dense_solve(plant3, omega)[:, :, 0]
    ref = 1j * omega * (model.capacitance(plant3.q0) + BIAS * X @ _capacitance_gradient_fd(model, plant3.q0))
    Y_frd = plant3.admittance_response(f).frdata[0, 0]
    Y_tf = plant3.admittance()(1j * omega)
    # the finite-difference gradient: ~1e-7 relative (see test_state_space_equals_direct_complex_solve)
    assert np.max(np.abs(Y_frd - ref) / np.abs(ref)) <= 1e-6
    assert np.max(np.abs(Y_tf - ref) / np.abs(ref)) <= 1e-6
    assert plant3.admittance().input_labels == ["dV"] and plant3.admittance().output_labels == ["i"]


# ------------------------------------------------------------------------ pressure
def test_pressure_scales_with_amplitude(plant5):
    f = np.geomspace(20.0, 3000.0, 50)
    a = plant5.spl_curve(f, 100.0)
    b = plant5.spl_curve(f, 200.0)
    # linear dynamics: p ~ Va exactly, so +20 log10(2) = 6.0206 dB to round-off
    assert np.allclose(b.spl_db - a.spl_db, 20 * np.log10(2.0), atol=1e-9)
    assert np.allclose(b.spl_pumping_db - a.spl_pumping_db, 20 * np.log10(2.0), atol=1e-9)


@pytest.mark.parametrize("disc", [False, True])
def test_low_frequency_pressure_is_the_far_field_of_the_swept_volume(disc):
    """At ka << 1, p = rho0 j w Q e^{-j k h_r} / (2 pi h_r) for a baffled source of volume velocity Q."""
    for n, tol in ((5, 1e-2), (40, 1e-3)):
        plant = _plant(n)
        model, q0 = plant.model, plant.q0
        omega = 2 * np.pi * np.array([2.0, 5.0, 10.0, 20.0])
        X = _dense_solve(plant, omega)[:, :, 0]
        h = 1e-7
        grad_vol = np.array([(_swept_volume(model, q0 + h * e) - _swept_volume(model, q0 - h * e)) / (2 * h)
                             for e in np.eye(model.N)])
        if not disc:  # the disc's piston volume pi r_i^2 z_n does not radiate
            grad_vol[model.disc] -= np.pi * model.params.r_i ** 2
        Q = -1j * omega * (X @ grad_vol)  # volume velocity towards the listener (-z)
        far = RHO0 * 1j * omega * Q * np.exp(-1j * omega * H_R / C0) / (2 * np.pi * H_R)
        p = plant.pressure_per_volt(omega, disc=disc)
        # Two differences, both understood: (i) the radiator's S_k * (mean edge velocity) is the
        # midpoint rule of the exact flux int v.n dS, O(h^2) (5.7e-3 at n = 5, 8.8e-5 at n = 40,
        # see the next test); (ii) 1/d + 1/d' = 2/h_r (1 + O(rm^2/h_r^2)) with rm < 34 mm: < 6e-4.
        assert np.max(np.abs(p / far - 1.0)) <= tol, n


def test_volume_velocity_converges_to_the_swept_volume_at_second_order():
    errors, sizes = [], []
    for n in (5, 10, 20):
        plant = _plant(n)
        model, q0 = plant.model, plant.q0
        omega = 2 * np.pi * np.array([10.0])
        X = _dense_solve(plant, omega)[:, :, 0]
        h = 1e-7
        grad_vol = np.array([(_swept_volume(model, q0 + h * e) - _swept_volume(model, q0 - h * e)) / (2 * h)
                             for e in np.eye(model.N)])
        Q_exact = -1j * omega * (X @ grad_vol)
        sys = plant.state_space(disc=True)
        Q = _ss_response(sys, omega)[:, sys.output_labels.index("Q"), 0]
        errors.append(abs(Q[0] / Q_exact[0] - 1.0))
        sizes.append(1.0 / n)
    order = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    # the midpoint rule on linear velocity fields: order 2 (measured 2.0; +-0.2 for pre-asymptotic n = 5)
    assert 1.8 <= order <= 2.2


def test_pressure_frd_is_the_kernel_times_the_direct_solve(plant5):
    """The FRD is P(w) dq(w) with the exact retarded times; here recomputed from the dense solve."""
    from conedea_plant.radiator import pressure_kernel

    f = np.geomspace(20.0, 3000.0, 40)
    omega = 2 * np.pi * f
    frd = plant5.pressure_response(f)
    assert frd.input_labels == ["dV", "dF"] and frd.output_labels == ["p"]
    assert np.allclose(frd.omega, omega)
    X = _dense_solve(plant5, omega)
    P = pressure_kernel(plant5.model, plant5.q0, omega)
    ref = np.einsum("fi,fij->jf", P, X)
    assert np.max(np.abs(frd.frdata[0] - ref)) <= 1e-8 * np.max(np.abs(ref))  # solve conditioning, as above


# ------------------------------------------------------------------------ modal decomposition
def test_modal_parts_add_up_to_the_whole(plant5):
    from conedea_plant.radiator import pressure_kernel

    f = np.geomspace(20.0, 3000.0, 60)
    omega = 2 * np.pi * f
    for disc in (False, True):
        mp = plant5.modal_pressure(f, disc=disc)
        # completeness Phi Phi^T M = I of the mass-normalised modes: round-off only
        assert np.max(np.abs(mp.parts.sum(axis=1) - mp.total)) <= 1e-10 * np.max(np.abs(mp.total))
        # independently: modal coordinates by solving Phi c = dq (no use of M-orthogonality)
        X = _dense_solve(plant5, omega)[:, :, 0]
        c = np.linalg.solve(mp.modes.shapes, X.T).T
        P = pressure_kernel(plant5.model, plant5.q0, omega, disc=disc)
        ref = (P @ mp.modes.shapes) * c
        assert np.max(np.abs(mp.parts - ref)) <= 1e-8 * np.max(np.abs(mp.total))
        curve = plant5.spl_curve(f, 1.0, disc=disc)
        assert np.allclose(curve.pumping_per_volt, mp.parts[:, 0], rtol=1e-9, atol=0)


def test_fig4a_peaks_at_transverse_modes_2_and_6_and_pumping_is_minor(plant5):
    """The paper's reading of Fig. 4a: the highest SPL at modes 2 and 6 (transverse), no peak at the
    radial modes 3, 5, 8, and a pumping-mode part that is minor above the low-frequency range."""
    f = np.geomspace(20.0, 3000.0, 3000)
    c = plant5.spl_curve(f, 200.0)
    md = plant5.undamped_modes
    assert md.kinds[0] == PUMPING and md.kinds[1] == TRANSVERSE and md.kinds[5] == TRANSVERSE
    s = c.spl_db
    peaks = np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] > s[2:])) + 1
    top2 = np.sort(f[peaks[np.argsort(s[peaks])[-2:]]])
    # damped peaks sit within a few % of the undamped frequencies (modal damping ratios 4-8 %)
    assert np.allclose(top2, md.frequencies_hz[[1, 5]], rtol=0.05)
    band = f >= 300.0
    assert np.all(c.spl_db[band] - c.spl_pumping_db[band] >= 10.0)


# ------------------------------------------------------------------------ rational pressure model
def test_rational_pressure_model_error_is_as_stated_and_converges(plant5):
    model = plant5.model
    errs = []
    for order in (1, 2, 3):
        rp = plant5.rational_pressure(pade_order=order)
        errs.append((rp.max_error_db, rp.max_phase_error_deg))
    # Pade (m, m) phase error ~ (w tau)^(2m+1): each order gains orders of magnitude
    assert errs[0][0] > 10 * errs[1][0] > 100 * errs[2][0]
    assert errs[0][1] > 10 * errs[1][1] > 100 * errs[2][1]
    rp = plant5.rational_pressure()  # default order 3: documented 3.9e-5 dB, 2.6e-4 deg; bound x25
    assert rp.max_error_db < 1e-3 and rp.max_phase_error_deg < 1e-2
    # the common delay is the nearest source (an image point), not h_r / c0
    r, z = model.nodes(plant5.q0)
    rm, zm = 0.5 * (r[:-1] + r[1:]), 0.5 * (z[:-1] + z[1:])
    assert rp.delay == pytest.approx(np.min(np.hypot(rm, H_R - zm)) / C0, rel=1e-12)
    assert rp.delay < H_R / C0
    # the stated error, checked on the state-space object itself (python-control's evaluation)
    sys = rp.system
    assert sys.input_labels == ["dV", "dF"] and sys.output_labels == ["p_advanced"]
    assert np.all(np.linalg.eigvals(sys.A).real < 0)
    f = la.frequency_grid(20.0, 3000.0, rp.check_points)  # the grid of the statement (2000 points)
    omega = 2 * np.pi * f
    approx = _ss_response(rp.system, omega)[:, 0, 0] * np.exp(-1j * omega * rp.delay)
    exact = plant5.pressure_response(f).frdata[0, 0]
    err_db = np.max(np.abs(20 * np.log10(np.abs(approx / exact))))
    err_deg = np.max(np.abs(np.degrees(np.angle(approx / exact))))
    err_rel = np.max(np.abs(approx - exact)) / np.max(np.abs(exact))
    # equal to the statement up to the state-space evaluation round-off (cond(A) ~ 6e8: ~1e-8 relative)
    assert err_db == pytest.approx(rp.max_error_db, abs=1e-6)
    assert err_deg == pytest.approx(rp.max_phase_error_deg, abs=1e-5)
    assert err_rel == pytest.approx(rp.max_relative_error, abs=1e-7)
    # on another grid the relative error (no division by notch depths) stays within the statement:
    # 2000 points resolve the sharpest features (measured: 4.42e-7, and 4.43e-7 on 20000 points)
    f = np.geomspace(21.0, 2990.0, 97)
    omega = 2 * np.pi * f
    approx = _ss_response(rp.system, omega)[:, 0, 0] * np.exp(-1j * omega * rp.delay)
    exact = plant5.pressure_response(f).frdata[0, 0]
    assert np.max(np.abs(approx - exact)) / np.max(np.abs(exact)) <= 1.2 * rp.max_relative_error


def test_rational_pressure_with_disc_radiation(plant3):
    rp = plant3.rational_pressure(disc=True)
    f = np.geomspace(20.0, 3000.0, 60)
    omega = 2 * np.pi * f
    approx = _ss_response(rp.system, omega)[:, 0, 0] * np.exp(-1j * omega * rp.delay)
    exact = plant3.pressure_response(f, disc=True).frdata[0, 0]
    assert np.max(np.abs(20 * np.log10(np.abs(approx / exact)))) < 1e-3  # the documented bound
    with pytest.raises(la.AnalysisInputError, match="Pade order 0"):
        plant3.rational_pressure(pade_order=0)


# ------------------------------------------------------------------------ named signals
@pytest.mark.filterwarnings("ignore:Unused:UserWarning")  # interconnect notes the outputs we leave open
def test_python_control_objects_carry_named_signals(plant3):
    sys = plant3.state_space()
    assert sys.input_labels == ["dV", "dF"]
    assert sys.state_labels == ["dq.r[1]", "dq.z[1]", "dq.r[2]", "dq.z[2]", "dq.z[3]",
                                "dv.r[1]", "dv.z[1]", "dv.r[2]", "dv.z[2]", "dv.z[3]"]
    assert sys.output_labels == ["dz_disc", "v_r[1]", "v_z[1]", "v_r[2]", "v_z[2]", "v_z[3]",
                                 "v_n[1]", "v_n[2]", "v_n[3]", "Q", "i_mot"]
    # a user can wire the named outputs into other python-control blocks
    gain = control.tf([2.0], [1.0], inputs="Q", outputs="y")
    ic = control.interconnect([sys, gain], inplist=["dV"], outlist=["y"])
    w = 2 * np.pi * 100.0
    assert complex(np.squeeze(ic(1j * w))) == pytest.approx(2.0 * sys(1j * w)[sys.output_labels.index("Q"), 0], rel=1e-10)
    for frd in (plant3.disc_response([100.0]), plant3.pressure_response([100.0]), plant3.admittance_response([100.0])):
        assert isinstance(frd, control.FrequencyResponseData)
    assert plant3.disc_response([100.0]).output_labels == ["dz_disc"]
    assert la.modal_form(sys).system.output_labels == sys.output_labels


# ------------------------------------------------------------------------ input checks
@pytest.mark.parametrize("args, match", [
    ((0.0, 3000.0, 10), "fmin = 0.0 Hz must be > 0"),
    ((100.0, 100.0, 10), "fmax = 100.0 Hz must be > fmin"),
    ((20.0, 3000.0, 0), "points = 0 must be an integer >= 1"),
])
def test_frequency_grid_errors(args, match):
    with pytest.raises(la.AnalysisInputError, match=match) as info:
        la.frequency_grid(*args)
    assert isinstance(info.value, ConedeaError)


@pytest.mark.parametrize("text", ["", "100,,200", "100,abc", "100,-5", "nan"])
def test_frequency_list_errors(text):
    with pytest.raises(la.AnalysisInputError):
        la.parse_frequencies(text)


def test_frequency_list_parses():
    assert la.parse_frequencies("100, 400,2000").tolist() == [100.0, 400.0, 2000.0]


# ------------------------------------------------------------------------ command line
def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_spl_json(capsys):
    code, out, err = _run(capsys, ["spl", "--bias", "1500", "--amplitude", "200", "--freqs", "100,400,2000", "--json"])
    assert code == 0 and err == ""
    res = json.loads(out)
    assert res["frequency_hz"] == [100.0, 400.0, 2000.0]
    assert len(res["spl_db"]) == len(res["spl_pumping_db"]) == 3
    assert res["disc_radiation"] is False
    code, out, _ = _run(capsys, ["spl", "--amplitude", "400", "--freqs", "100,400,2000", "--json"])
    doubled = json.loads(out)
    # +6.02 dB per doubling of the amplitude (linearity), to JSON's round-trip precision
    assert np.allclose(np.subtract(doubled["spl_db"], res["spl_db"]), 20 * np.log10(2), atol=1e-9)


def test_cli_spl_grid_disc_and_plot(capsys, tmp_path):
    png = tmp_path / "spl.png"
    code, out, _ = _run(capsys, ["spl", "--fmin", "20", "--fmax", "3000", "--points", "7", "--disc",
                                 "--elements", "3", "--plot", str(png), "--json"])
    assert code == 0
    res = json.loads(out)
    assert len(res["frequency_hz"]) == 7 and res["disc_radiation"] is True and res["elements"] == 3
    assert png.stat().st_size > 1000
    code, out, _ = _run(capsys, ["spl", "--bias", "1000", "--bias", "1500", "--points", "5", "--json",
                                 "--plot", str(tmp_path / "family.png")])
    res = json.loads(out)
    assert code == 0 and [c["bias_V"] for c in res["curves"]] == [1000.0, 1500.0]


@pytest.mark.parametrize("output, unit", [("disc", "m/V"), ("pressure", "Pa/V"), ("current", "S")])
def test_cli_bode(capsys, tmp_path, output, unit):
    png = tmp_path / f"{output}.png"
    code, out, _ = _run(capsys, ["bode", "--bias", "1500", "--output", output, "--points", "9",
                                 "--plot", str(png), "--json"])
    assert code == 0 and png.stat().st_size > 1000
    res = json.loads(out)
    assert res["unit"] == unit and len(res["magnitude"]) == len(res["phase_deg"]) == 9
    assert all(m > 0 for m in res["magnitude"])


@pytest.mark.parametrize("argv, fragment", [
    (["spl", "--fmin", "0"], "fmin = 0.0 Hz must be > 0"),
    (["spl", "--fmin", "100", "--fmax", "50"], "fmax = 50.0 Hz must be > fmin"),
    (["spl", "--points", "0"], "--points"),
    (["spl", "--freqs", "100,x"], "'x'"),
    (["spl", "--freqs", "100", "--fmax", "200"], "--freqs cannot be combined with --fmax"),
    (["spl", "--amplitude", "0"], "amplitude Va = 0.0 V"),
    (["spl", "--method", "lu"], "--method"),
    (["bode", "--output", "speed"], "--output"),
    (["bode", "--freqs", "-3"], "must be finite and > 0"),
])
def test_cli_bad_input_exits_2_with_one_line(capsys, argv, fragment):
    code, out, err = _run(capsys, argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and fragment in err


def test_bode_data_is_the_frd_with_the_propagation_delay_removed(plant3):
    f = np.geomspace(20.0, 3000.0, 200)
    bd = la.bode_data(plant3, "pressure", f)
    frd = plant3.pressure_response(f).frdata[0, 0]
    assert np.array_equal(bd.response, frd) and bd.delay_removed == pytest.approx(H_R / C0)
    # the excess phase (delay h_r/c0 removed) is what is left: e^{j w h_r/c0} p, unwrapped
    ref = np.angle(frd * np.exp(1j * 2 * np.pi * f * H_R / C0))
    assert np.allclose(np.exp(1j * np.radians(bd.phase_deg)), np.exp(1j * ref))
    assert np.all(np.abs(np.diff(bd.phase_deg)) < 180.0)
    disc = la.bode_data(plant3, "disc", f)
    assert disc.delay_removed == 0.0 and disc.unit == "m/V"
    with pytest.raises(la.AnalysisInputError, match="unknown Bode output 'speed'"):
        la.bode_data(plant3, "speed", f)
