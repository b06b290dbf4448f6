"""The master as a generic FMI 2.0 master: every variable type connected and recorded, a slave's
request to terminate, on C FMUs of our own (tests/fmus/typed_blocks.c) whose outputs are closed-form
sequences of the step number."""

import csv

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv

from conedea.cosim.master import (ComponentSpec, Connection, CoSimulation, CoSimulationError, SystemDescriptionError,
                                  SystemSpec, check_system)


H = 1e-3
LINKS = [("y", "u"), ("count", "n"), ("odd", "b"), ("label", "s"), ("phase", "e"), ("phase", "m")]
RECORD = [("src", "y"), ("src", "count"), ("src", "odd"), ("src", "label"), ("src", "phase"),
          ("snk", "u_sum"), ("snk", "n_sum"), ("snk", "b_count"), ("snk", "s_echo"), ("snk", "e_echo"),
          ("snk", "b_not"), ("snk", "m_echo"), ("snk", "s"), ("src", "terminate_at")]


@pytest.fixture(scope="module")
def fmus(typed_fmus):
    return typed_fmus


def typed_system(fmus, links=LINKS, sink="TypedSink", **source_start):
    return SystemSpec("typed", (ComponentSpec("src", fmus["TypedSource"], source_start),
                                ComponentSpec("snk", fmus[sink])),
                      tuple(Connection(("src", a), ("snk", b)) for a, b in links))


def source_outputs(k):
    """TypedSource after k steps: y = t_{k-1} + h as the slave adds it, count k, odd, label, phase."""
    y = np.where(k > 0, (k - 1) * H + H, 0.0)
    return y, k, k % 2 == 1, [f"step {j}" for j in k], 1 + k % 3


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_every_type_is_connected_and_recorded(fmus, scheme):
    steps = 40
    res = CoSimulation(typed_system(fmus)).run(steps * H, H, record=RECORD, scheme=scheme)
    assert [res.dtype[n] for n in ("time", "src.y", "src.count", "src.odd", "src.label", "src.phase")] == \
        [np.dtype(t) for t in (np.float64, np.float64, np.int32, np.bool_, object, np.int32)]
    k = np.arange(steps + 1)
    np.testing.assert_array_equal(res["time"], k * H)
    y, count, odd, label, phase = source_outputs(k)
    np.testing.assert_array_equal(res["src.y"], y)
    np.testing.assert_array_equal(res["src.count"], count)
    np.testing.assert_array_equal(res["src.odd"], odd)
    assert list(res["src.label"]) == label
    np.testing.assert_array_equal(res["src.phase"], phase)
    # the sink's inputs over the step to t_k: the source's outputs at t_k (Gauss-Seidel, the source
    # has stepped) or at t_{k-1} (Jacobi); at t0 those of initialisation (k = 0)
    seen = k if scheme == "gauss-seidel" else np.maximum(k - 1, 0)
    y_in, n_in, b_in, s_in, e_in = source_outputs(seen)
    held = np.where(k > 0, seen, -1)  # the input held over the step ending at row k (none at row 0)
    n_sum = np.cumsum(np.where(held >= 0, n_in, 0))
    np.testing.assert_array_equal(res["snk.n_sum"], n_sum)
    np.testing.assert_array_equal(res["snk.b_count"], np.cumsum(np.where(held >= 0, b_in, False)))
    u_sum = np.zeros(steps + 1)
    for j in range(1, steps + 1):  # the slave's own order of additions
        u_sum[j] = u_sum[j - 1] + y_in[j]
    np.testing.assert_array_equal(res["snk.u_sum"], u_sum)
    assert list(res["snk.s_echo"]) == [f"<{s}>" for s in s_in]
    assert list(res["snk.s"]) == s_in  # a recorded input: what the master set
    np.testing.assert_array_equal(res["snk.e_echo"], e_in)
    np.testing.assert_array_equal(res["snk.m_echo"], e_in)  # Enumeration -> Integer: the item's value
    np.testing.assert_array_equal(res["snk.b_not"], ~b_in)
    np.testing.assert_array_equal(res["src.terminate_at"], 0)  # a recorded parameter


