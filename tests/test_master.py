"""The co-simulation master on small FMUs it did not build: stepping schemes, checks, failures."""

import numpy as np
import pytest
from fmpy.util import read_csv

import dataclasses

from conedea.cosim.master import (ComponentSpec, Connection, CoSimulation, CoSimulationError, SystemDescriptionError,
                                  SystemSpec, check_system)


def chain(blocks, **integrator_start):
    return SystemSpec("chain", (
        ComponentSpec("src", blocks["test_sine_source"], {"a": 2.0, "f": 5.0}),
        ComponentSpec("int", blocks["test_integrator"], {"k": 3.0, **integrator_start}),
    ), (Connection(("src", "y"), ("int", "u")),))


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_chain_follows_the_scheme_exactly(blocks, scheme):
    """x_{k+1} = x_k + k h y_j with j = k+1 (Gauss-Seidel: the source has stepped) or j = k (Jacobi)."""
    h, T = 1e-3, 0.2
    res = CoSimulation(chain(blocks)).run(T, h, record=[("src", "y"), ("int", "x"), ("int", "u")], scheme=scheme)
    assert res.dtype.names == ("time", "src.y", "int.x", "int.u")
    k = np.arange(res.size)
    np.testing.assert_array_equal(res["time"], k * h)  # the integer time grid
    y = 2.0 * np.sin(2 * np.pi * 5.0 * k * h)
    shift = 1 if scheme == "gauss-seidel" else 0
    x = np.concatenate([[0.0], np.cumsum(3.0 * h * y[shift: shift + res.size - 1])])
    np.testing.assert_allclose(res["int.x"], x, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(res["src.y"], y, atol=1e-12)


def test_jacobi_and_gauss_seidel_converge_to_each_other_at_first_order(blocks):
    gaps = []
    for h in (4e-3, 2e-3, 1e-3):
        runs = [CoSimulation(chain(blocks)).run(0.2, h, record=[("int", "x")], scheme=s)["int.x"][-1]
                for s in ("gauss-seidel", "jacobi")]
        gaps.append(abs(runs[0] - runs[1]))
    ratios = np.array(gaps[:-1]) / np.array(gaps[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)  # the difference is O(h)


def test_a_broken_system_description_lists_every_problem(blocks, tmp_path):
    broken = SystemSpec("broken", (
        ComponentSpec("src", blocks["test_sine_source"], {"a": "loud", "nope": 1.0, "y": 2.0}),
        ComponentSpec("int", blocks["test_integrator"]),
        ComponentSpec("ghost", tmp_path / "missing.fmu"),
        ComponentSpec("int", blocks["test_integrator"]),
    ), (
        Connection(("src", "y"), ("int", "u")),
        Connection(("int", "x"), ("int", "u")),
        Connection(("int", "u"), ("src", "a")),
        Connection(("nobody", "y"), ("int", "k")),
        Connection(("src", "z"), ("int", "u")),
    ))
    with pytest.raises(SystemDescriptionError) as err:
        check_system(broken, record=[("src", "missing_var")])
    text = "\n".join(err.value.problems)
    for fragment in ("component name 'int' is used more than once",
                     "missing.fmu does not exist",
                     "'src.a' is Real; the start value 'loud' is not",
                     "component 'src' has no variable 'nope'",
                     "'src.y' is an output",
                     "input int.u is fed twice",
                     "the source is an input, not an output",
                     "the target is an parameter, not an input",
                     "no component 'nobody'",
                     "component 'src' has no variable 'z'",
                     "component 'src' has no variable 'missing_var'"):
        assert fragment in text, fragment
    assert len(err.value.problems) >= 11


def test_a_pythonfmu_slave_that_returns_false_ends_the_run_and_keeps_the_results(blocks, tmp_path):
    """pythonfmu 0.7 answers fmi2Terminated = true after every discarded step (``do_step`` returning
    False): by FMI 2.0 the slave asks to end the run, so it ends cleanly at the last completed step
    with every row kept (a discard without that request fails: tests/test_master_types.py)."""
    out = tmp_path / "run.csv"
    # x grows like the integral of 6 sin(10 pi t) >= 0 over the first half period: x_max is crossed
    system = chain(blocks, x_max=0.1)
    sim = CoSimulation(system)
    res = sim.run(1.0, 1e-3, record=[("int", "x")], output=out, chunk=16)
    assert sim.terminated_by == "int" and "asked to terminate" in sim.end_reason
    assert 0.0 < res["time"][-1] < 0.1
    on_disk = read_csv(str(out))
    assert on_disk.dtype.names[0] == "time"
    assert on_disk.size == res.size and on_disk.size > 10
    np.testing.assert_array_equal(on_disk["int.x"], res["int.x"])
    assert np.all(on_disk["int.x"] <= 0.1)
    # the step refused is the one that crosses x_max: x_{k+1} = x_k + k h y_{k+1} > 0.1
    h, k = 1e-3, res.size
    assert res["int.x"][-1] + 3.0 * h * 2.0 * np.sin(2 * np.pi * 5.0 * k * h) > 0.1


def test_a_system_that_never_ends_on_purpose_fails_on_a_request_to_terminate(blocks, tmp_path):
    """``SystemSpec.termination = False`` (conedea's speaker): the same refused step is a failure that
    names the component and keeps the rows so far, not a clean end."""
    out = tmp_path / "run.csv"
    system = dataclasses.replace(chain(blocks, x_max=0.1), termination=False)
    with pytest.raises(CoSimulationError) as err:
        CoSimulation(system).run(1.0, 1e-3, record=[("int", "x")], output=out, chunk=16)
    exc = err.value
    assert exc.component == "int" and exc.status == 2 and "fmi2DoStep" in str(exc)
    assert 0.0 < exc.time < 0.1
    on_disk = read_csv(str(out))
    assert on_disk.size == exc.result.size and on_disk.size > 10
    assert np.all(on_disk["int.x"] <= 0.1)


def test_bad_run_settings(blocks):
    sim = CoSimulation(chain(blocks))
    with pytest.raises(SystemDescriptionError, match="step size"):
        sim.run(1.0, 0.0)
    with pytest.raises(SystemDescriptionError, match="unknown scheme"):
        sim.run(1.0, 1e-3, scheme="newton")


def test_ssp_round_trip_keeps_components_bindings_and_connections(blocks, tmp_path):
    from conedea.cosim.ssp import pack_ssp, read_ssp

    system = chain(blocks)
    archive = pack_ssp(system, tmp_path / "chain.ssp", stop_time=0.2)
    again = read_ssp(archive, tmp_path / "unpacked")  # validated against the SSP 1.0 schema by fmpy
    assert [c.name for c in again.components] == ["src", "int"]
    assert again.components[0].start_values == {"a": 2.0, "f": 5.0}
    assert again.connections == system.connections
    a = CoSimulation(system).run(0.2, 1e-3, record=[("int", "x")])
    b = CoSimulation(again).run(0.2, 1e-3, record=[("int", "x")])
    np.testing.assert_array_equal(a["int.x"], b["int.x"])
    # deterministic: packing twice gives the same bytes
    assert archive.read_bytes() == pack_ssp(system, tmp_path / "again.ssp", stop_time=0.2).read_bytes()
