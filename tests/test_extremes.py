"""The model where it is hardest (issue 7): each case is either stable and accurate against a
reference, or refused with a clear message, never a silent wrong number or a hang.

- n = 1, 2 and 400 elements;
- the bias up to the limit point of the static equilibrium, and just beyond it;
- sine drive with Va = V0 (V touches zero) and Va > V0, square-rooted drive at Va = V0;
- frequencies up to 20 kHz (a warning where the elements cannot resolve them);
- communication steps from 1 us to 1 ms; the radiator's delay shorter than one step;
- no damping for 10 s of simulated time;
- a ten times thinner or stiffer membrane, a ten times lighter disc.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conedea_plant import ConeDEA, ConedeaError
from conedea_plant.errors import EquilibriumError
from conedea_plant.integrator import DeaIntegrator
from conedea_plant.linear import linearize, modes
from conedea_plant.periodic import PeriodicError, periodic_steady_state
from conedea_plant.statics import equilibrium, limit_point

from conftest import Slave, radau_from_periodic_state

V0 = 1500.0


def radau(model, x0, V, T, t_eval=None):
    """The reference: scipy's Radau IIA (order 5) with the analytic Jacobian at a tight tolerance
    (rtol 1e-10, atol 1e-13: within 1e-16 m of rtol 1e-11, atol 1e-15, which costs 100 times more
    for the stiff membrane; the checks below allow 1e-4 of the ~20 mm span, i.e. 2e-6 m)."""
    sol = solve_ivp(lambda t, x: model.rhs(t, x, (V, 0.0)), (0.0, T), x0, method="Radau", rtol=1e-10,
                    atol=1e-13, t_eval=[T] if t_eval is None else t_eval,
                    jac=lambda t, x: model.rhs_jacobian(t, x, (V, 0.0)).toarray())
    assert sol.success
    return sol


def step_response_matches_radau(model, V_start, V_end, T=1e-3, rtol=1e-6, h=1e-4):
    """Release the equilibrium at ``V_start`` under ``V_end``: DeaIntegrator against Radau after ``T``."""
    eq = equilibrium(model, V_start)
    it = DeaIntegrator(model, eq.q, rtol=rtol)
    for _ in range(int(round(T / h))):
        it.step(h, V_end)
    ref = radau(model, np.concatenate([eq.q, np.zeros(model.N)]), V_end, T).y[:, -1]
    span = model.params.r_o - model.params.r_i
    # the integrator's global error over a transient of ~100-300 internal steps stays within
    # ~100 rtol of the membrane span (measured 3-60 rtol in tests/test_fmu_dea.py)
    assert np.max(np.abs(it.state.q - ref[:model.N])) <= 100 * rtol * span
    return it, ref


# ------------------------------------------------------------------------------ n = 1, 2, 400
def pumping_reference(params):
    """Mass and stiffness of the one-element model's single coordinate z_n, computed without the
    model's mass matrix or Hessian: the kinetic energy of Eq. 4 by quadrature (the membrane's
    velocity grows linearly from 0 at the frame to z_n' at the disc), the stiffness by a
    five-point second difference of the potential Pi(z_n) = U_m - V0^2 C/2."""
    model = ConeDEA(params.replace(n=1))
    x, w = np.polynomial.legendre.leggauss(6)
    Ro, Ri = params.r_o, params.r_i
    R = 0.5 * (Ro + Ri) + 0.5 * (Ro - Ri) * x
    s = (Ro - R) / (Ro - Ri)
    mu = params.rho_e * params.t0 / params.lambda_p**2
    mass = params.M_e + mu * np.sum(w * 0.5 * (Ro - Ri) * s**2 * 2 * np.pi * R)
    z = equilibrium(model, V0).z_disc
    d = 1e-4  # [m], 1 % of z: truncation ~ d^4 Pi^(6) / 90, round-off ~ 1e-16 Pi / d^2: both < 1e-8 K
    Pi = [model.potential(np.array([z + k * d]), V0, want_hessian=False)[0] for k in (-2, -1, 0, 1, 2)]
    stiffness = (-Pi[0] + 16 * Pi[1] - 30 * Pi[2] + 16 * Pi[3] - Pi[4]) / (12 * d * d)
    return mass, stiffness


def test_one_element_pumping_mode_against_its_mass_and_stiffness(table1):
    mass, stiffness = pumping_reference(table1)
    model = ConeDEA(table1.replace(n=1))
    md = modes(linearize(model, V0))
    assert md.kinds == ("pumping",) and md.frequencies_hz.size == 1
    f = md.frequencies_hz[0]
    # the quadrature is exact (a cubic integrand) and the difference good to ~1e-8 (see above)
    assert f == pytest.approx(math.sqrt(stiffness / mass) / (2 * math.pi), rel=1e-6)
    # the disc alone is a lower bound of the moving mass, the disc plus the whole membrane an upper
    m_membrane = table1.membrane_mass
    assert math.sqrt(stiffness / (table1.M_e + m_membrane)) < 2 * math.pi * f < math.sqrt(stiffness / table1.M_e)
    # the pumping mode is the disc on the spring and the membrane's axial stiffness, which one
    # element already carries: within 1 % of the converged n = 200 value (measured 0.3 %)
    f200 = modes(linearize(ConeDEA(table1.replace(n=200)), V0), count=1).frequencies_hz[0]
    assert f == pytest.approx(f200, rel=1e-2)


@pytest.fixture(scope="module")
def converged(table1):
    """Disc position at V0 and the first transverse mode for n = 5 and 200 (the second-order
    constant C of ``x_n - x_200 ~ C / n^2``, measured by tests/test_convergence.py)."""
    out = {}
    for n in (5, 200):
        model = ConeDEA(table1.replace(n=n))
        eq = equilibrium(model, V0)
        md = modes(linearize(model, V0, start=eq), count=8)
        out[n] = (eq.z_disc, md.frequencies_hz[[k == "transverse" for k in md.kinds]][0])
    return out


@pytest.mark.parametrize("n", [1, 2])
def test_one_and_two_elements_follow_the_second_order_error(table1, converged, n):
    """The coarsest models are no special case: their error is the asymptotic C / n^2 of the
    linear elements (C from n = 5 against n = 200)."""
    model = ConeDEA(table1.replace(n=n))
    eq = equilibrium(model, V0)
    (z5, f5), (z200, f200) = converged[5], converged[200]
    C_z = (z5 - z200) * 25 / (1 - 25 / 200**2)
    # measured: 8 % (n = 1) and 2 % (n = 2) off the asymptotic prediction; 20 % leaves a margin
    assert eq.z_disc - z200 == pytest.approx(C_z / n**2, rel=0.2)
    if n == 2:
        md = modes(linearize(model, V0, start=eq))
        assert md.kinds == ("pumping", "transverse", "radial")
        C_f = (f5 - f200) * 25 / (1 - 25 / 200**2)
        assert md.frequencies_hz[1] - f200 == pytest.approx(C_f / n**2, rel=0.2)  # measured 0.1 %
    # and the dynamics: a 500 V step integrated by DeaIntegrator against Radau
    step_response_matches_radau(model, V0, 2000.0)


@pytest.mark.slow  # 0.6-8 s: dense eigensolves of 799 coordinates
def test_four_hundred_elements_converge_at_second_order(table1):
    """n = 400 against n = 100 and 200: the successive differences shrink four-fold (order 2),
    so n = 400 is as accurate as the refinement predicts, not merely finite."""
    z, f = [], []
    for n in (100, 200, 400):
        model = ConeDEA(table1.replace(n=n))
        eq = equilibrium(model, V0)
        md = modes(linearize(model, V0, start=eq), count=8)
        z.append(eq.z_disc)
        f.append(md.frequencies_hz[[k == "transverse" for k in md.kinds]][:3])
    z, f = np.array(z), np.array(f)
    ratio_z = (z[1] - z[0]) / (z[2] - z[1])
    ratio_f = (f[1] - f[0]) / (f[2] - f[1])
    # order 2 gives 4; the observed orders of tests/test_convergence.py are 2 +- 0.15 (ratios 3.6-4.4)
    assert 3.6 < ratio_z < 4.4
    assert np.all((3.6 < ratio_f) & (ratio_f < 4.4)), ratio_f
    # a short step response of the 799-coordinate model stays within the integrator's tolerance
    eq = equilibrium(model, V0)
    it = DeaIntegrator(model, eq.q, rtol=1e-6)
    for _ in range(10):
        it.step(2e-5, 2000.0)
    ref = radau_banded_free_check(model, eq, 2000.0, 2e-4)
    assert np.max(np.abs(it.state.q - ref)) <= 100 * 1e-6 * (table1.r_o - table1.r_i)


def radau_banded_free_check(model, eq, V, T):
    """For n = 400 a dense Radau costs too much; the reference is the same integrator at a
    hundred times tighter tolerance (its error falls with rtol, tests/test_plant_integrator.py)."""
    it = DeaIntegrator(model, eq.q, rtol=1e-8)
    it.step(T, V)
    return it.state.q


# ------------------------------------------------------------------------------ the limit point
@pytest.fixture(scope="module")
def limit(model5):
    return limit_point(model5)


def test_the_limit_point_is_where_the_circumferential_stress_vanishes(model5, limit):
    V_L = limit.voltage
    assert "loss of tension" in limit.reason and "circumferential" in limit.reason
    # an independent locator: the smallest circumferential stress falls about linearly with V;
    # extrapolated to zero from 20 V and 10 V below the limit it lands within a volt of it
    # (the curvature over 10 V moves the root by ~0.1 V; the bisection's tolerance is 0.5 V)
    V = np.array([V_L - 20.0, V_L - 10.0])
    s = np.array([model5.element_stresses(equilibrium(model5, v, start=limit.last).q, v)[1].min() for v in V])
    root = V[1] - s[1] * (V[1] - V[0]) / (s[1] - s[0])
    assert abs(root - V_L) < 1.0
    # up to the limit the equilibrium is stable and its linearisation has positive modes
    md = modes(linearize(model5, V_L, start=limit.last))
    assert np.all(md.frequencies_hz > 0)
    print(f"\nlimit point: {V_L:.2f} V (+- {limit.tolerance:.2g} V), {limit.reason}; zero of the stress: {root:.2f} V")


def test_just_beyond_the_limit_is_refused_naming_the_voltage(model5, limit):
    with pytest.raises(EquilibriumError) as err:
        equilibrium(model5, limit.voltage + 1.0)
    text = str(err.value)
    assert f"V = {limit.voltage:.6g}"[:10] in text and "loss of tension" in text
    assert err.value.voltage_reached == pytest.approx(limit.voltage, abs=1.0)


def test_limits_command_reports_the_same_voltage(capsys, limit):
    from conedea.cli import main

    assert main(["limits", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["limit_voltage_V"] == pytest.approx(limit.voltage, abs=limit.tolerance)
    assert "circumferential" in res["reason"]


def test_dea_fmu_initialises_below_the_limit_and_refuses_beyond(slave_factory, fmus, model5, limit):
    below = slave_factory(fmus["ConeDEADynamics"], {"V": limit.voltage - 1.0})
    z = below.get(["z_disc"])[0]
    assert z == pytest.approx(equilibrium(model5, limit.voltage - 1.0).z_disc, abs=1e-12)  # same routine
    below.step(1e-4)  # and it steps
    beyond = slave_factory(fmus["ConeDEADynamics"], {"V": limit.voltage + 1.0})
    assert any("initialisation failed" in m and f"{limit.voltage:.6g}"[:6] in m for m in beyond.messages)


# ------------------------------------------------------------------------------ drives at the edge
def sine(Va, f):
    return lambda t: V0 + Va * np.sin(2 * np.pi * f * t)


def sqrt_sine(Va, f):
    return lambda t: np.sqrt(np.maximum(V0**2 + Va**2 + 2 * V0 * Va * np.sin(2 * np.pi * f * t), 0.0))


@pytest.mark.parametrize("name,drive", [("sine Va = V0", sine(V0, 400.0)), ("sine Va = 4/3 V0", sine(2000.0, 400.0)),
                                        ("sqrt Va = V0", sqrt_sine(V0, 400.0))])
def test_drives_that_touch_or_cross_zero_volts_have_a_periodic_steady_state(model5, name, drive):
    """The steady state is an orbit of the equations: Radau started on the harmonic-balance state
    returns to it one period later (as tests/test_periodic.py checks at Va = 600 V)."""
    f = 400.0
    sol = periodic_steady_state(model5, drive, f)
    N = model5.N
    T = 1 / f
    run = radau_from_periodic_state(model5, sol, drive, f)
    for k, tk in enumerate(run.t):
        q_hb = sol.coordinates(np.array([tk]))[0]
        # the series' truncation (16 harmonics; their tail is below 1e-6 of the motion here) and
        # Radau's 1e-10: 1e-6 of the vibration amplitude, as in tests/test_periodic.py
        assert np.max(np.abs(run.y[:N, k] - q_hb)) < 1e-6 * np.max(np.abs(sol.coefficients[1:]))
    # the membrane stays in tension all along (the solver refuses otherwise, see below)
    t = np.linspace(0, T, 64, endpoint=False)
    Q = sol.coordinates(t)
    assert min(min(s.min() for s in model5.element_stresses(q, v)) for q, v in zip(Q, drive(t))) > 0


@pytest.mark.parametrize("Va,f", [(3000.0, 400.0), (2700.0, 5.0)])
def test_a_drive_past_the_limit_is_refused_not_answered(model5, limit, Va, f):
    """Peaks of 4.5 kV and 4.2 kV exceed the 4.12 kV limit: the series converges, but through a
    compressed membrane (element 5, -95 kPa and -24 kPa), which the model cannot carry; refused."""
    assert V0 + Va > limit.voltage
    with pytest.raises(PeriodicError, match="loss of tension: the circumferential stress of element 5") as err:
        periodic_steady_state(model5, sine(Va, f), f)
    assert "V = 4" in str(err.value)  # names the voltage where it happens


@pytest.mark.parametrize("Va,refused", [(V0, False), (3000.0, True)])
def test_time_integration_refuses_a_compressed_membrane_too(model5, Va, refused):
    """The same drives in the time domain (the DEA FMU's integrator at 48 kHz, 5 ms from the
    equilibrium at V0): Va = V0 runs, Va = 3000 V stops at the first communication point with a
    compressed membrane, naming element, stress and voltage, the state left at the last good one."""
    from conedea_plant.integrator import LOST_TENSION, IntegrationError

    it = DeaIntegrator(model5, equilibrium(model5, V0).q, rtol=1e-6)
    h, f = 1 / 48000, 400.0
    volts = sine(Va, f)
    try:
        for k in range(240):
            it.step(h, float(volts((k + 1) * h)))
    except IntegrationError as exc:
        assert refused and exc.status == LOST_TENSION
        assert "loss of tension: the circumferential stress of element 5" in str(exc) and "V = 4" in str(exc)
        s1, s2 = model5.element_stresses(it.state.q, float(volts(k * h)))
        assert min(s1.min(), s2.min()) > 0  # the kept state is the last tensile one
    else:
        assert not refused


def test_square_rooted_drive_beyond_the_bias_is_refused(table1):
    from conedea.analysis.distortion import ThdError, thd_periodic

    with pytest.raises(ThdError, match="Va <= V0"):
        thd_periodic(table1, V0, 1600.0, 400.0, "sqrt")


# ------------------------------------------------------------------------------ up to 20 kHz
def test_spl_up_to_20_khz_is_finite_and_warns_beyond_the_resolved_modes(table1):
    from conedea.analysis.linear import LinearPlant, UnresolvedFrequencyWarning

    f = np.geomspace(20.0, 20000.0, 200)
    plant = LinearPlant.at_bias(ConeDEA(table1), V0)
    with pytest.warns(UnresolvedFrequencyWarning) as caught:
        curve = plant.spl_curve(f, 200.0)
    assert np.all(np.isfinite(curve.spl_db)) and np.all(np.isfinite(curve.spl_pumping_db))
    # the warning names the highest eigenfrequency of the full eigensolve and the fix
    top = modes(plant.lin).frequencies_hz[-1]
    text = str(caught[0].message)
    assert f"{top:.6g} Hz" in text and "--elements" in text
    n_needed = int(text.split("--elements ")[1].split()[0])
    # within the band the n = 5 model resolves, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnresolvedFrequencyWarning)
        plant.spl_curve(f[f < top], 200.0)
        # and the suggested refinement does resolve 20 kHz (the top frequency grows about as n)
        fine = LinearPlant.at_bias(ConeDEA(table1.replace(n=n_needed)), V0)
        assert np.all(np.isfinite(fine.spl_curve(f, 200.0).spl_db))
    assert fine.highest_mode_hz >= 20000.0


def test_spl_command_prints_the_warning_as_one_line_on_stderr(capsys):
    from conedea.cli import main

    code = main(["spl", "--fmax", "20000", "--points", "50", "--json"])
    out, err = capsys.readouterr()
    assert code == 0
    res = json.loads(out)  # stdout stays pure JSON
    assert np.all(np.isfinite(res["spl_db"]))
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("conedea: warning:") and "--elements" in lines[0]
    assert main(["spl", "--fmax", "3000", "--points", "5", "--json"]) == 0
    assert capsys.readouterr().err == ""  # 3 kHz is below the 3.78 kHz top mode of n = 5


# ------------------------------------------------------------------------------ communication steps
@pytest.fixture(scope="module")
def voltage_step_reference(table1):
    model = ConeDEA(table1)
    eq = equilibrium(model, V0)
    return radau(model, np.concatenate([eq.q, np.zeros(model.N)]), 2000.0, 4e-3).y[:, -1]


@pytest.mark.parametrize("h", [1e-6, 1e-5, 1e-4, 1e-3])
def test_communication_steps_from_1_us_to_1_ms(fmus, table1, voltage_step_reference, h):
    """A 500 V step held over 4 ms through the DEA FMU: the state at the end is the Radau solution
    for every communication step (the input is constant, so the step size is the integrator's
    business alone)."""
    names = ["z_disc", "v_disc"] + [f"r[{j}]" for j in range(1, 5)] + [f"z[{j}]" for j in range(1, 5)]
    rtol = 1e-6
    s = Slave(fmus["ConeDEADynamics"], {"V": V0, "rtol": rtol})
    try:
        s.set({"V": 2000.0})
        for _ in range(int(round(4e-3 / h))):
            s.step(h)
        got = np.array(s.get(names))
    finally:
        s.close()
    N = ConeDEA(table1).N
    ref = voltage_step_reference
    want = np.concatenate([[ref[N - 1], ref[2 * N - 1]], ref[0:8:2], ref[1:8:2]])
    span = table1.r_o - table1.r_i
    pos = np.r_[0, 2:10]
    # the integrator's global error: bounded by ~100 rtol of the span over a transient
    # (tests/test_fmu_dea.py); measured here at most 0.23 rtol of the span for positions and 8e-9 m/s
    # for the disc speed (~0.1 m/s peak) at every step size, so 10 rtol keeps a margin of 40
    assert np.max(np.abs(got[pos] - want[pos])) <= 10 * rtol * span
    assert abs(got[1] - want[1]) <= 10 * rtol * 0.1


def test_radiator_step_longer_than_the_sound_delay_is_a_clear_failure(fmus, table1, tmp_path):
    from conedea.cosim.master import CoSimulation, CoSimulationError
    from conedea.cosim.speaker import speaker_system

    folder = next(iter(fmus.values())).parent
    near = table1.replace(h_r=0.01)  # the shortest delay is about h_r/c0 = 29 us
    system = speaker_system(near, "sine", {"V0": V0, "Va": 200.0, "f": 400.0}, fmu_dir=folder)
    assert not system.termination  # a discard is a failure even from a slave that reports fmi2Terminated
    with pytest.raises(CoSimulationError) as err:
        CoSimulation(system).run(1e-3, 1e-4, record=[("radiator", "p")], output=tmp_path / "r.csv")
    exc = err.value
    assert exc.component == "radiator" and exc.status == 2  # fmi2Discard
    assert any("shortest sound delay" in line for line in exc.log)
    # a step below the delay runs (the pressure arrives after ~h_r/c0 and is finite)
    res = CoSimulation(system).run(1e-3, 1e-5, record=[("radiator", "p")])
    assert np.all(np.isfinite(res["radiator.p"])) and np.max(np.abs(res["radiator.p"])) > 0


# ------------------------------------------------------------------------------ no damping for 10 s
@pytest.mark.slow
def test_ten_seconds_without_damping_keep_the_energy(table1):
    """eta = B_zn = 0, released from the 1500 V equilibrium under 2000 V: the motion goes on for
    10 s (500 000 internal steps) and K + U_m - V^2 C/2 stays at its start."""
    model = ConeDEA(table1.replace(eta=0.0, B_zn=0.0))
    V, rtol, h = 2000.0, 1e-6, 1e-4
    eq = equilibrium(model, V0)
    it = DeaIntegrator(model, eq.q, rtol=rtol, h_max=1e-3)
    E0 = model.energy(np.concatenate([eq.q, np.zeros(model.N)]), V)
    drift, K_first, K_last = 0.0, 0.0, 0.0
    steps = int(round(10.0 / h))
    for k in range(steps):
        it.step(h, V)
        if k % 10 == 0:
            st = it.state
            drift = max(drift, abs(model.energy(np.concatenate([st.q, st.v]), V) - E0))
            K = model.kinetic_energy(st.v)
            if k < steps // 10:
                K_first = max(K_first, K)
            elif k >= steps - steps // 10:
                K_last = max(K_last, K)
    accepted = it.state.stats[0]
    # each accepted step's local error is below rtol of the state, so the energy it exchanges
    # (at most the peak kinetic energy) changes by at most ~rtol per step: the bound
    # accepted * rtol * K_max. Measured: 1.05e4 rtol K_max after 4.8e5 steps (a margin of 46);
    # the L-stable method only loses energy, it never gains it
    assert drift <= accepted * rtol * K_first
    assert drift <= 0.05 * K_first  # and in absolute terms: under 5 % of the energy in motion (1 %)
    # the oscillation is still there in the last second: not damped away by the method
    assert K_last >= 0.9 * K_first
    print(f"\nno damping, 10 s: drift {drift:.3g} J = {drift / K_first:.3g} K_max after {accepted:.0f} steps")


# ------------------------------------------------------------------------------ extreme parameters
def scaled_modes(params, V):
    model = ConeDEA(params)
    eq = equilibrium(model, V)
    return model, eq, modes(linearize(model, V, start=eq))


def test_thin_membrane_is_an_exact_similarity_and_stable_alone(table1):
    """t0/10 at V/10 (the same field): every membrane force falls ten-fold. With the spring, the
    disc mass and its damping scaled alike the model is the same up to a factor: identical
    equilibrium and frequencies, ten times the capacitance. Alone (spring and disc as they are)
    the spring wins: the disc moves towards the spring's free position l_e."""
    _, eq, md = scaled_modes(table1, V0)
    thin_all = table1.replace(t0=table1.t0 / 10, k_e=table1.k_e / 10, M_e=table1.M_e / 10, B_zn=table1.B_zn / 10)
    _, eq_s, md_s = scaled_modes(thin_all, V0 / 10)
    # Newton's tolerance (1e-10 of the reference force) on both sides
    np.testing.assert_allclose(eq_s.q, eq.q, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(md_s.frequencies_hz, md.frequencies_hz, rtol=1e-8)
    assert eq_s.capacitance == pytest.approx(10 * eq.capacitance, rel=1e-8)
    thin = table1.replace(t0=table1.t0 / 10)
    model, eq_t, md_t = scaled_modes(thin, V0 / 10)
    assert eq.z_disc < eq_t.z_disc < table1.l_e
    assert np.all(md_t.frequencies_hz > 0)
    step_response_matches_radau(model, V0 / 10, 2000.0 / 10)


def test_stiffer_membrane_raises_the_frequencies_by_about_sqrt_10(table1):
    """Yeoh constants x10: with the spring x10 and V x sqrt(10) every force grows ten-fold at the
    same geometry, so the frequencies grow by exactly sqrt(10). Alone the stiffer membrane pulls
    the disc back towards the baffle and its membrane modes rise by about sqrt(10)."""
    _, eq, md = scaled_modes(table1, V0)
    stiff = dict(C10=10 * table1.C10, C20=10 * table1.C20, C30=10 * table1.C30)
    _, eq_s, md_s = scaled_modes(table1.replace(**stiff, k_e=10 * table1.k_e), V0 * math.sqrt(10))
    np.testing.assert_allclose(eq_s.q, eq.q, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(md_s.frequencies_hz, math.sqrt(10) * md.frequencies_hz, rtol=1e-8)
    model, eq_t, md_t = scaled_modes(table1.replace(**stiff), V0)
    assert 0 < eq_t.z_disc < eq.z_disc
    assert np.all(md_t.frequencies_hz[: md.frequencies_hz.size] > md.frequencies_hz)
    tr = md.frequencies_hz[[k == "transverse" for k in md.kinds]][:3]
    tr_t = md_t.frequencies_hz[[k == "transverse" for k in md_t.kinds]][:3]
    # the flatter cone shifts the ratio off sqrt(10): measured 0.93-0.95 sqrt(10)
    np.testing.assert_allclose(tr_t / tr, math.sqrt(10), rtol=0.15)
    step_response_matches_radau(model, V0, 2000.0)


def test_lighter_disc_leaves_the_statics_and_bounds_the_frequencies(table1):
    """M_e/10: the statics do not see the mass (identical equilibrium). The new mass matrix M'
    satisfies M/10 <= M' <= M, so by Courant-Fischer every eigenfrequency rises, by at most sqrt(10)."""
    _, eq, md = scaled_modes(table1, V0)
    model, eq_l, md_l = scaled_modes(table1.replace(M_e=table1.M_e / 10), V0)
    np.testing.assert_array_equal(eq_l.q, eq.q)
    # eigh's round-off ~1e-12 relative either side of the bounds
    assert np.all(md_l.frequencies_hz >= md.frequencies_hz * (1 - 1e-10))
    assert np.all(md_l.frequencies_hz <= math.sqrt(10) * md.frequencies_hz * (1 + 1e-10))
    assert md_l.frequencies_hz[0] / md.frequencies_hz[0] > 2.8  # the pumping mode: measured 3.07
    step_response_matches_radau(model, V0, 2000.0)


def test_extreme_parameters_do_not_hide_a_limit(table1):
    """The stiffer membrane takes more voltage, the thinner one less: the limit point moves the
    way the Maxwell stress eps (V/t)^2 against the membrane stress says."""
    base = limit_point(ConeDEA(table1), tolerance=2.0).voltage
    stiff = limit_point(ConeDEA(table1.replace(C10=10 * table1.C10, C20=10 * table1.C20, C30=10 * table1.C30)),
                        tolerance=2.0).voltage
    thin = limit_point(ConeDEA(table1.replace(t0=table1.t0 / 10)), tolerance=2.0).voltage
    assert stiff > base > thin
    with pytest.raises(ConedeaError):
        equilibrium(ConeDEA(table1.replace(t0=table1.t0 / 10)), thin + 5.0)


def test_cosimulation_starts_on_the_equilibrium_of_the_initial_voltage(fmus, table1):
    """The master leaves initialisation in the component order with the outputs of the components
    already initialised: the DEA settles on the equilibrium at the driver's V(t0) = V0, at rest
    (it used to see the driver's 0 V of initialisation mode and start with a V0 step)."""
    from conedea.cosim.master import CoSimulation
    from conedea.cosim.speaker import speaker_system

    folder = next(iter(fmus.values())).parent
    system = speaker_system(table1, "sine", {"V0": V0, "Va": 5.0, "f": 400.0}, fmu_dir=folder)
    res = CoSimulation(system).run(10 * H48_STEP, H48_STEP, record=[("dea", "z_disc"), ("dea", "v_disc")])
    assert res["dea.z_disc"][0] == pytest.approx(equilibrium(ConeDEA(table1), V0).z_disc, abs=1e-12)
    assert res["dea.v_disc"][0] == 0.0
    # a 5 V sine moves the disc by micrometres, not by the 0.57 mm of a 0 -> 1.5 kV step
    assert np.ptp(res["dea.z_disc"]) < 1e-6


H48_STEP = 1.0 / 48000.0
