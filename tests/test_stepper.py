"""The master's C loop (conedea.cosim.stepper) against its Python loop: the same results bit for bit on
the speaker chains, the C FMUs of every numeric type and pythonfmu blocks, with Gauss-Seidel and
Jacobi; the same failure (text, log, rows kept, CSV) and the same clean end when a slave terminates;
the Python loop where the C loop cannot run (Strings, no compiler, CONEDEA_C_STEPPER=0)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import conedea.cosim.master as master
from conedea.cosim import stepper
from conedea.cosim.master import ComponentSpec, Connection, CoSimulation, CoSimulationError, SystemSpec
from conedea.cosim.speaker import speaker_system
from conedea_plant.options import Options


H = 1e-3
NUMERIC_LINKS = [("y", "u"), ("count", "n"), ("odd", "b"), ("phase", "e"), ("phase", "m")]
NUMERIC_RECORD = [("src", "y"), ("src", "count"), ("src", "odd"), ("src", "phase"), ("snk", "u_sum"),
                  ("snk", "n_sum"), ("snk", "b_count"), ("snk", "e_echo"), ("snk", "b_not"), ("snk", "m_echo"),
                  ("snk", "u"), ("snk", "b"), ("src", "terminate_at")]


@pytest.fixture
def both(monkeypatch):
    """``both(fn)``: ``fn()`` with the Python loop, then with the C loop (``CONEDEA_C_STEPPER`` 0, 1),
    each returning ``("ok", value)`` or ``("error", exception)``; checks that the loop asked for ran
    (``c=False``: the Python loop in both)."""
    used = []
    real_c, real_python = master.c_loop, master.Session._python_loop

    def c_loop(*args):
        used.append("c")
        return real_c(*args)

    def python_loop(self, *args):
        used.append("python")
        return real_python(self, *args)

    monkeypatch.setattr(master, "c_loop", c_loop)
    monkeypatch.setattr(master.Session, "_python_loop", python_loop)

    def run(fn, c=True):
        out = []
        for flag in ("0", "1"):
            monkeypatch.setenv("CONEDEA_C_STEPPER", flag)
            used.clear()
            try:
                out.append(("ok", fn()))
            except CoSimulationError as exc:
                out.append(("error", exc))
            assert used and set(used) == {"c" if flag == "1" and c else "python"}, used
        return out

    return run


def assert_same(a: np.ndarray, b: np.ndarray) -> None:
    assert a.dtype == b.dtype and a.shape == b.shape
    for name in a.dtype.names:
        x, y = a[name], b[name]
        if x.dtype == np.float64:
            np.testing.assert_array_equal(x.view(np.uint64), y.view(np.uint64), err_msg=name)  # bits, NaN too
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)


def assert_same_failure(python, c) -> None:
    (kind_p, exc_p), (kind_c, exc_c) = python, c
    assert kind_p == kind_c == "error"
    assert str(exc_c) == str(exc_p)
    assert (exc_c.component, exc_c.time, exc_c.status, exc_c.log) == (exc_p.component, exc_p.time, exc_p.status,
                                                                       exc_p.log)
    assert_same(exc_p.result, exc_c.result)


def typed_system(fmus, links=NUMERIC_LINKS, **source_start):
    return SystemSpec("typed", (ComponentSpec("src", fmus["TypedSource"], source_start),
                                ComponentSpec("snk", fmus["TypedSink"])),
                      tuple(Connection(("src", a), ("snk", b)) for a, b in links))


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_every_numeric_type_is_the_same_in_both_loops(typed_fmus, both, tmp_path, scheme):
    blocks = {}

    def run():
        sink, out = [], tmp_path / f"run{len(blocks)}.csv"
        res = CoSimulation(typed_system(typed_fmus)).run(0.25 + 300 * H, H, start_time=0.25, record=NUMERIC_RECORD,
                                                    scheme=scheme, output=out, chunk=7, sinks=[sink.append])
        blocks[len(blocks)] = ([b.copy() for b in sink], out.read_bytes())
        return res

    (_, python), (_, c) = both(run)
    assert_same(python, c)
    assert python.size == 301 and python["src.count"][-1] == 300
    np.testing.assert_array_equal(c["time"].view(np.uint64), (0.25 + np.arange(301) * H).view(np.uint64))
    (sinks_p, csv_p), (sinks_c, csv_c) = blocks[0], blocks[1]
    # the same blocks: the initial row, then 300 steps in blocks of 7
    assert [b.shape for b in sinks_p] == [b.shape for b in sinks_c] == [(1, 14)] + [(7, 14)] * 42 + [(6, 14)]
    assert all(np.array_equal(x, y) for x, y in zip(sinks_p, sinks_c))
    assert csv_p == csv_c


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_a_slave_that_terminates_ends_both_loops_alike(typed_fmus, both, tmp_path, scheme):
    def run():
        sim = CoSimulation(typed_system(typed_fmus, terminate_at=25))
        out = tmp_path / "ended.csv"
        res = sim.run(0.1, H, record=NUMERIC_RECORD, output=out, scheme=scheme, chunk=8)
        with sim.session(H, record=[("src", "count")], scheme=scheme, chunk=5) as run:
            rows = run.advance(100)
            after = (rows.size, run.terminated_by, run.time, run.end_reason)
            with pytest.raises(CoSimulationError, match="the run has ended"):
                run.advance(1)
        return res, sim.end_reason, sim.terminated_by, out.read_bytes(), after

    (_, python), (_, c) = both(run)
    assert_same(python[0], c[0])
    assert python[0].size == 25 and python[1:] == c[1:]
    assert c[2] == "src" and c[4][:3] == (24, "src", 24 * H)


def test_a_failed_step_is_the_same_failure_in_both_loops(typed_fmus, both, tmp_path):
    """The TypedSource's refusal is logged from inside fmi2DoStep: the master's logger callback (a
    ctypes callback, which takes the GIL) runs from inside the C loop too."""
    def run():
        CoSimulation(typed_system(typed_fmus, discard_at=12)).run(0.1, H, record=NUMERIC_RECORD,
                                                             output=tmp_path / "failed.csv", chunk=5)

    python, c = both(run)
    assert_same_failure(python, c)
    exc = c[1]
    assert exc.component == "src" and exc.status == 2 and "fmi2DoStep" in str(exc)
    assert any("step 12 refused" in line for line in exc.log)
    assert exc.result.size == 12 and (tmp_path / "failed.csv").read_text().count("\n") == 13


def test_strings_run_in_the_python_loop(typed_fmus, both):
    """A String linked (and recorded): the C loop does not cover it; the session falls back."""
    links = NUMERIC_LINKS + [("label", "s")]
    (_, python), (_, again) = both(lambda: CoSimulation(typed_system(typed_fmus, links)).run(
        0.02, H, record=NUMERIC_RECORD + [("snk", "s_echo")]), c=False)
    assert_same(python, again)
    assert list(again["snk.s_echo"][1:3]) == ["<step 1>", "<step 2>"]


@pytest.mark.parametrize("termination", [True, False])
def test_pythonfmu_blocks_end_and_fail_alike(blocks, both, termination):
    """pythonfmu slaves (Python inside fmi2DoStep, its log sent through the logger callback) stepped
    from the C loop: the refused step ends the run (termination on) or fails it the same way."""
    system = SystemSpec("chain", (
        ComponentSpec("src", blocks["test_sine_source"], {"a": 2.0, "f": 5.0}),
        ComponentSpec("int", blocks["test_integrator"], {"k": 3.0, "x_max": 0.1}),
    ), (Connection(("src", "y"), ("int", "u")),), termination=termination)

    def run():
        sim = CoSimulation(system)
        return sim.run(1.0, H, record=[("int", "x"), ("src", "y"), ("int", "u")], chunk=16), sim.end_reason

    python, c = both(run)
    if termination:
        assert_same(python[1][0], c[1][0])
        assert python[1][1] == c[1][1] and "asked to terminate" in c[1][1]
    else:
        assert_same_failure(python, c)
        assert any("exceeds x_max" in line for line in c[1].log)


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return next(iter(fmus.values())).parent


@pytest.mark.parametrize("fused, scheme", [(False, "gauss-seidel"), (False, "jacobi"), (True, "gauss-seidel")])
def test_the_speaker_chains_are_bit_identical_in_both_loops(table1, fmu_dir, both, tmp_path, fused, scheme):
    system = speaker_system(table1, "sine", {"V0": 1500.0, "Va": 600.0, "f": 1000.0},
                            Options(fmus="fused" if fused else "separate"), fmu_dir=fmu_dir)
    block = "speaker" if fused else "radiator"
    record = [(block, "p"), ("speaker" if fused else "dea", "z_disc"), ("driver", "V")]
    files = []

    def run():
        out = tmp_path / f"p{len(files)}.csv"
        files.append(out)
        return CoSimulation(system).run(0.005, 1 / 48000, record=record, scheme=scheme, output=out, chunk=64)

    (_, python), (_, c) = both(run)
    assert_same(python, c)
    assert python.size == 241 and np.max(np.abs(c[f"{block}.p"])) > 0.01
    assert files[0].read_bytes() == files[1].read_bytes()


def test_a_failing_speaker_step_is_the_same_failure_in_both_loops(table1, fmu_dir, both, tmp_path):
    """The radiator refuses a step longer than the shortest sound delay (fmi2Discard, with its log)."""
    system = speaker_system(table1.replace(h_r=0.01), "sine", {"V0": 1500.0, "Va": 200.0, "f": 400.0},
                            fmu_dir=fmu_dir)
    python, c = both(lambda: CoSimulation(system).run(1e-3, 1e-4, record=[("radiator", "p")],
                                                      output=tmp_path / "r.csv"))
    assert_same_failure(python, c)
    assert c[1].component == "radiator" and any("shortest sound delay" in line for line in c[1].log)


def test_blocks_cut_short_for_progress_give_the_same_rows(typed_fmus, both, monkeypatch):
    """A C call returns after BUDGET seconds of work (here at once: every 16 steps) so that progress
    is reported; the rows, the blocks kept and the component times are unchanged by it."""
    monkeypatch.setattr(stepper, "BUDGET", 1e-12)
    fractions = []

    def run():
        fractions.clear()
        with CoSimulation(typed_system(typed_fmus)).session(H, record=NUMERIC_RECORD, chunk=100) as run:
            rows = run.advance(1000, lambda f: fractions.append(f))
            seconds = run.component_seconds()
        return rows, list(fractions), seconds

    (_, python), (_, c) = both(run)
    assert_same(python[0], c[0])
    assert c[1][-1] == 1.0
    assert set(c[2]) == {"src", "snk"} and all(s > 0 for s in c[2].values())


def test_without_a_compiler_the_python_loop_runs(typed_fmus, monkeypatch, tmp_path):
    monkeypatch.delenv("CONEDEA_C_STEPPER", raising=False)
    try:
        with monkeypatch.context() as m:
            m.setenv("XDG_CACHE_HOME", str(tmp_path))  # an empty cache
            m.setattr(stepper, "_compiler", lambda: None)
            stepper._load.cache_clear()
            assert stepper.library() == (None, "no C compiler (cc or gcc)")
            with CoSimulation(typed_system(typed_fmus)).session(H, record=NUMERIC_RECORD) as run:
                assert run._stepper is None
                assert run.advance(10)["src.count"][-1] == 10
    finally:
        stepper._load.cache_clear()
    with CoSimulation(typed_system(typed_fmus)).session(H, record=NUMERIC_RECORD) as run:
        assert run._stepper is not None  # with the compiler back


def test_two_processes_compile_into_an_empty_cache_at_once(tmp_path):
    code = ("import sys; from conedea.cosim import stepper; p, why = stepper.build(sys.argv[1]); "
            "import ctypes; ctypes.CDLL(str(p)).conedea_steps; print(p)")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    paths = {p.communicate()[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    assert len(paths) == 1 and [f.name for f in tmp_path.iterdir()] == [paths.pop().rsplit("/", 1)[1]]


def test_the_cache_key_follows_the_source(tmp_path, monkeypatch):
    cc = stepper._compiler()
    if cc is None:
        pytest.skip("no C compiler")
    changed = tmp_path / "stepper.c"
    changed.write_text(stepper.SOURCE.read_text() + "\n/* changed */\n")
    key = stepper._key(cc)
    monkeypatch.setattr(stepper, "SOURCE", changed)
    assert stepper._key(cc) != key


def test_the_plan_is_dropped_before_the_components_are_freed(typed_fmus):
    session = CoSimulation(typed_system(typed_fmus)).session(H, record=NUMERIC_RECORD)
    with session as run:
        assert isinstance(run._stepper, stepper.CStepper)
    assert session._stepper is None and session._comps == []


def test_the_c_source_compiles_without_warnings(tmp_path):
    cc = stepper._compiler()
    if cc is None:
        pytest.skip("no C compiler")
    run = subprocess.run([cc, *stepper.FLAGS, "-std=c11", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
                          "-o", str(tmp_path / "s.so"), str(stepper.SOURCE)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_an_interrupt_between_blocks_keeps_the_rows_so_far(typed_fmus, both, tmp_path):
    """SIGINT (its flag set, as the deferred handler does) as the third block ends: the run stops there
    with Interrupted holding every row so far (built when it is raised, no longer at every block)."""
    from conedea import interrupt

    def run():
        seen = []

        def progress(frac):
            seen.append(frac)
            if frac >= 2.5 / 4 and interrupt._active is not None:
                interrupt._active.requested = True

        with pytest.raises(interrupt.Interrupted) as err:
            CoSimulation(typed_system(typed_fmus)).run(0.4, H, record=NUMERIC_RECORD, chunk=100, progress=progress,
                                                  output=tmp_path / "cut.csv")
        return err.value.result, err.value.time, (tmp_path / "cut.csv").read_text().count("\n")

    (_, python), (_, c) = both(run)
    assert_same(python[0], c[0])
    assert python[1:] == c[1:] == (0.3, 302)  # the initial row and three blocks of 100, and the header
    np.testing.assert_array_equal(c[0]["src.count"], np.arange(301))


@pytest.mark.parametrize("timed", [1, 2])
def test_the_component_times_are_most_of_the_speaker_chains_wall_time(table1, fmu_dir, timed):
    """Each clock of the C loop (1 CLOCK_MONOTONIC, 2 the time-stamp counter scaled to it over each
    call): the components' calls take most of a step of the speaker chain, never more than the wall
    time, and the DEA (the physics) takes more than the driver."""
    system = speaker_system(table1, "sine", {"V0": 1500.0, "Va": 600.0, "f": 1000.0}, fmu_dir=fmu_dir)
    with CoSimulation(system).session(1 / 48000, record=[("radiator", "p")]) as run:
        if timed == 2 and stepper.timing_mode(stepper.library()[0]) != 2:
            pytest.skip("no time-stamp counter as the kernel's clock source")
        run._stepper._plan.timed = timed
        run.advance(200)
        for comp in run._comps:
            comp.seconds = 0.0
        import time

        began = time.perf_counter()
        run.advance(960)
        wall = time.perf_counter() - began
        seconds = run.component_seconds()
    assert 0.5 * wall < sum(seconds.values()) <= wall
    assert seconds["dea"] > seconds["driver"] > 0 and seconds["radiator"] > 0


@pytest.mark.parametrize("problem", ["unwritable", "damaged"])
def test_a_cache_that_cannot_be_used_gives_a_library_for_the_process(tmp_path, monkeypatch, problem):
    """The cache folder cannot be made (its parent is a file): the C loop is cached in the user's
    private temporary folder instead (conedea.io.user_cache_folder). The cached library does not
    load: it is compiled into a temporary folder, which is gone once it is loaded."""
    if stepper._compiler() is None:
        pytest.skip("no C compiler")
    if problem == "unwritable":
        (tmp_path / "cache").write_text("a file, not a folder")
    else:
        folder = tmp_path / "cache" / "conedea" / "stepper"
        folder.mkdir(parents=True)
        (folder / f"conedea_stepper-{stepper._key(stepper._compiler())}.so").write_bytes(b"not a library")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("CONEDEA_C_STEPPER", raising=False)
    stepper._load.cache_clear()
    made = []
    real = stepper.build
    monkeypatch.setattr(stepper, "build", lambda folder=None: made.append(folder) or real(folder))
    try:
        lib, why = stepper.library()
        assert lib is not None and why is None
        if problem == "unwritable":
            assert made == [None] and stepper.cache_folder().parent.name.startswith("conedea-cache-")
        else:
            assert made[0] is None and made[1].name.startswith("conedea-stepper-") and not made[1].exists()
    finally:
        stepper._load.cache_clear()


def test_two_runs_in_two_threads_at_once_give_what_each_gives_alone(table1, fmu_dir, monkeypatch):
    """The C loop releases the GIL for a block of steps, and the FMUs answer in C: two runs in two
    threads step at the same time. Each gives the same bits as alone (separate chain and fused)."""
    import threading

    monkeypatch.delenv("CONEDEA_C_STEPPER", raising=False)
    systems = [speaker_system(table1, "sine", {"V0": 1500.0, "Va": 600.0, "f": f}, Options(fmus=kind),
                              fmu_dir=fmu_dir) for kind, f in (("separate", 1000.0), ("fused", 700.0))]
    records = [[("radiator", "p"), ("dea", "z_disc")], [("speaker", "p"), ("speaker", "z_disc")]]

    def run(i, out):
        out[i] = CoSimulation(systems[i]).run(0.1, 1 / 48000, record=records[i], chunk=128)

    alone = {}
    for i in range(2):
        run(i, alone)
    together = {}
    threads = [threading.Thread(target=run, args=(i, together)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(2):
        assert_same(alone[i], together[i])


def test_rows_that_do_not_fit_the_block_are_refused_before_the_c_loop_writes(typed_fmus):
    with CoSimulation(typed_system(typed_fmus)).session(H, record=NUMERIC_RECORD) as run:
        block = np.zeros((10, len(run.names)))
        for bad in (dict(block=block, row=5, steps=6), dict(block=block[:, :-1].copy(), row=0, steps=1),
                    dict(block=np.zeros((10, len(run.names)), np.float32), row=0, steps=1),
                    dict(block=np.asfortranarray(block), row=0, steps=1), dict(block=block, row=-1, steps=1)):
            with pytest.raises(ValueError, match="do not fit the block"):
                run._stepper.run(run.k, bad["steps"], bad["block"], bad["row"])
        assert run.k == 0 and not block.any()
        assert run._stepper.run(0, 4, block, 6)[0] == 4 and block[9, 0] == 4 * H
