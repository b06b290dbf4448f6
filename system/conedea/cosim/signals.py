"""Typed signals of the co-simulation master: every FMI 2.0 type, checked, batched and recorded.

FMI 2.0 has four base types, each with its own get/set functions: Real (``fmi2Real``, a C double),
Integer (``fmi2Integer``, a C int), Boolean (``fmi2Boolean``, a C int, 0 false, anything else true)
and String (``fmi2String``, a NUL-terminated UTF-8 ``char *``). An Enumeration variable holds the
value of one of its declared items and is read and written with ``fmi2GetInteger``/``fmi2SetInteger``:
here it travels on the Integer channel.

Connections (:func:`connection_problem`) join like types only; the master converts nothing, with one
exception: Enumeration -> Integer (every item value is an Integer). Refused: Real <-> Integer (a
silent rounding or widening is a modelling decision, not the master's), Integer -> Enumeration (an
Integer need not be an item), anything to or from Boolean or String of another type, and an
Enumeration -> Enumeration whose source has items (value and name) the target's type does not declare.

A :class:`Component` (one instantiated FMU) has a :class:`Channel` per base type, holding the value
references and ctypes buffers of all the variables of that type it sets (its connected inputs) and
gets (the outputs others read, then those recorded), so that a step makes one ``fmi2SetXxx`` and one ``fmi2GetXxx`` per component and type,
each bound once to its arguments. Strings are copied out of the FMU right after the get (the FMU owns
the ``char *`` only until its next call).

Recording: every numeric column (Real, Integer, Boolean, Enumeration) is held in one 2-D float64
block (``time`` first; int32 and 0/1 are exact in a double), String columns in an object block
beside it; :func:`structured` builds the result with the types of fmpy's results (float64, int32,
bool; str as object), and :class:`CsvStream` writes each column in its own format.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from conedea.io import AtomicFile, output_error

STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]
FMI2_TERMINATED, FMI2_LAST_SUCCESSFUL_TIME = 3, 2  # fmi2StatusKind

#: the FMI 2.0 base type each variable type travels on
CHANNEL = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p}
#: the NumPy type of each recorded column (those of fmpy's results; str for String)
DTYPE = {"Real": np.float64, "Integer": np.int32, "Enumeration": np.int32, "Boolean": np.bool_, "String": object}
#: the Python values a start value of each type may be
PY_TYPES = {"Real": (float, int), "Integer": (int,), "Enumeration": (int,), "Boolean": (bool,), "String": (str,)}


def _items(var) -> dict[int, str]:
    declared = getattr(var, "declaredType", None)
    return {int(item.value): item.name for item in getattr(declared, "items", None) or []}


def connection_problem(source: str, src, target: str, dst) -> str | None:
    """The problem with connecting the variable ``src`` (named ``source``) to ``dst``, or None."""
    label = f"connection {source} ({src.type}) -> {target} ({dst.type})"
    if src.type == dst.type == "Enumeration":
        have, take = _items(src), _items(dst)
        missing = [f"{v} {name!r}" for v, name in sorted(have.items()) if take.get(v) != name]
        if missing:
            return (f"{label}: the source's items {', '.join(missing)} are not items of the target's "
                    f"enumeration {getattr(dst.declaredType, 'name', '?')}")
        return None
    if src.type == dst.type or (src.type, dst.type) == ("Enumeration", "Integer"):
        return None
    why = ("an Integer need not be an item of the enumeration" if (src.type, dst.type) == ("Integer", "Enumeration")
           else "this master connects like types only (and Enumeration -> Integer)")
    return f"{label}: types differ; {why}"


def start_value_problem(name: str, var, value) -> str | None:
    if not isinstance(value, PY_TYPES[var.type]) or (var.type != "Boolean" and isinstance(value, bool)):
        return f"'{name}' is {var.type}; the start value {value!r} is not"
    return None


class Channel:
    """The variables of one base type that one component sets and gets each step, batched.

    ``inputs``/``outputs`` are value references; the first ``n_init`` outputs are those read in
    initialisation mode (outputs), the rest only after it (recorded inputs, parameters, locals).
    ``in_buf``/``out_buf`` are the ctypes buffers of the calls; ``out_values`` is what links and the
    record read (``out_buf`` itself, for Strings a list of bytes copied after each get).
    """

    def __init__(self, kind: str, dll, c, inputs: list[int], outputs: list[int], n_init: int):
        self.kind, self.n_in, self.n_out, self.n_init = kind, len(inputs), len(outputs), n_init
        ctype = CTYPE[kind]
        self.in_vr = (ctypes.c_uint * self.n_in)(*inputs)
        self.out_vr = (ctypes.c_uint * self.n_out)(*outputs)
        self.in_buf = (ctype * max(1, self.n_in))()
        self.out_buf = (ctype * max(1, self.n_out))()
        if kind == "String":
            self.in_buf[:] = [b""] * max(1, self.n_in)
            self.out_values: list = [b""] * self.n_out
            self.inputs = self.outputs = None  # no NumPy views of pointers
        else:
            self.out_values = self.out_buf
            self.inputs = np.ctypeslib.as_array(self.in_buf)[: self.n_in]
            self.outputs = np.ctypeslib.as_array(self.out_buf)[: self.n_out]
        self.set_name, self.get_name = f"fmi2Set{kind}", f"fmi2Get{kind}"
        set_fn, get_fn = getattr(dll, self.set_name), getattr(dll, self.get_name)
        self.set = functools.partial(set_fn, c, self.in_vr, self.n_in, self.in_buf) if self.n_in else None
        self.get = self._getter(get_fn, c, self.n_out) if self.n_out else None
        self.get_init = self._getter(get_fn, c, n_init) if n_init else None

    def _getter(self, get_fn, c, n: int):
        call = functools.partial(get_fn, c, self.out_vr, n, self.out_buf)
        if self.kind != "String":
            return call
        values, buf = self.out_values, self.out_buf

        def get_strings() -> int:
            status = call()
            values[:n] = [b"" if v is None else v for v in buf[:n]]
            return status

        return get_strings


class Component:
    """One instantiated FMU with its log and the buffers of its hot-loop calls."""

    def __init__(self, spec, md, workdir: Path, logging_on: bool):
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

    def bind(self, inputs: list[str], outputs: list[str], n_init: int) -> None:
        """Preallocate the value references and buffers of the hot loop, one :class:`Channel` per
        FMI base type: ``inputs`` are set each step, ``outputs`` got each step (the first ``n_init``
        of them also in initialisation mode)."""
        self._c = self.fmu.component
        self._step = self.fmu.dll.fmi2DoStep
        self.channels: dict[str, Channel] = {}
        self.where: dict[str, tuple[Channel, int]] = {}  # output or recorded variable -> (channel, index)
        self.in_where: dict[str, tuple[Channel, int]] = {}
        for kind in ("Real", "Integer", "Boolean", "String"):
            ins = [n for n in inputs if CHANNEL[self.vars[n].type] == kind]
            outs = [n for n in outputs if CHANNEL[self.vars[n].type] == kind]
            if not ins and not outs:
                continue
            n_kind_init = sum(1 for n in outputs[:n_init] if CHANNEL[self.vars[n].type] == kind)
            ch = Channel(kind, self.fmu.dll, self._c, [self.vars[n].valueReference for n in ins],
                         [self.vars[n].valueReference for n in outs], n_kind_init)
            self.channels[kind] = ch
            self.where.update((n, (ch, i)) for i, n in enumerate(outs))
            self.in_where.update((n, (ch, i)) for i, n in enumerate(ins))

    def calls(self, initialising: bool = False) -> tuple[list, list]:
        """The bound set and get calls of a step (or of initialisation mode), with their names."""
        sets = [(ch.set, ch.set_name) for ch in self.channels.values() if ch.set is not None]
        gets = [(ch.get_init if initialising else ch.get, ch.get_name) for ch in self.channels.values()
                if (ch.get_init if initialising else ch.get) is not None]
        return sets, gets

    def step(self, t: float, h: float) -> int:
        return self._step(self._c, ctypes.c_double(t), ctypes.c_double(h), 1)

    def asks_to_terminate(self) -> tuple[bool, float | None]:
        """After a discarded step: ``fmi2GetBooleanStatus(fmi2Terminated)``, and the slave's
        ``fmi2LastSuccessfulTime`` if it tells it."""
        flag, when = ctypes.c_int(0), ctypes.c_double(0.0)
        dll = self.fmu.dll
        if dll.fmi2GetBooleanStatus(self._c, FMI2_TERMINATED, ctypes.byref(flag)) > 1 or not flag.value:
            return False, None
        ok = dll.fmi2GetRealStatus(self._c, FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(when)) <= 1
        return True, (when.value if ok else None)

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


def copy_plan(groups, target: Channel, limit: int) -> tuple[list, list]:
    """The link copies into ``target``: ``groups`` are (source channel, source indices, input indices).

    A group of at most ``limit`` links is copied element by element (tens of nanoseconds each), a
    larger numeric one by NumPy fancy indexing (about 0.3 us whatever the size; ``numpy.take`` with
    ``out`` is four times slower). Strings are always copied one by one.
    """
    scalar, vector = [], []
    for src, si, dj in groups:
        if len(si) <= limit or target.kind == "String":
            scalar += [(target.in_buf, int(j), src.out_values, int(i)) for i, j in zip(si, dj)]
        else:
            vector.append((src.outputs, np.asarray(si), target.inputs, np.asarray(dj)))
    return scalar, vector


def structured(names: list[str], types: list[str], rows: np.ndarray, strings: np.ndarray | None) -> np.ndarray:
    """The structured result of a numeric block ``rows`` (``time`` first) and its String columns."""
    out = np.zeros(rows.shape[0], dtype=[(n, DTYPE[t]) for n, t in zip(names, types)])
    s = 0
    for j, (name, kind) in enumerate(zip(names, types)):
        if kind == "String":
            out[name] = strings[:, s] if strings is not None else ""
            s += 1
        elif kind == "Boolean":
            out[name] = rows[:, j] != 0.0
        else:
            out[name] = rows[:, j]
    return out


def _quote(text: str) -> str:
    return '"' + text.replace('"', '""') + '"'


class CsvStream:
    """Rows appended to a CSV file (fmpy's CSV layout: a header of names, ``time`` first), written
    beside it and moved into place when the run ends, however it ends: a file that is there is
    never damaged, and the rows computed before a failure or an interrupt are kept. A write that
    failed (a full disk) may have left a row cut short: that file is dropped, not published.

    Reals are written with 17 significant digits (they read back bit for bit), Integers and
    enumerations as integers, Booleans as 0/1 (so that ``fmpy.util.read_csv`` reads every numeric
    column), Strings double-quoted with inner quotes doubled (RFC 4180; Python's ``csv`` reads them).
    """

    def __init__(self, path, names: list[str], types: list[str] | None = None):
        self.path = path
        types = types or ["Real"] * len(names)
        self.sink = AtomicFile(path, "w", "the time series")
        self.file = self.sink.file
        self.file.write(",".join(f'"{n}"' for n in names) + "\n")
        self.fmt = "%.17g" if all(t == "Real" for t in types) else ["%.17g" if t == "Real" else "%d" for t in types]
        self.types = types if "String" in types else None
        self.booleans = [j for j, t in enumerate(types) if t == "Boolean"]
        self.failed = False

    def write(self, rows: np.ndarray, strings: np.ndarray | None = None) -> None:
        if self.booleans:  # any non-zero fmi2Boolean is true: written as 1
            rows = rows.copy()
            rows[:, self.booleans] = rows[:, self.booleans] != 0.0
        try:
            if self.types is None:
                np.savetxt(self.file, rows, delimiter=",", fmt=self.fmt)
                return
            lines = []
            for r in range(rows.shape[0]):
                fields, s = [], 0
                for j, kind in enumerate(self.types):
                    if kind == "String":
                        fields.append(_quote(strings[r, s]))
                        s += 1
                    else:
                        fields.append(self.fmt[j] % rows[r, j])
                lines.append(",".join(fields) + "\n")
            self.file.write("".join(lines))
        except OSError as exc:
            self.failed = True
            raise output_error(self.path, exc, "the time series") from None

    def close(self) -> None:
        if self.failed:
            self.sink.discard()
        else:
            self.sink.commit()
