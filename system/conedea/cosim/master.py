"""A fixed-step FMI 2.0 co-simulation master built on fmpy.

It knows FMI, not loudspeakers. A :class:`SystemSpec` lists components (an FMU each, with start
values), and connections from outputs to inputs; :func:`check_system` reads every model description
and reports every problem at once (unknown components or variables, an output set as a start value,
a connection that does not go from an output to an input, an input fed twice, mismatched types:
:mod:`conedea.cosim.signals` says which types connect). Every FMI 2.0 type is connected and recorded:
Real, Integer, Boolean, String and enumerations.

Stepping (:meth:`CoSimulation.run`):
- the time grid is integer-indexed, ``t_k = t0 + k h`` (no accumulated round-off);
- Gauss-Seidel (default): components step in the listed order, each reading its inputs from the
  outputs already updated in this step (so a driver's ``V(t_{k+1})`` drives the plant over
  ``[t_k, t_{k+1}]`` when the driver comes first); Jacobi: every input is read from the outputs at
  ``t_k`` before any component steps;
- the FMI life cycle (instantiate, setup, initialisation: every component in initialisation mode,
  inputs set from the initial outputs in the stepping order, then all leave it; steps, terminate,
  free) runs inside ``try/finally``;
- recorded variables go into a NumPy structured array with ``time`` first (the layout of fmpy's own
  results, readable by ``fmpy.util.write_csv`` and ``plot_result``) and are streamed to a CSV file
  while the run goes on, so that a failure half-way keeps every row computed until then;
- a slave that asks to end the run (``fmi2DoStep`` returns ``fmi2Discard`` and
  ``fmi2GetBooleanStatus(fmi2Terminated)`` is true) ends it cleanly at the last step every component
  completed: the rows so far are kept (in memory and in the CSV file), the session's ``end_reason``
  and ``terminated_by`` say why (also logged on the ``conedea.cosim`` logger), and
  :meth:`CoSimulation.run` returns normally;
- an FMU that returns error, fatal, or discard without asking to terminate stops the run with
  :class:`CoSimulationError` naming the component, the time, the FMI function and status, and the
  component's log.

The hot loop calls the FMUs' C functions with preallocated ctypes buffers (per component and step one
``fmi2SetXxx`` for each type it has connected inputs of, one ``fmi2DoStep``, one ``fmi2GetXxx`` for
each type it has outputs read or recorded of) and copies the links between those buffers: in C
(:mod:`conedea.cosim.stepper`, a block of steps per call) unless a String is linked or recorded, there
is no C compiler or ``CONEDEA_C_STEPPER=0``; then in Python, each call bound once to its arguments.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import shutil
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from conedea_plant import ConedeaError

from conedea import interrupt
from conedea.io import OutputError
from conedea.cosim.signals import (STATUS, Component, CsvStream, connection_problem, copy_plan, start_value_problem,
                                   structured)
from conedea.cosim.stepper import c_loop, stepper_for

#: links from one source to one target up to this many are copied one by one (see signals.copy_plan)
SCALAR_COPY_LIMIT = 8
log = logging.getLogger("conedea.cosim")


class SystemDescriptionError(ConedeaError, ValueError):
    """A system description with problems; ``problems`` lists every one of them."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("invalid system description:\n  " + "\n  ".join(self.problems))


class CoSimulationError(ConedeaError, RuntimeError):
    """An FMU failed during the run; ``result`` holds every row recorded before the failure."""

    def __init__(self, message: str, component: str, time: float, status: int | None,
                 log: list[str], result: np.ndarray | None = None):
        self.component, self.time, self.status, self.log, self.result = component, time, status, log, result
        tail = "\n    ".join(log[-10:])
        super().__init__(message + (f"\n  log of {component}:\n    {tail}" if log else ""))


@dataclass(frozen=True)
class ComponentSpec:
    """One FMU in the system; ``start_values`` maps variable names to values set before initialisation."""

    name: str
    fmu: Path
    start_values: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """``source`` = (component, output) feeds ``target`` = (component, input)."""

    source: tuple[str, str]
    target: tuple[str, str]