def test_the_csv_carries_every_type(fmus, tmp_path):
    out = tmp_path / "typed.csv"
    res = CoSimulation(typed_system(fmus)).run(0.02, H, record=RECORD, output=out, chunk=7)
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == [n for n in res.dtype.names]
    assert len(rows) == res.size + 1
    for name in res.dtype.names:
        column = [r[rows[0].index(name)] for r in rows[1:]]
        kind = res.dtype[name]
        if kind == np.float64:
            np.testing.assert_array_equal(np.array(column, float), res[name])  # 17 digits: bit for bit
        elif kind == np.bool_:
            assert column == ["1" if v else "0" for v in res[name]]
        elif kind == object:
            assert column == list(res[name])
        else:
            assert column == [str(v) for v in res[name]]
    numeric = tmp_path / "numeric.csv"  # without Strings, fmpy's reader reads the file
    plain = CoSimulation(typed_system(fmus)).run(0.02, H, record=RECORD[:3] + [("snk", "n_sum")], output=numeric)
    back = read_csv(str(numeric))
    for name in plain.dtype.names:
        np.testing.assert_array_equal(back[name], plain[name].astype(float))


def test_sinks_get_numbers_with_strings_as_nan(fmus):
    blocks = []
    CoSimulation(typed_system(fmus)).run(0.005, H, record=[("src", "count"), ("src", "label")], keep=False,
                                         sinks=[blocks.append])
    rows = np.concatenate(blocks)
    np.testing.assert_array_equal(rows[:, 1], np.arange(6))
    assert np.isnan(rows[:, 2]).all()


def test_type_mismatches_are_refused_one_line_each(fmus):
    wrong = [("y", "n"), ("count", "u"), ("odd", "n"), ("label", "u"), ("count", "e"), ("y", "b")]
    with pytest.raises(SystemDescriptionError) as err:
        check_system(typed_system(fmus, wrong))
    problems = [p for p in err.value.problems if p.startswith("connection")]  # (some inputs are fed twice)
    assert problems == [
        "connection src.y (Real) -> snk.n (Integer): types differ; this master connects like types only "
        "(and Enumeration -> Integer)",
        "connection src.count (Integer) -> snk.u (Real): types differ; this master connects like types only "
        "(and Enumeration -> Integer)",
        "connection src.odd (Boolean) -> snk.n (Integer): types differ; this master connects like types only "
        "(and Enumeration -> Integer)",
        "connection src.label (String) -> snk.u (Real): types differ; this master connects like types only "
        "(and Enumeration -> Integer)",
        "connection src.count (Integer) -> snk.e (Enumeration): types differ; an Integer need not be an item "
        "of the enumeration",
        "connection src.y (Real) -> snk.b (Boolean): types differ; this master connects like types only "
        "(and Enumeration -> Integer)",
    ]
    with pytest.raises(SystemDescriptionError) as err:
        check_system(typed_system(fmus, [("phase", "e")], sink="TypedSinkTwoPhases"))
    assert err.value.problems == ["connection src.phase (Enumeration) -> snk.e (Enumeration): the source's items "
                                  "3 'blue' are not items of the target's enumeration Phase"]


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_a_slave_that_asks_to_terminate_ends_the_run_cleanly(fmus, tmp_path, scheme):
    out = tmp_path / "ended.csv"
    sim = CoSimulation(typed_system(fmus, terminate_at=25))
    res = sim.run(0.1, H, record=RECORD, output=out, scheme=scheme, chunk=8)
    # step 25 (from t = 24 h) is refused with fmi2Discard + fmi2Terminated: rows t0 .. t_24 are kept
    assert res.size == 25
    np.testing.assert_array_equal(res["time"], np.arange(25) * H)
    np.testing.assert_array_equal(res["src.count"], np.arange(25))
    assert sim.terminated_by == "src"
    assert "component 'src' asked to terminate" in sim.end_reason and "t = 0.024 s" in sim.end_reason
    with open(out, newline="") as f:
        rows = list(csv.reader(f))[1:]
    assert len(rows) == 25 and rows[-1][2] == "24"  # src.count
    np.testing.assert_array_equal(np.array([r[0] for r in rows], float), res["time"])
    # the same with a session: fewer rows than asked, then no more steps
    with sim.session(H, record=[("src", "count")]) as run:
        got = run.advance(100)
        assert got.size == 24 and run.terminated_by == "src" and run.time == 24 * H
        with pytest.raises(CoSimulationError, match="the run has ended"):
            run.advance(1)
    assert CoSimulation(typed_system(fmus)).run(0.003, H).size == 4  # no request: to the stop time
    plain = CoSimulation(typed_system(fmus))
    plain.run(0.003, H)
    assert plain.terminated_by is None and plain.end_reason == "reached the stop time 0.003 s"


