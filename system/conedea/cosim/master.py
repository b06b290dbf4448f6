"""A fixed-step FMI 2.0 co-simulation master built on fmpy.

It knows FMI, not loudspeakers. A :class:`SystemSpec` lists components (an FMU each, with start
values), and connections from outputs to inputs; :func:`check_system` reads every model description
and reports every problem at once (unknown components or variables, an output set as a start value,
a connection that does not go from an output to an input, an input fed twice, mismatched types).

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
- an FMU that returns error, discard or fatal stops the run with :class:`CoSimulationError`
  naming the component, the time, the FMI function and status, and the component's log.

The hot loop calls the FMUs' C functions with preallocated ctypes buffers (one ``fmi2SetReal``, one
``fmi2DoStep`` and one ``fmi2GetReal`` per component and step, each bound once to its arguments) and
copies the links between those buffers without Python-level allocation.
"""

from __future__ import annotations

import ctypes
import functools
import shutil
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import calloc, free

from conedea_plant import ConedeaError

from conedea import interrupt
from conedea.io import AtomicFile, output_error

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
#: links from one source to one target up to this many are copied one by one (see Session._step_plan)
SCALAR_COPY_LIMIT = 8
_PY_TYPES = {"Real": (float, int), "Integer": (int,), "Enumeration": (int,), "Boolean": (bool,), "String": (str,)}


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
            elif not isinstance(value, _PY_TYPES[var.type]) or (var.type != "Boolean" and isinstance(value, bool)):
                problems.append(f"'{comp.name}.{name}' is {var.type}; the start value {value!r} is not")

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
        if src is not None and dst is not None and src.type != dst.type:
            problems.append(f"connection {label}: types differ ({src.type} -> {dst.type})")
        if conn.target in fed:
            problems.append(f"input {conn.target[0]}.{conn.target[1]} is fed twice "
                            f"(from {fed[conn.target][0]}.{fed[conn.target][1]} and {conn.source[0]}.{conn.source[1]})")
        fed[conn.target] = conn.source
        if src is not None and dst is not None and src.type != "Real":
            problems.append(f"connection {label}: only Real signals are connected by this master")
    for ref in record:
        var = lookup(ref, "recorded variable")
        if var is not None and var.type != "Real":
            problems.append(f"recorded variable '{ref[0]}.{ref[1]}' is {var.type}; only Real variables are recorded")
    if problems:
        raise SystemDescriptionError(problems)
    return descriptions