@dataclass(frozen=True)
class SystemSpec:
    name: str
    components: tuple[ComponentSpec, ...]  # also the Gauss-Seidel order
    connections: tuple[Connection, ...] = ()
    #: a component may end the run early by asking to terminate (fmi2Discard with fmi2Terminated);
    #: False for systems whose components never end on purpose (conedea's speaker), where such a
    #: request can only be a failure (pythonfmu without conedea's FMI front reports it after any discard)
    termination: bool = True


def check_system(system: SystemSpec, record: Iterable[tuple[str, str]] = (),
                 descriptions: dict[str, Any] | None = None) -> dict[str, Any]:
    """Validate ``system`` (and the variables to ``record``); return the model descriptions by name.

    ``descriptions`` (from an earlier check of the same system) saves reading every FMU again.
    Raises :class:`SystemDescriptionError` with every problem found.
    """
    known = descriptions or {}
    problems: list[str] = []
    descriptions: dict[str, Any] = {}
    variables: dict[str, dict[str, Any]] = {}
    names = [c.name for c in system.components]
    for dup in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"component name '{dup}' is used more than once")
    for comp in system.components:
        path = Path(comp.fmu)
        md = known.get(comp.name)
        if md is None:
            if not path.is_file():
                problems.append(f"component '{comp.name}': FMU file {path} does not exist")
                continue
            try:
                md = read_model_description(str(path), validate=False)
            except Exception as exc:  # fmpy raises plain exceptions for unreadable archives
                problems.append(f"component '{comp.name}': {path} is not a readable FMU ({exc})")
                continue
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            problems.append(f"component '{comp.name}': {path.name} is not an FMI 2.0 co-simulation FMU")
            continue
        descriptions[comp.name] = md
        variables[comp.name] = {v.name: v for v in md.modelVariables}
        for name, value in comp.start_values.items():
            var = variables[comp.name].get(name)
            if var is None:
                problems.append(f"component '{comp.name}' has no variable '{name}' (start value)")
            elif var.causality not in ("parameter", "input"):
                problems.append(f"'{comp.name}.{name}' is an {var.causality}: only parameters and inputs take start values")
            elif start_value_problem(f"{comp.name}.{name}", var, value):
                problems.append(start_value_problem(f"{comp.name}.{name}", var, value))

    def lookup(ref: tuple[str, str], role: str) -> Any:
        comp, name = ref
        if comp not in variables:
            if comp not in names:
                problems.append(f"{role} '{comp}.{name}': no component '{comp}'")
            return None
        var = variables[comp].get(name)
        if var is None:
            problems.append(f"{role} '{comp}.{name}': component '{comp}' has no variable '{name}'")
        return var

    fed: dict[tuple[str, str], tuple[str, str]] = {}
    for conn in system.connections:
        src, dst = lookup(conn.source, "connection source"), lookup(conn.target, "connection target")
        label = f"{conn.source[0]}.{conn.source[1]} -> {conn.target[0]}.{conn.target[1]}"
        if src is not None and src.causality != "output":
            problems.append(f"connection {label}: the source is an {src.causality}, not an output")
        if dst is not None and dst.causality != "input":
            problems.append(f"connection {label}: the target is an {dst.causality}, not an input")
        mismatch = (connection_problem(".".join(conn.source), src, ".".join(conn.target), dst)
                    if src is not None and dst is not None else None)
        if mismatch:
            problems.append(mismatch)
        if conn.target in fed:
            problems.append(f"input {conn.target[0]}.{conn.target[1]} is fed twice "
                            f"(from {fed[conn.target][0]}.{fed[conn.target][1]} and {conn.source[0]}.{conn.source[1]})")
        fed[conn.target] = conn.source
    for ref in record:
        lookup(ref, "recorded variable")
    if problems:
        raise SystemDescriptionError(problems)
    return descriptions