def test_a_discard_without_terminated_is_a_failure(fmus, tmp_path):
    out = tmp_path / "failed.csv"
    with pytest.raises(CoSimulationError) as err:
        CoSimulation(typed_system(fmus, discard_at=12)).run(0.1, H, record=RECORD, output=out, chunk=5)
    exc = err.value
    assert exc.component == "src" and exc.status == 2 and "fmi2DoStep" in str(exc)
    assert exc.time == pytest.approx(11 * H, abs=1e-15)
    assert any("step 12 refused" in line for line in exc.log)
    assert exc.result.size == 12 and list(exc.result["src.label"]) == [f"step {k}" for k in range(12)]
    with open(out, newline="") as f:
        assert len(list(csv.reader(f))) == 13


@pytest.mark.parametrize("terminate_at", [0, 9])
def test_fmpy_simulate_fmu_records_the_same_values(fmus, terminate_at):
    names = ["y", "count", "odd", "phase"]
    start = {"terminate_at": terminate_at}
    ref = simulate_fmu(str(fmus["TypedSource"]), stop_time=0.02, output_interval=H, output=names,
                       start_values=start)
    system = SystemSpec("one", (ComponentSpec("src", fmus["TypedSource"], start),))
    res = CoSimulation(system).run(0.02, H, record=[("src", n) for n in names])
    if terminate_at:  # fmpy adds a row at the slave's last successful time, the last grid point again
        assert ref["time"][-1] == ref["time"][-2]
        ref = ref[:-1]
    assert res.size == ref.size == (terminate_at or 21)
    np.testing.assert_array_equal(res["time"], ref["time"])
    for n in names:
        assert res[f"src.{n}"].dtype == ref[n].dtype
        if n == "y":  # y = t_k + h_k: fmpy steps with h_k = t_{k+1} - t_k, this master with h (1 ulp apart)
            np.testing.assert_allclose(res[f"src.{n}"], ref[n], rtol=4.5e-16, atol=0)
        else:
            np.testing.assert_array_equal(res[f"src.{n}"], ref[n])


def test_one_batched_get_and_set_per_component_and_type(fmus):
    with CoSimulation(typed_system(fmus)).session(H, record=RECORD) as run:
        plans = {comp.name: (sets, gets) for comp, _, _, sets, _, gets in run._plan}
        assert [name for _, name in plans["src"][0]] == []
        assert [name for _, name in plans["src"][1]] == ["fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean",
                                                          "fmi2GetString"]
        assert [name for _, name in plans["snk"][0]] == ["fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
                                                          "fmi2SetString"]
        ints = run._by_name["snk"].channels["Integer"]
        assert (ints.n_in, ints.n_out) == (3, 4)  # n, e, m set; n_sum, b_count, e_echo, m_echo got


def test_a_typed_system_packs_into_an_ssp_and_runs_the_same(fmus, tmp_path):
    from conedea.cosim.ssp import pack_ssp, read_ssp

    system = typed_system(fmus, terminate_at=30)
    again = read_ssp(pack_ssp(system, tmp_path / "typed.ssp"), tmp_path / "unpacked")  # schema-validated
    assert again.connections == system.connections
    assert again.components[0].start_values == {"terminate_at": 30}
    a = CoSimulation(system).run(0.05, H, record=RECORD)
    b = CoSimulation(again).run(0.05, H, record=RECORD)
    assert a.size == b.size == 30
    for name in a.dtype.names:
        assert list(a[name]) == list(b[name])
