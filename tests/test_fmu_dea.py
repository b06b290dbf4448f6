"""The DEA dynamics FMU alone: statics, step response, state, reset, bad input (built with n = 5)."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from conedea_plant import ConeDEA, default_parameters
from conedea_plant.statics import equilibrium

from conedea.cosim.fmu_build import SPELLING, UNITS

H48 = 1.0 / 48000.0
DISCARD = 2


def test_every_fmu_validates_clean(fmus):
    assert set(fmus) == {"ConeDEADynamics", "ConeDEARadiator", "ConeDEASpeaker", "ConeDEADriverSine",
                         "ConeDEADriverSqrtSine", "ConeDEADriverSweep", "ConeDEADriverWav", "ConeDEADriverTwoTone"}
    for name, path in fmus.items():
        assert validate_fmu(str(path)) == [], name


def test_build_is_deterministic(fmus, tmp_path):
    import build_fmu

    again = build_fmu.build(elements=5, out=tmp_path)
    for path in again:
        assert path.read_bytes() == fmus[path.stem].read_bytes(), path.name


def test_elements_fixed_at_build_time(tmp_path):
    import build_fmu
    from fmpy import read_model_description

    paths = {p.stem: p for p in build_fmu.build(elements=3, out=tmp_path)}
    for name in ("ConeDEADynamics", "ConeDEARadiator", "ConeDEASpeaker"):
        md = read_model_description(str(paths[name]))
        names = {v.name for v in md.modelVariables}
        assert "a_n[3]" in names and "a_n[4]" not in names
        assert "n = 3" in md.description


def test_constant_voltage_settles_on_static_equilibrium(fmus):
    model = ConeDEA(default_parameters())
    eq = equilibrium(model, 1500.0)
    r, z = eq.nodes
    # start at the 1000 V equilibrium, then hold 1500 V until the slowest mode (the pumping mode,
    # decay rate ~ B_zn / (2 M_e) = 65 1/s, plus the membrane's viscosity) has decayed
    inputs = np.array([(0.0, 1000.0, 0.0), (1e-9, 1500.0, 0.0)],
                      dtype=[("time", float), ("V", float), ("F_ext", float)])
    res = simulate_fmu(str(fmus["ConeDEADynamics"]), start_time=0.0, stop_time=0.4, output_interval=1e-4,
                       start_values={"V": 1000.0, "rtol": 1e-8}, input=inputs,
                       output=["z_disc", "v_disc", "r[1]", "z[1]", "C"])
    last = res[-1]
    # e^{-65 * 0.4} ~ 5e-12 of the ~0.5 mm step remains, far below the Newton tolerance of statics
    # (relative 1e-10) and the integrator's 1e-8: 1e-9 m is 1e-7 of the disc travel.
    assert last["z_disc"] == pytest.approx(eq.z_disc, abs=1e-9)
    assert last["r[1]"] == pytest.approx(r[1], abs=1e-9)
    assert last["z[1]"] == pytest.approx(z[1], abs=1e-9)
    assert abs(last["v_disc"]) < 1e-7
    assert last["C"] == pytest.approx(eq.capacitance, rel=1e-7)


def test_initial_state_is_equilibrium_at_initial_voltage(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1200.0})
    eq = equilibrium(ConeDEA(default_parameters()), 1200.0)
    z, v = s.get(["z_disc", "v_disc"])
    assert z == pytest.approx(eq.z_disc, abs=1e-12)  # the same core routine computes both
    assert v == 0.0


@pytest.mark.parametrize("method", [1, 2])
def test_voltage_step_matches_in_process_integration(fmus, method):
    rtol = 1e-6
    model = ConeDEA(default_parameters())
    N = model.N
    eq = equilibrium(model, 1500.0)
    n_steps = 96
    inputs = np.array([(0.0, 2000.0, 0.0)], dtype=[("time", float), ("V", float), ("F_ext", float)])
    names = ["z_disc", "v_disc"] + [f"r[{j}]" for j in range(1, 5)] + [f"z[{j}]" for j in range(1, 5)]
    # initialise at 1500 V, then the input jumps to 2000 V from the first step on
    from conftest import Slave
    s = Slave(fmus["ConeDEADynamics"], {"V": 1500.0, "rtol": rtol, "method": method})
    s.set({"V": 2000.0})
    out = []
    for _ in range(n_steps):
        s.step(H48)
        out.append(s.get(names))
    s.close()
    out = np.array(out)
    T = n_steps * H48
    t_eval = H48 * np.arange(1, n_steps + 1)
    sol = solve_ivp(lambda t, x: model.rhs(t, x, (2000.0, 0.0)), (0.0, T),
                    np.concatenate([eq.q, np.zeros(N)]), method="Radau", rtol=1e-11,
                    atol=1e-15, t_eval=t_eval,
                    jac=lambda t, x: model.rhs_jacobian(t, x, (2000.0, 0.0)).toarray())
    q_ref = sol.y[:N]
    ref = np.column_stack([q_ref[N - 1], sol.y[2 * N - 1]] + [q_ref[2 * (j - 1)] for j in range(1, 5)]
                          + [q_ref[2 * (j - 1) + 1] for j in range(1, 5)])
    # Error control bounds the local error per step at rtol; the global error over the ~100-300
    # steps of this 2 ms transient accumulates to at most ~100 rtol (measured 3-60 rtol): positions
    # relative to the membrane span r_o - r_i, the disc velocity relative to its peak.
    span = model.params.r_o - model.params.r_i
    pos = np.r_[0, 2:10]
    assert np.max(np.abs(out[:, pos] - ref[:, pos])) <= 100 * rtol * span
    assert np.max(np.abs(out[:, 1] - ref[:, 1])) <= 100 * rtol * np.max(np.abs(ref[:, 1]))


def test_fmu_state_roll_back_gives_identical_outputs(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    names = ["z_disc", "v_disc", "a_n[1]", "a_n[5]", "C", "Q", "i"]
    for k in range(5):
        s.set({"V": 1500.0 + 100 * k})
        s.step(H48)
    state = s.fmu.getFMUstate()
    t_saved = s.t
    first = []
    for k in range(10):
        s.set({"V": 1500.0 + 300.0 * np.sin(k)})
        s.step(H48)
        first.append(s.get(names))
    s.fmu.setFMUstate(state)
    s.t = t_saved
    second = []
    for k in range(10):
        s.set({"V": 1500.0 + 300.0 * np.sin(k)})
        s.step(H48)
        second.append(s.get(names))
    s.fmu.freeFMUstate(state)
    assert first == second  # bit for bit: the integrator state and its step size are restored


def test_reset_restarts_from_scratch(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    fresh = s.get(["z_disc", "C"])
    s.set({"V": 2500.0})
    for _ in range(20):
        s.step(H48)
    assert s.get(["z_disc"])[0] != fresh[0]
    s.fmu.reset()
    s._init({"V": 1500.0}, 0.0)
    assert s.get(["z_disc", "C"]) == fresh


def test_two_instances_and_two_fmus_in_one_process(slave_factory, fmus):
    a = slave_factory(fmus["ConeDEADynamics"], {"V": 1000.0}, instance_name="a")
    b = slave_factory(fmus["ConeDEADynamics"], {"V": 2000.0}, instance_name="b")
    r = slave_factory(fmus["ConeDEARadiator"], {}, instance_name="r")
    za, zb = a.get(["z_disc"])[0], b.get(["z_disc"])[0]
    model = ConeDEA(default_parameters())
    assert za == pytest.approx(equilibrium(model, 1000.0).z_disc, abs=1e-12)
    assert zb == pytest.approx(equilibrium(model, 2000.0).z_disc, abs=1e-12)
    for _ in range(3):
        a.step(H48)
        b.step(H48)
        r.step(H48)
    assert a.get(["z_disc"])[0] == pytest.approx(za, abs=1e-12)  # each stays at its own equilibrium
    assert b.get(["z_disc"])[0] == pytest.approx(zb, abs=1e-12)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_input_is_discarded_with_a_message(slave_factory, fmus, bad):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    s.step(H48)
    before = s.get(["z_disc", "v_disc"])
    s.set({"V": bad})
    with pytest.raises(FMICallException) as info:
        s.step(H48)
    assert info.value.status == DISCARD
    assert any("V = " in m and "not finite" in m for m in s.messages)
    assert s.get(["z_disc", "v_disc"]) == before  # the state is left as it was
    s.set({"V": 1500.0})
    s.step(H48)  # the master can go on after fixing the input


def test_bad_parameter_is_reported_by_name(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"C10": -5.0, "rtol": 2.0})
    assert any("C10 = -5" in m for m in s.messages)
    with pytest.raises(FMICallException) as info:
        s.step(H48)
    assert info.value.status == DISCARD
    assert any("cannot step" in m and "C10" in m for m in s.messages)


def test_folding_element_is_discarded_with_a_message(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0})
    # far beyond the electromechanical instability the Maxwell stress exceeds the membrane's
    # tension: the first communication point after it refuses the compressed membrane (before
    # an element turns back outwards, r_k >= r_{k-1}, which a single long step shows below)
    s.set({"V": 15000.0})
    with pytest.raises(FMICallException) as info:
        for _ in range(2000):
            s.step(1e-4)
    assert info.value.status == DISCARD
    assert any("discarded" in m and "loss of tension" in m and "element" in m for m in s.messages), s.messages[-3:]
    s.set({"V": 30000.0})
    with pytest.raises(FMICallException):
        s.step(1e-3)
    assert any("discarded" in m and "element" in m and "folded" in m for m in s.messages), s.messages[-3:]


def test_model_descriptions_declare_names_units_and_table1_starts(fmus):
    from fmpy import read_model_description

    from conedea_plant.parameters import SPECS

    md = read_model_description(str(fmus["ConeDEADynamics"]))
    by_name = {v.name: v for v in md.modelVariables}
    table1 = default_parameters()
    for spec in SPECS:
        if spec.name == "n":
            assert int(by_name["n"].start) == 5 and by_name["n"].variability == "constant"
            continue
        if not spec.fmu and spec.name not in by_name:  # a fidelity parameter this FMU does not model
            continue
        v = by_name[spec.name]
        assert v.causality == "parameter" and v.variability == "fixed"
        assert v.unit == SPELLING.get(spec.unit, spec.unit) and spec.description in v.description
        assert float(v.start) == getattr(table1, spec.name)
    assert by_name["a_n[1]"].unit == "m/s2" and by_name["i"].unit == "A"
    rad = {v.name: v for v in read_model_description(str(fmus["ConeDEARadiator"])).modelVariables}
    assert rad["p"].unit == "Pa" and rad["h_r"].unit == "m"


def test_current_is_d_cv_dt(slave_factory, fmus):
    """The mean current over a step against V dC/dt of an independent Radau solution."""
    model = ConeDEA(default_parameters())
    N = model.N
    eq = equilibrium(model, 1500.0)
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 1500.0, "rtol": 1e-8})
    s.set({"V": 2000.0})
    s.step(H48)
    i_jump, C1 = s.get(["i", "C"])
    # the first step carries the jump of the charge: (C(t1) 2000 V - C(t0) 1500 V) / h
    assert i_jump == pytest.approx((C1 * 2000.0 - eq.capacitance * 1500.0) / H48, rel=1e-9)
    sol = solve_ivp(lambda t, x: model.rhs(t, x, (2000.0, 0.0)), (0.0, 40 * H48),
                    np.concatenate([eq.q, np.zeros(N)]), method="Radau", rtol=1e-11, atol=1e-15,
                    dense_output=True, jac=lambda t, x: model.rhs_jacobian(t, x, (2000.0, 0.0)).toarray())
    worst, scale = 0.0, 0.0
    for k in range(1, 40):
        s.step(H48)
        i_fmu = s.get(["i"])[0]
        x = sol.sol((k + 0.5) * H48)  # the mean over a step is the mid-step value to O(h^2)
        i_ref = 2000.0 * model.capacitance_gradient(x[:N]) @ x[N:]
        worst, scale = max(worst, abs(i_fmu - i_ref)), max(scale, abs(i_ref))
    # midpoint rule error h^2/24 |d^3(CV)/dt^3|: at most (w h)^2 / 24 ~ 1.5 % of the current for
    # the ~5 kHz membrane modes (w h ~ 0.6), far less for the dominant slow motion; measured
    # 2.7e-4, the bound 2e-3 keeps a margin of 7
    assert worst <= 2e-3 * scale


def test_initial_voltage_beyond_the_instability_is_reported(slave_factory, fmus):
    s = slave_factory(fmus["ConeDEADynamics"], {"V": 20000.0})
    assert any("initialisation failed" in m and "no stable equilibrium" in m for m in s.messages), s.messages
    with pytest.raises(FMICallException) as info:
        s.step(H48)
    assert info.value.status == DISCARD


def test_unit_definitions_are_consistent_si(fmus):
    """Every unit once, with SI base-unit exponents that obey the definitions of the derived units
    (N = kg m/s2, Pa = N/m2, J = N m = V C, F = C/V, Hz = 1/s), and every compound unit the sum of
    its parts; the model descriptions declare exactly those."""
    def dims(unit):
        return {k: e for k, e in UNITS[unit].items() if e and k != "factor"}

    def add(*terms):
        total = {}
        for sign, unit in terms:
            for k, e in UNITS[unit].items():
                if k != "factor":
                    total[k] = total.get(k, 0) + sign * e
        return {k: e for k, e in total.items() if e}

    assert dims("N") == add((1, "kg"), (1, "m/s2"))
    assert dims("Pa") == add((1, "N"), (-1, "m2"))
    assert add((1, "V"), (1, "C")) == add((1, "N"), (1, "m"))  # a joule both ways
    assert dims("F") == add((1, "C"), (-1, "V"))
    assert dims("C") == add((1, "A"), (1, "s"))
    assert dims("Hz") == add((-1, "s"))
    assert dims("m/s") == add((1, "m"), (-1, "s")) and dims("m/s2") == add((1, "m/s"), (-1, "s"))
    assert dims("m2") == add((1, "m"), (1, "m")) and dims("kg/m3") == add((1, "kg"), (-1, "m2"), (-1, "m"))
    assert dims("N/m") == add((1, "N"), (-1, "m")) and dims("F/m") == add((1, "F"), (-1, "m"))
    assert dims("Pa.s") == add((1, "Pa"), (1, "s")) and dims("kg/s") == add((1, "kg"), (-1, "s"))
    assert dims("V/m") == add((1, "V"), (-1, "m")) and dims("kg.m2") == add((1, "kg"), (1, "m2"))
    assert add((1, "Ohm"), (1, "A")) == dims("V")  # Ohm's law
    import xml.etree.ElementTree as ET
    import zipfile

    for name, path in fmus.items():
        root = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
        declared = {u.get("name"): {k: float(e) if k == "factor" else int(e)
                                    for k, e in u.find("BaseUnit").attrib.items()}
                    for u in root.iter("Unit")}
        used = {r.get("unit") for r in root.iter("Real") if r.get("unit")}
        assert used == set(declared), name
        assert all(declared[u] == UNITS[u] for u in declared), name


def test_limits_enumerations_and_default_experiment(fmus):
    from fmpy import read_model_description

    md = read_model_description(str(fmus["ConeDEADynamics"]))
    v = {x.name: x for x in md.modelVariables}
    # min from the parameter table's bounds (inclusive in FMI: a strict "> 0" gives 0), nominal Table 1
    assert float(v["lambda_p"].min) == 1.0 and float(v["t0"].min) == 0.0 and float(v["eta"].min) == 0.0
    assert v["C20"].min is None and v["l_e"].min is None  # bounds "finite"
    assert float(v["rho_e"].nominal) == 1230.0 and float(v["r_i"].nominal) == 16.5e-3
    assert (float(v["rtol"].min), float(v["rtol"].max)) == (1e-14, 0.1)
    method = v["method"]
    assert method.type == "Enumeration"
    assert [(i.name, int(i.value)) for i in method.declaredType.items] == [("trbdf2", 1), ("esdirk3", 2)]
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.tolerance)) == (0.0, 0.1, 1e-4)
    assert float(ex.stepSize) * 1e9 == round(float(ex.stepSize) * 1e9)  # whole nanoseconds (libcosim)
    sweep = {x.name: x for x in read_model_description(str(fmus["ConeDEADriverSweep"])).modelVariables}
    assert [i.name for i in sweep["mapping"].declaredType.items] == ["sine", "sqrt"]