class CoSimulation:
    """A checked :class:`SystemSpec`, run with a fixed communication step.

    After :meth:`run`: ``end_reason`` says why the last run ended (the stop time, or the component
    that asked to terminate), ``terminated_by`` names that component (None at the stop time).
    """

    def __init__(self, system: SystemSpec):
        self.system = system
        self.descriptions = check_system(system)
        self.end_reason: str | None = None
        self.terminated_by: str | None = None
        self.stepping_seconds = self.stepping_cpu_seconds = 0.0  # of the last run (wall, CPU)

    def session(self, step_size: float, start_time: float = 0.0, stop_time: float | None = None,
                record: Iterable[tuple[str, str]] = (), scheme: str = "gauss-seidel",
                output: str | Path | None = None, logging_on: bool = True, chunk: int = 4096,
                keep: bool = True, sinks: Iterable[Callable[[np.ndarray], None]] = ()) -> "Session":
        """An instantiated and initialised system to be advanced step by step (a context manager).

        ``keep=False``: recorded rows are not kept in memory (only passed to ``output`` and the
        ``sinks``, each called with every block of rows, a 2-D float array with ``time`` first:
        Integer and Boolean columns as their exact values, String columns as NaN)."""
        return Session(self, step_size, start_time, stop_time, record, scheme, output, logging_on, chunk,
                       keep, sinks)

    def run(self, stop_time: float, step_size: float, start_time: float = 0.0,
            record: Iterable[tuple[str, str]] = (), scheme: str = "gauss-seidel",
            output: str | Path | None = None, progress: Callable[[float], None] | None = None,
            logging_on: bool = True, chunk: int = 4096, keep: bool = True,
            sinks: Iterable[Callable[[np.ndarray], None]] = ()) -> np.ndarray:
        """Simulate from ``start_time`` to ``stop_time`` [s] with the step ``step_size`` [s].

        ``record``: (component, variable) pairs of variables of any type, recorded after
        initialisation and after every step. ``output``: a CSV file streamed during the run.
        ``progress`` is called with the fraction done about ten times a second. ``logging_on`` is
        passed to every instance (pythonfmu drops an FMU's log messages without it). Returns the
        structured array (empty with ``keep=False``: the rows went to ``output`` and ``sinks`` only,
        and the memory used does not grow with the duration). A slave that asks to terminate ends
        the run early, normally: see ``end_reason``.

        The steps are taken in blocks of ``chunk``; SIGINT is deferred for the run (it must not
        reach Python code running inside an FMU, which pythonfmu would make fatal) and stops it
        after the current block with :class:`conedea.interrupt.Interrupted`, whose ``result``
        holds the rows kept so far (the CSV file is complete up to there).
        """
        if not (np.isfinite(stop_time) and np.isfinite(start_time) and stop_time >= start_time):
            raise SystemDescriptionError([f"stop time {stop_time} s must be finite and not before the start {start_time} s"])
        steps = int(round((stop_time - start_time) / step_size)) if np.isfinite(step_size) and step_size > 0 else 0
        self.end_reason = self.terminated_by = None
        self.stepping_seconds = 0.0  # wall time in the steps (Session.advance), start-up excluded
        self.stepping_cpu_seconds = 0.0  # the process's CPU time in them
        with interrupt.deferred() as stop, \
                self.session(step_size, start_time, stop_time, record, scheme, output, logging_on, chunk,
                             keep, sinks) as s:
            done = 0
            try:
                while done < steps and s.terminated_by is None:
                    stop.check(None, s.time)
                    piece = min(max(int(chunk), 1), steps - done)
                    began, began_cpu = _time.perf_counter(), _time.process_time()
                    s.advance(piece, None if progress is None else
                              (lambda frac, d=done, k=piece: progress((d + frac * k) / steps)))
                    self.stepping_seconds += _time.perf_counter() - began
                    self.stepping_cpu_seconds += _time.process_time() - began_cpu
                    done += piece
                stop.check(None, s.time)
            except interrupt.Interrupted as exc:
                exc.result = s.result  # the rows so far, built only now (at every block: quadratic in the run)
                raise
            if s.terminated_by is None:
                s.end_reason = f"reached the stop time {s.time:.9g} s"
            self.end_reason, self.terminated_by = s.end_reason, s.terminated_by
            if progress is not None:
                progress(1.0)
            return s.result