class _Component:
    """One instantiated FMU with its log and the buffers of its hot-loop calls."""

    def __init__(self, spec: ComponentSpec, md, workdir: Path, logging_on: bool):
        self.spec, self.md = spec, md
        self.name = spec.name
        self.vars = {v.name: v for v in md.modelVariables}
        self.log: list[str] = []
        self.unzipdir = extract(str(spec.fmu), unzipdir=str(workdir / spec.name))

        def logger(env, instance, status, category, message):
            label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
            self.log.append(f"[{label}] {message.decode('utf-8', 'replace')}")

        self._logger = fmi2CallbackLoggerTYPE(logger)  # kept alive as long as the instance
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=spec.name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        self.instantiated = True
        self.initialized = False
        self.seconds = 0.0  # wall time in this component's set/doStep/get calls

    def set_start_values(self) -> None:
        for name, value in self.spec.start_values.items():
            var = self.vars[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Enumeration": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean, "String": self.fmu.setString}[var.type]
            setter([var.valueReference], [value])

    def bind(self, inputs: list[str], outputs: list[str]) -> None:
        """Preallocate the value references and buffers of the hot loop."""
        c_vr = ctypes.c_uint
        self.in_names, self.out_names = inputs, outputs
        self.in_vr = (c_vr * len(inputs))(*[self.vars[n].valueReference for n in inputs])
        self.out_vr = (c_vr * len(outputs))(*[self.vars[n].valueReference for n in outputs])
        self.in_buf = (ctypes.c_double * max(1, len(inputs)))()
        self.out_buf = (ctypes.c_double * max(1, len(outputs)))()
        self.inputs = np.ctypeslib.as_array(self.in_buf)[: len(inputs)]
        self.outputs = np.ctypeslib.as_array(self.out_buf)[: len(outputs)]
        dll = self.fmu.dll
        self._set, self._get, self._step = dll.fmi2SetReal, dll.fmi2GetReal, dll.fmi2DoStep
        self._c = self.fmu.component

    def push_inputs(self) -> int:
        return self._set(self._c, self.in_vr, len(self.in_names), self.in_buf) if self.in_names else 0

    def pull_outputs(self) -> int:
        return self._get(self._c, self.out_vr, len(self.out_names), self.out_buf) if self.out_names else 0

    def step(self, t: float, h: float) -> int:
        return self._step(self._c, ctypes.c_double(t), ctypes.c_double(h), 1)

    def close(self) -> None:
        try:
            if self.initialized:
                self.fmu.terminate()
        except FMICallException:
            pass
        finally:
            if self.instantiated:
                self.fmu.freeInstance()
                self.instantiated = False


class _CsvStream:
    """Rows appended to a CSV file (fmpy's CSV layout: a header of names, ``time`` first), written
    beside it and moved into place when the run ends, however it ends: a file that is there is
    never damaged, and the rows computed before a failure or an interrupt are kept."""

    def __init__(self, path: Path, names: list[str]):
        self.path = Path(path)
        self.sink = AtomicFile(self.path, "w", "the time series")
        self.file = self.sink.file
        self.file.write(",".join(f'"{n}"' for n in names) + "\n")

    def write(self, rows: np.ndarray) -> None:
        try:
            np.savetxt(self.file, rows, delimiter=",", fmt="%.17g")
        except OSError as exc:
            raise output_error(self.path, exc, "the time series") from None

    def close(self) -> None:
        self.sink.commit()


class CoSimulation:
    """A checked :class:`SystemSpec`, run with a fixed communication step."""

    def __init__(self, system: SystemSpec):
        self.system = system
        self.descriptions = check_system(system)

    def session(self, step_size: float, start_time: float = 0.0, stop_time: float | None = None,
                record: Iterable[tuple[str, str]] = (), scheme: str = "gauss-seidel",
                output: str | Path | None = None, logging_on: bool = True, chunk: int = 4096,
                keep: bool = True, sinks: Iterable[Callable[[np.ndarray], None]] = ()) -> "Session":
        """An instantiated and initialised system to be advanced step by step (a context manager).

        ``keep=False``: recorded rows are not kept in memory (only passed to ``output`` and the
        ``sinks``, each called with every block of rows, a 2-D array with ``time`` first)."""
        return Session(self, step_size, start_time, stop_time, record, scheme, output, logging_on, chunk,
                       keep, sinks)

    def run(self, stop_time: float, step_size: float, start_time: float = 0.0,
            record: Iterable[tuple[str, str]] = (), scheme: str = "gauss-seidel",
            output: str | Path | None = None, progress: Callable[[float], None] | None = None,
            logging_on: bool = True, chunk: int = 4096, keep: bool = True,
            sinks: Iterable[Callable[[np.ndarray], None]] = ()) -> np.ndarray:
        """Simulate from ``start_time`` to ``stop_time`` [s] with the step ``step_size`` [s].

        ``record``: (component, variable) pairs of Real variables, recorded after initialisation
        and after every step. ``output``: a CSV file streamed during the run. ``progress`` is called
        with the fraction done about ten times a second. ``logging_on`` is passed to every
        instance (pythonfmu drops an FMU's log messages without it). Returns the structured array
        (empty with ``keep=False``: the rows went to ``output`` and ``sinks`` only, and the memory
        used does not grow with the duration).

        The steps are taken in blocks of ``chunk``; SIGINT is deferred for the run (it must not
        reach Python code running inside an FMU, which pythonfmu would make fatal) and stops it
        after the current block with :class:`conedea.interrupt.Interrupted`, whose ``result``
        holds the rows kept so far (the CSV file is complete up to there).
        """
        if not (np.isfinite(stop_time) and np.isfinite(start_time) and stop_time >= start_time):
            raise SystemDescriptionError([f"stop time {stop_time} s must be finite and not before the start {start_time} s"])
        steps = int(round((stop_time - start_time) / step_size)) if np.isfinite(step_size) and step_size > 0 else 0
        with interrupt.deferred() as stop, \
                self.session(step_size, start_time, stop_time, record, scheme, output, logging_on, chunk,
                             keep, sinks) as s:
            done = 0
            while done < steps:
                stop.check(s.result, s.time)
                piece = min(max(int(chunk), 1), steps - done)
                s.advance(piece, None if progress is None else
                          (lambda frac, d=done, k=piece: progress((d + frac * k) / steps)))
                done += piece
            stop.check(s.result, s.time)
            if progress is not None:
                progress(1.0)
            return s.result


class Session:
    """The FMI life cycle of one run: ``__enter__`` instantiates and initialises every component,
    :meth:`advance` steps on the grid ``t_k = t0 + k h``, ``__exit__`` terminates and frees them."""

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
        self.dtype = np.dtype([(n, np.float64) for n in self.names])
        self.output, self.logging_on, self.chunk = output, logging_on, chunk
        self.keep, self.sinks = keep, list(sinks)
        self.k = 0  # steps taken
        self._rows: list[np.ndarray] = []  # blocks of recorded rows
        self._stream: _CsvStream | None = None
        self._comps: list[_Component] = []
        self._by_name: dict[str, _Component] = {}
        self._current: str | None = None
        self._workdir: Path | None = None

    # ------------------------------------------------------------------ life cycle
    def __enter__(self) -> "Session":
        self._workdir = Path(tempfile.mkdtemp(prefix="conedea-cosim-"))
        self._stream = _CsvStream(Path(self.output), self.names) if self.output is not None else None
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
        out = np.zeros(rows.shape[0], dtype=self.dtype)
        for j, name in enumerate(self.names):
            out[name] = rows[:, j]
        return out

    def _fail(self, exc: Exception) -> CoSimulationError:
        comp = self._by_name.get(self._current)
        log = comp.log if comp else []
        if isinstance(exc, CoSimulationError):
            exc.result = self.result
            return exc
        if isinstance(exc, FMICallException):
            label = STATUS[exc.status] if 0 <= exc.status < len(STATUS) else "?"
            return CoSimulationError(
                f"component '{self._current}' failed in {exc.function} at t = {self.time:.9g} s "
                f"with status {exc.status} ({label})", self._current, self.time, exc.status, log, self.result)
        return CoSimulationError(f"component '{self._current}' could not be run: {exc}", self._current or "",
                                 self.time, None, log, self.result)

    def _open(self) -> None:
        system, record = self.system, self.record
        try:
            for spec in system.components:
                self._current = spec.name
                comp = _Component(spec, self.descriptions[spec.name], self._workdir, self.logging_on)
                self._comps.append(comp)
                self._by_name[spec.name] = comp
            comps, by_name = self._comps, self._by_name
            # which outputs each component must deliver, and where each input comes from
            needed: dict[str, list[str]] = {c.name: [] for c in comps}
            for conn in system.connections:
                if conn.source[1] not in needed[conn.source[0]]:
                    needed[conn.source[0]].append(conn.source[1])
            for comp_name, var in record:
                if var not in needed[comp_name] and by_name[comp_name].vars[var].causality == "output":
                    needed[comp_name].append(var)
            feeds: dict[str, list[tuple[str, int]]] = {c.name: [] for c in comps}
            for conn in system.connections:
                feeds[conn.target[0]].append((conn.source[0], needed[conn.source[0]].index(conn.source[1])))
            for comp in comps:
                comp.bind([c.target[1] for c in system.connections if c.target[0] == comp.name], needed[comp.name])
            # per target: one (source outputs, source indices, input indices) group per source, so
            # that a step copies each group with one NumPy take instead of a loop over the links
            self._wiring = []
            for comp in comps:
                groups = {}
                for j, (src, i) in enumerate(feeds[comp.name]):
                    groups.setdefault(src, ([], []))
                    groups[src][0].append(i)
                    groups[src][1].append(j)
                self._wiring.append((comp, [(by_name[src], np.array(si), np.array(dj))
                                            for src, (si, dj) in groups.items()]))
            self._plan = [self._step_plan(comp, groups) for comp, groups in self._wiring]
            # recorded non-output variables (inputs, parameters) are read through fmpy per row
            self._rec_plan = []
            for comp_name, var in record:
                comp = by_name[comp_name]
                if var in comp.out_names:
                    self._rec_plan.append((comp.outputs, comp.out_names.index(var), None))
                else:
                    self._rec_plan.append((None, 0, (comp, comp.vars[var].valueReference)))
            # the usual case, outputs only: the hot loop copies them from the ctypes buffers
            self._rec_fast = None
            if all(slow is None for _, _, slow in self._rec_plan):
                out_bufs = {id(c.outputs): c.out_buf for c in comps}
                self._rec_fast = [(j, out_bufs[id(buf)], i)
                                  for j, (buf, i, _) in enumerate(self._rec_plan, start=1)]
            t = self.start_time
            for comp in comps:
                self._current = comp.name
                comp.fmu.setupExperiment(startTime=self.start_time, stopTime=self.stop_time)
                comp.set_start_values()
                comp.fmu.enterInitializationMode()
            # FMI 2.0 initialisation as standard masters do it: every component in initialisation
            # mode, then in the stepping order each reads its inputs from the outputs of those before
            # it (their initial unknowns, true in initialisation mode: a driver's V(t0) reaches the
            # DEA before it solves its equilibrium), and only then do all leave initialisation.
            for comp, groups in self._wiring:
                self._current = comp.name
                for src, si, dj in groups:
                    comp.inputs[dj] = src.outputs[si]
                _check(comp, comp.push_inputs(), "fmi2SetReal", t)
                _check(comp, comp.pull_outputs(), "fmi2GetReal", t)
            for comp in comps:
                self._current = comp.name
                comp.fmu.exitInitializationMode()
                comp.initialized = True
                _check(comp, comp.pull_outputs(), "fmi2GetReal", t)
            row = np.empty((1, len(self.names)))
            self._record_row(row[0], t)
            self._keep(row)
        except Exception as exc:
            raise self._fail(exc) from None

    @staticmethod
    def _step_plan(comp: _Component, groups) -> tuple:
        """What the hot loop does for ``comp``, prepared once: the link copies and the bound C calls.

        A group of few links is copied element by element between the ctypes buffers (tens of
        nanoseconds each), a larger one by NumPy fancy indexing (about 0.3 us whatever the size;
        ``numpy.take`` with ``out`` is four times slower).
        """
        scalar, vector = [], []
        for src, si, dj in groups:
            if len(si) <= SCALAR_COPY_LIMIT:
                scalar += [(comp.in_buf, int(j), src.out_buf, int(i)) for i, j in zip(si, dj)]
            else:
                vector.append((src.outputs, si, comp.inputs, dj))
        set_real = (functools.partial(comp._set, comp._c, comp.in_vr, len(comp.in_names), comp.in_buf)
                    if comp.in_names else None)
        get_real = (functools.partial(comp._get, comp._c, comp.out_vr, len(comp.out_names), comp.out_buf)
                    if comp.out_names else None)
        return comp, scalar, vector, set_real, functools.partial(comp._step, comp._c), get_real

    def _record_row(self, row: np.ndarray, t: float) -> None:
        row[0] = t
        for j, (buf, i, slow) in enumerate(self._rec_plan, start=1):
            row[j] = buf[i] if slow is None else slow[0].fmu.getReal([slow[1]])[0]

    def _keep(self, rows: np.ndarray) -> None:
        if self.keep:
            self._rows.append(rows)
        if self._stream is not None:
            self._stream.write(rows)
        for sink in self.sinks:
            sink(rows)

    def advance(self, steps: int, progress: Callable[[float], None] | None = None) -> np.ndarray:
        """Take ``steps`` communication steps; return their recorded rows (structured)."""
        steps = int(steps)
        block = np.empty((steps, len(self.names)))
        filled = 0
        h, t0 = self.step_size, self.start_time
        gauss_seidel = self.gauss_seidel
        perf_counter = _time.perf_counter
        last_report = _time.perf_counter()
        plan, rec_fast = self._plan, self._rec_fast
        try:
            for s in range(steps):
                t = t0 + self.k * h
                if not gauss_seidel:
                    for _, scalar, vector, _, _, _ in plan:
                        for dst, j, src, i in scalar:
                            dst[j] = src[i]
                        for src, si, dst, dj in vector:
                            dst[dj] = src[si]
                for comp, scalar, vector, set_real, do_step, get_real in plan:
                    self._current = comp.name
                    if gauss_seidel:
                        for dst, j, src, i in scalar:
                            dst[j] = src[i]
                        for src, si, dst, dj in vector:
                            dst[dj] = src[si]
                    t_in = perf_counter()
                    if set_real is not None:
                        status = set_real()
                        if status > 1:
                            _check(comp, status, "fmi2SetReal", t)
                    status = do_step(t, h, 1)
                    if status > 1:
                        _check(comp, status, "fmi2DoStep", t)
                    if get_real is not None:
                        status = get_real()
                        if status > 1:
                            _check(comp, status, "fmi2GetReal", t)
                    comp.seconds += perf_counter() - t_in
                self.k += 1
                if rec_fast is None:
                    self._record_row(block[s], t0 + self.k * h)
                else:
                    block[s, 0] = t0 + self.k * h
                    for j, buf, i in rec_fast:
                        block[s, j] = buf[i]
                filled = s + 1
                if filled % self.chunk == 0:
                    self._keep(block[filled - self.chunk:filled])
                if progress is not None and _time.perf_counter() - last_report > 0.1:
                    progress(filled / steps)
                    last_report = _time.perf_counter()
        except Exception as exc:
            tail = filled - filled % self.chunk
            if filled > tail:
                self._keep(block[tail:filled])
            raise self._fail(exc) from None
        tail = filled - filled % self.chunk
        if filled > tail:
            self._keep(block[tail:filled])
        if progress is not None:
            progress(1.0)
        out = np.zeros(filled, dtype=self.dtype)
        for j, name in enumerate(self.names):
            out[name] = block[:filled, j]
        return out

    def component_seconds(self) -> dict[str, float]:
        """Wall time spent in each component's FMI calls (inputs, doStep, outputs) so far [s]."""
        return {c.name: c.seconds for c in self._comps}

    def close(self) -> None:
        try:
            if self._stream is not None:
                stream, self._stream = self._stream, None
                stream.close()
        finally:
            for comp in reversed(self._comps):
                comp.close()
            self._comps = []
            if self._workdir is not None:
                shutil.rmtree(self._workdir, ignore_errors=True)
                self._workdir = None


def _check(comp: _Component, status: int, function: str, t: float) -> None:
    if status > 1:
        label = STATUS[status] if 0 <= status < len(STATUS) else "illegal status"
        raise CoSimulationError(
            f"component '{comp.name}' returned {label} (status {status}) from {function} at t = {t:.9g} s",
            comp.name, t, status, comp.log)