class Session:
    """The FMI life cycle of one run: ``__enter__`` instantiates and initialises every component,
    :meth:`advance` steps on the grid ``t_k = t0 + k h``, ``__exit__`` terminates and frees them.

    ``terminated_by``: the component that asked to end the run (None while none has), ``end_reason``
    a sentence saying so (set by :meth:`CoSimulation.run` when the stop time is reached)."""

    def __init__(self, sim: CoSimulation, step_size: float, start_time: float, stop_time: float | None,
                 record: Iterable[tuple[str, str]], scheme: str, output: str | Path | None,
                 logging_on: bool, chunk: int, keep: bool = True,
                 sinks: Iterable[Callable[[np.ndarray], None]] = ()):
        self.system = sim.system
        self.descriptions = sim.descriptions
        self.record = list(record)
        check_system(self.system, self.record, sim.descriptions)  # the record; the FMUs were read
        if scheme not in ("gauss-seidel", "jacobi"):
            raise SystemDescriptionError([f"unknown scheme '{scheme}' (choose gauss-seidel or jacobi)"])
        if not (np.isfinite(step_size) and step_size > 0):
            raise SystemDescriptionError([f"step size {step_size} s must be positive and finite"])
        self.step_size, self.start_time, self.stop_time = float(step_size), float(start_time), stop_time
        self.gauss_seidel = scheme == "gauss-seidel"
        self.names = ["time"] + [f"{c}.{v}" for c, v in self.record]
        variables = {c.name: {v.name: v for v in self.descriptions[c.name].modelVariables} for c in self.system.components}
        self.types = ["Real"] + [variables[c][v].type for c, v in self.record]
        self.n_strings = self.types.count("String")
        self.output, self.logging_on, self.chunk = output, logging_on, chunk
        self.keep, self.sinks = keep, list(sinks)
        self.k = 0  # steps taken
        self.end_reason: str | None = None
        self.terminated_by: str | None = None
        self._rows: list[np.ndarray] = []  # blocks of recorded rows (numeric columns)
        self._strings: list[np.ndarray] = []  # the String columns of those blocks
        self._stream: CsvStream | None = None
        self._comps: list[Component] = []
        self._by_name: dict[str, Component] = {}
        self._current: str | None = None
        self._workdir: Path | None = None
        self._stepper = None  # the C loop of this plan (conedea.cosim.stepper), or None: the Python loop

    # ------------------------------------------------------------------ life cycle
    def __enter__(self) -> "Session":
        self._workdir = Path(tempfile.mkdtemp(prefix="conedea-cosim-"))
        self._stream = CsvStream(Path(self.output), self.names, self.types) if self.output is not None else None
        try:
            self._open()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def time(self) -> float:
        return self.start_time + self.k * self.step_size

    @property
    def result(self) -> np.ndarray:
        """Every row recorded so far, as a structured array with ``time`` first."""
        rows = np.concatenate(self._rows) if self._rows else np.zeros((0, len(self.names)))
        strings = (np.concatenate(self._strings) if self._strings else np.zeros((0, self.n_strings), object)) \
            if self.n_strings else None
        return structured(self.names, self.types, rows, strings)

    def _fail(self, exc: Exception) -> CoSimulationError:
        comp = self._by_name.get(self._current)
        log = comp.log if comp else []
        if isinstance(exc, CoSimulationError):
            exc.result = self.result
            return exc
        if isinstance(exc, OutputError):  # the CSV or a sink could not write (a full disk): no component's failure
            return exc
        if isinstance(exc, FMICallException):
            label = STATUS[exc.status] if 0 <= exc.status < len(STATUS) else "?"
            return CoSimulationError(
                f"component '{self._current}' failed in {exc.function} at t = {self.time:.9g} s "
                f"with status {exc.status} ({label})", self._current, self.time, exc.status, log, self.result)
        return CoSimulationError(f"component '{self._current}' could not be run: {exc}", self._current or "",
                                 self.time, None, log, self.result)

    def _open(self) -> None:
        try:
            for spec in self.system.components:
                self._current = spec.name
                comp = Component(spec, self.descriptions[spec.name], self._workdir, self.logging_on)
                self._comps.append(comp)
                self._by_name[spec.name] = comp
            self._bind()
            t = self.start_time
            for comp in self._comps:
                self._current = comp.name
                comp.fmu.setupExperiment(startTime=self.start_time, stopTime=self.stop_time)
                comp.set_start_values()
                comp.fmu.enterInitializationMode()
            # FMI 2.0 initialisation as standard masters do it: every component in initialisation
            # mode, then in the stepping order each reads its inputs from the outputs of those before
            # it (their initial unknowns, true in initialisation mode: a driver's V(t0) reaches the
            # DEA before it solves its equilibrium), and only then do all leave initialisation.
            for comp, scalar, vector, sets, _, _ in self._plan:
                self._current = comp.name
                _copy(scalar, vector)
                for call, name in sets + comp.calls(initialising=True)[1]:
                    _check(comp, call(), name, t)
            for comp, _, _, _, _, gets in self._plan:
                self._current = comp.name
                comp.fmu.exitInitializationMode()
                comp.initialized = True
                for call, name in gets:  # the outputs again, and the recorded inputs and parameters
                    _check(comp, call(), name, t)
            row = np.empty((1, len(self.names)))
            strings = np.empty((1, self.n_strings), object) if self.n_strings else None
            self._record(row, strings, 0, t)
            self._keep(row, strings)
        except Exception as exc:
            raise self._fail(exc) from None

    def _bind(self) -> None:
        """Channels, link copies and the bound calls of every component, prepared once."""
        system, comps, by_name = self.system, self._comps, self._by_name
        # which outputs each component must deliver (connected, then recorded), what else is recorded
        needed: dict[str, list[str]] = {c.name: [] for c in comps}
        for conn in system.connections:
            if conn.source[1] not in needed[conn.source[0]]:
                needed[conn.source[0]].append(conn.source[1])
        for comp_name, var in self.record:
            if var not in needed[comp_name] and by_name[comp_name].vars[var].causality == "output":
                needed[comp_name].append(var)
        extra: dict[str, list[str]] = {c.name: [] for c in comps}
        for comp_name, var in self.record:
            if var not in needed[comp_name] and var not in extra[comp_name]:
                extra[comp_name].append(var)
        for comp in comps:
            comp.bind([c.target[1] for c in system.connections if c.target[0] == comp.name],
                      needed[comp.name] + extra[comp.name], len(needed[comp.name]))
        # per target: one (source channel, source indices, input indices) group per source and type
        self._plan = []
        for comp in comps:
            groups: dict[tuple[str, str], tuple] = {}
            for conn in system.connections:
                if conn.target[0] != comp.name:
                    continue
                src_ch, i = by_name[conn.source[0]].where[conn.source[1]]
                dst_ch, j = comp.in_where[conn.target[1]]
                group = groups.setdefault((conn.source[0], dst_ch.kind), (src_ch, [], [], dst_ch))
                group[1].append(i)
                group[2].append(j)
            scalar, vector = [], []
            for src_ch, si, dj, dst_ch in groups.values():
                sc, vec = copy_plan([(src_ch, si, dj)], dst_ch, SCALAR_COPY_LIMIT)
                scalar += sc
                vector += vec
            sets, gets = comp.calls()
            self._plan.append((comp, scalar, vector, sets, functools.partial(comp._step, comp._c), gets))
        # the record: numeric columns copied from the channels' buffers, Strings from their lists
        self._rec_fast, self._rec_str = [], []
        for j, (comp_name, var) in enumerate(self.record, start=1):
            ch, i = by_name[comp_name].where[var]
            if ch.kind == "String":
                self._rec_str.append((len(self._rec_str), ch.out_values, i))
            else:
                self._rec_fast.append((j, ch.out_values, i))
        self._nan_cols = [j for j, kind in enumerate(self.types) if kind == "String"]
        self._stepper = stepper_for(self)

    def _record(self, block: np.ndarray, strings: np.ndarray | None, s: int, t: float) -> None:
        block[s, 0] = t
        for j, buf, i in self._rec_fast:
            block[s, j] = buf[i]
        for j, values, i in self._rec_str:
            strings[s, j] = values[i].decode("utf-8", "replace")
        for j in self._nan_cols:
            block[s, j] = np.nan

    def _keep(self, rows: np.ndarray, strings: np.ndarray | None = None) -> None:
        if self.keep:
            self._rows.append(rows)
            if strings is not None:
                self._strings.append(strings)
        if self._stream is not None:
            self._stream.write(rows, strings)
        for sink in self.sinks:
            sink(rows)

    def _terminated(self, comp: Component, t: float, when: float | None) -> None:
        self.terminated_by = comp.name
        told = f" (its last successful time {when:.9g} s)" if when is not None else ""
        self.end_reason = (f"component '{comp.name}' asked to terminate in the step from t = {t:.9g} s{told}: "
                           f"the run ended at t = {t:.9g} s")
        tail = f"; its log: {comp.log[-1]}" if comp.log else ""
        log.info("%s%s", self.end_reason, tail)

    def advance(self, steps: int, progress: Callable[[float], None] | None = None) -> np.ndarray:
        """Take ``steps`` communication steps; return their recorded rows (structured).

        Fewer rows come back if a component asks to terminate (``terminated_by`` is then set, and a
        later call raises :class:`CoSimulationError`). The C loop or the Python loop: the same bits."""
        if self.terminated_by is not None:
            raise CoSimulationError(f"the run has ended: {self.end_reason}", self.terminated_by, self.time, None, [],
                                    self.result)
        steps = int(steps)
        block = np.empty((steps, len(self.names)))
        strings = np.empty((steps, self.n_strings), object) if self.n_strings else None
        filled = [0]  # the rows done, set by the loop however it ends
        try:
            if self._stepper is not None:
                c_loop(self, self._stepper, block, steps, progress, filled)
            else:
                self._python_loop(block, strings, steps, progress, filled)
        except Exception as exc:
            self._keep_tail(block, strings, filled[0])
            raise self._fail(exc) from None
        self._keep_tail(block, strings, filled[0])
        if progress is not None:
            progress(1.0)
        return structured(self.names, self.types, block[:filled[0]], None if strings is None else strings[:filled[0]])

    def _step_failed(self, comp: Component, function: str, status: int, t: float) -> None:
        """A call returned ``status`` > 1: a request to terminate ends the run, anything else raises."""
        if function == "fmi2DoStep" and status == 2 and self.system.termination:
            asked, when = comp.asks_to_terminate()
            if asked:
                self._terminated(comp, t, when)
                return
        _check(comp, status, function, t)

    def _python_loop(self, block: np.ndarray, strings: np.ndarray | None, steps: int,
                     progress: Callable[[float], None] | None, done: list[int]) -> None:
        """The steps in Python (the fallback of the C loop, and the loop of plans with Strings)."""
        filled = 0
        h, t0, chunk, gauss_seidel = self.step_size, self.start_time, self.chunk, self.gauss_seidel
        perf_counter = _time.perf_counter
        last_report = _time.perf_counter()
        plan, rec_fast, typed = self._hot_plan(), self._rec_fast, bool(self._rec_str or self._nan_cols)
        try:
            for s in range(steps):
                t = t0 + self.k * h
                if not gauss_seidel:
                    for _, scalar, vector, *_ in plan:
                        _copy(scalar, vector)
                for comp, scalar, vector, set0, set0_name, sets, do_step, get0, get0_name, gets in plan:
                    self._current = comp.name
                    if gauss_seidel:
                        for dst, j, src, i in scalar:
                            dst[j] = src[i]
                        for src, si, dst, dj in vector:
                            dst[dj] = src[si]
                    t_in = perf_counter()
                    if set0 is not None:
                        status = set0()
                        if status > 1:
                            _check(comp, status, set0_name, t)
                        for call, name in sets:  # the other types, if any
                            status = call()
                            if status > 1:
                                _check(comp, status, name, t)
                    status = do_step(t, h, 1)
                    if status > 1:
                        self._step_failed(comp, "fmi2DoStep", status, t)
                        return  # (it raises unless the component asked to terminate)
                    if get0 is not None:
                        status = get0()
                        if status > 1:
                            _check(comp, status, get0_name, t)
                        for call, name in gets:
                            status = call()
                            if status > 1:
                                _check(comp, status, name, t)
                    comp.seconds += perf_counter() - t_in
                self.k += 1
                if typed:
                    self._record(block, strings, s, t0 + self.k * h)
                else:
                    block[s, 0] = t0 + self.k * h
                    for j, buf, i in rec_fast:
                        block[s, j] = buf[i]
                filled = s + 1
                if filled % chunk == 0:
                    self._keep(block[filled - chunk:filled], None if strings is None else strings[filled - chunk:filled])
                if progress is not None and _time.perf_counter() - last_report > 0.1:
                    progress(filled / steps)
                    last_report = _time.perf_counter()
        finally:
            done[0] = filled

    def _hot_plan(self) -> list[tuple]:
        """The Python loop's plan: each component's first set and get call apart from the others."""
        hot = []
        for comp, scalar, vector, sets, do_step, gets in self._plan:
            set0, set0_name = sets[0] if sets else (None, "")
            get0, get0_name = gets[0] if gets else (None, "")
            hot.append((comp, scalar, vector, set0, set0_name, tuple(sets[1:]), do_step, get0, get0_name,
                        tuple(gets[1:])))
        return hot

    def _keep_tail(self, block: np.ndarray, strings: np.ndarray | None, filled: int) -> None:
        tail = filled - filled % self.chunk
        if filled > tail:
            self._keep(block[tail:filled], None if strings is None else strings[tail:filled])

    def component_seconds(self) -> dict[str, float]:
        """Wall time spent in each component's FMI calls of the steps (inputs, doStep, outputs) so far
        [s]: from just before the first set to just after the last get of the component in every step
        (``perf_counter`` in the Python loop; in the C loop the time-stamp counter scaled to
        CLOCK_MONOTONIC over each block, or that clock itself: :mod:`conedea.cosim.stepper`), so the
        link copies and the record are the master's own time. A step that fails is not counted."""
        return {c.name: c.seconds for c in self._comps}

    def close(self) -> None:
        try:
            if self._stream is not None:
                stream, self._stream = self._stream, None
                stream.close()
        finally:
            self._stepper = None  # it points into the components' buffers
            for comp in reversed(self._comps):
                comp.close()
            self._comps = []
            if self._workdir is not None:
                shutil.rmtree(self._workdir, ignore_errors=True)
                self._workdir = None


def _copy(scalar: list, vector: list) -> None:
    for dst, j, src, i in scalar:
        dst[j] = src[i]
    for src, si, dst, dj in vector:
        dst[dj] = src[si]


def _check(comp: Component, status: int, function: str, t: float) -> None:
    if status > 1:
        label = STATUS[status] if 0 <= status < len(STATUS) else "illegal status"
        raise CoSimulationError(
            f"component '{comp.name}' returned {label} (status {status}) from {function} at t = {t:.9g} s",
            comp.name, t, status, comp.log)
