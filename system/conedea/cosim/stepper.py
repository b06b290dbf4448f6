"""The master's hot loop in C (``stepper.c``): the same steps as the Python loop, without Python
between the FMI calls.

At 48 kHz a communication step of the speaker chain has 20.8 us in real time. The Python loop of
:meth:`conedea.cosim.master.Session.advance` makes per component and step a ctypes call for each of
``fmi2SetReal``, ``fmi2DoStep`` and ``fmi2GetReal`` (argument conversion, GIL release and
re-acquisition), takes ``perf_counter`` twice, copies the links and records the row in Python: about
1 us a call with the loop around it (``tests/benchmarks/bench_master.py --c-vs-python``: a step of two
C FMUs whose own calls cost nanoseconds, five calls, takes about 5 us in the Python loop, 0.1 us
here). ``stepper.c`` does the same on the same ctypes buffers, calling the FMUs' functions through
their pointers, for a block of steps per ctypes call.

What it covers: plans whose channels are Real, Integer and Boolean (enumerations travel on the
Integer channel), links and recorded columns alike. A plan with a String channel (a String linked or
recorded) runs in the Python loop, as does every plan when there is no C compiler, when the cache
folder cannot be written, or with ``CONEDEA_C_STEPPER=0`` in the environment (read when a session
opens). Both loops give the same results bit for bit (``tests/test_stepper.py``): the time grid
``t0 + k h`` is computed with the same two floating-point operations (the file is compiled with
``-ffp-contract=off``, so no fused multiply-add), doubles are copied as bytes, and Integers and
Booleans are recorded as their value in a double, as NumPy stores a Python int.

Component times (:meth:`Session.component_seconds`): the loop reads a clock just before each
component's first set and just after its last get, in every step. Where the kernel's clock source is
the time-stamp counter (x86, constant and synchronised across cores) it reads the counter (about 9 ns
a reading here, against 25 - 60 ns for ``clock_gettime``) and scales the ticks to CLOCK_MONOTONIC
(``perf_counter``'s clock) by the ratio of the two over each block of steps; elsewhere it reads
CLOCK_MONOTONIC. What each costs a step: ``tests/benchmarks/bench_master.py --timing``.

The library is compiled on first use with the system's C compiler (``cc``, else ``gcc``) into
``$XDG_CACHE_HOME/conedea/stepper/`` (default ``~/.cache``), under a name keyed by a hash of the
source, the flags and the compiler (its path, size and modification time), written to a temporary
file beside it and renamed into place (:class:`conedea.io.AtomicFile`), so that two processes
compiling at once each load a complete library. Where the cache cannot be written, or its library not
loaded, it is compiled into a temporary folder for the process instead.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from conedea.io import AtomicFile

SOURCE = Path(__file__).resolve().parent / "stepper.c"
FLAGS = ("-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fno-fast-math")
KINDS = ("Real", "Integer", "Boolean")  # the order of stepper.c's channels
#: the FMI function of each failed-call code of stepper.c (CS_SET + kind, CS_DO_STEP, CS_GET + kind)
CALLS = tuple(f"fmi2Set{k}" for k in KINDS) + ("fmi2DoStep",) + tuple(f"fmi2Get{k}" for k in KINDS)
#: a call of the C loop returns after the first 16 steps past this much wall time [s] (for progress)
BUDGET = 0.1
log = logging.getLogger("conedea.cosim")


class _Channel(ctypes.Structure):
    _fields_ = [("set", ctypes.c_void_p), ("get", ctypes.c_void_p), ("in_vr", ctypes.c_void_p),
                ("out_vr", ctypes.c_void_p), ("in_buf", ctypes.c_void_p), ("out_buf", ctypes.c_void_p),
                ("n_in", ctypes.c_size_t), ("n_out", ctypes.c_size_t)]


class _Copy(ctypes.Structure):
    _fields_ = [("dst", ctypes.c_void_p), ("src", ctypes.c_void_p), ("size", ctypes.c_size_t)]


class _Component(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p), ("do_step", ctypes.c_void_p), ("ch", _Channel * len(KINDS)),
                ("copies", ctypes.POINTER(_Copy)), ("n_copies", ctypes.c_size_t)]


class _Column(ctypes.Structure):
    _fields_ = [("column", ctypes.c_size_t), ("src", ctypes.c_void_p), ("is_double", ctypes.c_int)]


class _Plan(ctypes.Structure):
    _fields_ = [("t0", ctypes.c_double), ("h", ctypes.c_double), ("gauss_seidel", ctypes.c_int),
                ("timed", ctypes.c_int), ("n_comp", ctypes.c_size_t), ("n_cols", ctypes.c_size_t),
                ("n_rec", ctypes.c_size_t), ("comps", ctypes.POINTER(_Component)),
                ("rec", ctypes.POINTER(_Column)), ("seconds", ctypes.POINTER(ctypes.c_double))]


class _Failure(ctypes.Structure):
    _fields_ = [("component", ctypes.c_int), ("call", ctypes.c_int), ("status", ctypes.c_int)]


def _compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


def _key(cc: str) -> str:
    real = Path(os.path.realpath(cc))
    st = real.stat()
    digest = hashlib.sha256(SOURCE.read_bytes())
    digest.update(f"\0{real}\0{st.st_size}\0{st.st_mtime_ns}\0{' '.join(FLAGS)}\0{platform.machine()}".encode())
    return digest.hexdigest()[:16]


def cache_folder() -> Path:
    from conedea.io import user_cache_folder

    return user_cache_folder("stepper")


def build(folder: Path | None = None) -> tuple[Path | None, str | None]:
    """The compiled ``stepper.c`` in ``folder`` (default :func:`cache_folder`), compiled if it is not
    there; returns ``(path, why_not)``."""
    cc = _compiler()
    if cc is None:
        return None, "no C compiler (cc or gcc)"
    folder = Path(folder) if folder is not None else cache_folder()
    path = folder / f"conedea_stepper-{_key(cc)}.so"
    if path.is_file():
        return path, None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        target = AtomicFile(path, None, "the master's C loop")
    except OSError as exc:  # an OutputError (one line) from AtomicFile, or the folder
        return None, str(exc)
    run = subprocess.run([cc, *FLAGS, "-o", str(target.temporary), str(SOURCE)], capture_output=True, text=True)
    if run.returncode != 0:
        target.discard()
        return None, f"compiling {SOURCE.name} failed: {run.stderr.strip()[-300:]}"
    try:
        return target.commit(), None
    except OSError as exc:
        return None, str(exc)


def _open(path: Path) -> tuple[ctypes.CDLL | None, str | None]:
    try:
        lib = ctypes.CDLL(str(path))  # CDLL: the call releases the GIL
        fn, has_tsc = lib.conedea_steps, lib.conedea_has_tsc
    except (OSError, AttributeError) as exc:  # not loadable (a noexec mount, a damaged file)
        return None, f"loading {path} failed: {exc}"
    fn.argtypes = [ctypes.POINTER(_Plan), ctypes.c_longlong, ctypes.c_longlong, ctypes.c_void_p, ctypes.c_double,
                   ctypes.POINTER(_Failure)]
    fn.restype = ctypes.c_longlong
    has_tsc.restype = ctypes.c_int
    return lib, None


@functools.lru_cache(maxsize=None)
def _load() -> tuple[ctypes.CDLL | None, str | None]:
    """The library from the cache; where the cache cannot be written or its file loaded, compiled
    into a temporary folder for this process instead (removed once loaded: the mapping stays)."""
    path, why = build()
    if path is not None:
        lib, why = _open(path)
        if lib is not None:
            return lib, None
    if _compiler() is None or why.startswith(f"compiling {SOURCE.name}"):
        return None, why
    with tempfile.TemporaryDirectory(prefix="conedea-stepper-") as tmp:
        path, again = build(Path(tmp))
        lib, again = _open(path) if path is not None else (None, again)
    if lib is not None:
        log.debug("the master's C loop compiled for this process only: %s", why)
        return lib, None
    return None, f"{why}; {again}"


CLOCKSOURCE = Path("/sys/devices/system/clocksource/clocksource0/current_clocksource")


@functools.lru_cache(maxsize=None)
def _kernel_uses_tsc() -> bool:
    try:
        return CLOCKSOURCE.read_text().strip() == "tsc"
    except OSError:
        return False


def timing_mode(lib) -> int:
    """How the C loop times the components' calls: 2, the time-stamp counter (x86, where the kernel's
    clock source is the TSC, so it is constant and synchronised across cores), else 1, CLOCK_MONOTONIC."""
    return 2 if lib.conedea_has_tsc() and _kernel_uses_tsc() else 1


def library() -> tuple[ctypes.CDLL | None, str | None]:
    """The loaded C loop, or None and why not (``CONEDEA_C_STEPPER=0``, no compiler, ...)."""
    if os.environ.get("CONEDEA_C_STEPPER", "").strip() == "0":
        return None, "CONEDEA_C_STEPPER=0"
    return _load()


def uncovered(comps, rec_str, nan_cols) -> str | None:
    """Why the C loop cannot run a plan (a String channel), or None."""
    for comp in comps:
        for kind in comp.channels:
            if kind not in KINDS:
                return f"component '{comp.name}' has a {kind} channel"
    if rec_str or nan_cols:
        return "a String column is recorded"
    return None


def _address(buf, index: int) -> int:
    """The address of element ``index`` of a ctypes array or a NumPy array."""
    if isinstance(buf, np.ndarray):
        return buf.ctypes.data + int(index) * buf.itemsize
    return ctypes.addressof(buf) + int(index) * ctypes.sizeof(buf._type_)


def _copies(scalar: list, vector: list) -> list[tuple[int, int, int]]:
    """The link copies of a component (signals.copy_plan's scalar and vector forms) as
    (target element, source element, size) addresses."""
    out = [(_address(dst, j), _address(src, i), ctypes.sizeof(dst._type_)) for dst, j, src, i in scalar]
    for src, si, dst, dj in vector:
        out += [(_address(dst, j), _address(src, i), dst.itemsize) for i, j in zip(si, dj)]
    return out


class CStepper:
    """A session's plan for ``conedea_steps``, built once from its components, their channels, link
    copies and recorded columns (:meth:`conedea.cosim.master.Session._bind`). The ctypes structures
    point into the channels' buffers and at the FMUs' functions: the components must outlive it."""

    def __init__(self, lib, plan: list[tuple], rec_fast: list[tuple], n_cols: int, t0: float, h: float,
                 gauss_seidel: bool):
        self._fn = lib.conedea_steps
        comps = (_Component * len(plan))()
        self._keep: list = [comps]
        for slot, (comp, scalar, vector, *_rest) in zip(comps, plan):
            dll = comp.fmu.dll
            slot.instance = comp._c
            slot.do_step = ctypes.cast(dll.fmi2DoStep, ctypes.c_void_p).value
            for index, kind in enumerate(KINDS):
                ch = comp.channels.get(kind)
                if ch is None:
                    continue
                c = slot.ch[index]
                c.set = ctypes.cast(getattr(dll, ch.set_name), ctypes.c_void_p).value
                c.get = ctypes.cast(getattr(dll, ch.get_name), ctypes.c_void_p).value
                c.in_vr, c.out_vr = ctypes.addressof(ch.in_vr), ctypes.addressof(ch.out_vr)
                c.in_buf, c.out_buf = ctypes.addressof(ch.in_buf), ctypes.addressof(ch.out_buf)
                c.n_in, c.n_out = ch.n_in, ch.n_out
            links = _copies(scalar, vector)
            copies = (_Copy * max(1, len(links)))(*links)
            self._keep.append(copies)
            slot.copies, slot.n_copies = ctypes.cast(copies, ctypes.POINTER(_Copy)), len(links)
        columns = [(j, _address(buf, i), int(buf._type_ is ctypes.c_double)) for j, buf, i in rec_fast]
        rec = (_Column * max(1, len(columns)))(*columns)
        self.seconds = (ctypes.c_double * len(plan))()
        self._plan = _Plan(float(t0), float(h), int(gauss_seidel), timing_mode(lib), len(plan), int(n_cols),
                           len(columns), ctypes.cast(comps, ctypes.POINTER(_Component)),
                           ctypes.cast(rec, ctypes.POINTER(_Column)),
                           ctypes.cast(self.seconds, ctypes.POINTER(ctypes.c_double)))
        self._keep.append(rec)
        self._failure = _Failure()
        self._n_cols = int(n_cols)

    def run(self, k: int, steps: int, block: np.ndarray, row: int) -> tuple[int, tuple[int, str, int] | None]:
        """Steps ``k .. k + steps - 1`` into ``block[row:]`` (C-contiguous float64 rows); returns the
        steps completed and, if a call failed, (component index, FMI function, status)."""
        # the C loop writes rows[row .. row + steps): checked here, not trusted (not an assert: python -O)
        if not (block.flags.c_contiguous and block.dtype == np.float64 and block.ndim == 2
                and block.shape[1] == self._n_cols and 0 <= row and steps >= 0 and row + steps <= block.shape[0]):
            raise ValueError(f"rows {row} .. {row + steps} do not fit the block {block.shape} {block.dtype}")
        fail = self._failure
        done = self._fn(ctypes.byref(self._plan), k, steps, block.ctypes.data + row * self._n_cols * 8, BUDGET,
                        ctypes.byref(fail))
        if fail.component < 0:
            return done, None
        return done, (fail.component, CALLS[fail.call], fail.status)

    def take_seconds(self, comps) -> None:
        """Add the wall time the C loop measured in each component's calls to ``comp.seconds``."""
        for i, comp in enumerate(comps):
            comp.seconds += self.seconds[i]
            self.seconds[i] = 0.0


def stepper_for(session) -> CStepper | None:
    """The C loop for a bound session, or None (then its Python loop runs; the reason is logged)."""
    why = uncovered(session._comps, session._rec_str, session._nan_cols)
    lib = None
    if why is None:
        lib, why = library()
    if lib is None:
        log.debug("the master's Python loop: %s", why)
        return None
    return CStepper(lib, session._plan, session._rec_fast, len(session.names), session.start_time,
                    session.step_size, session.gauss_seidel)


def c_loop(session, stepper: CStepper, block: np.ndarray, steps: int, progress, done: list[int]) -> None:
    """:meth:`Session.advance`'s steps in the C loop: blocks of at most ``session.chunk`` steps, ending
    where the Python loop keeps its rows (so the CSV and the sinks get the same blocks), or after
    :data:`BUDGET` seconds of work; between them the rows are kept and progress is reported. A failed
    call is handed to ``session._step_failed``, as the Python loop does. ``done[0]``: the rows done."""
    import time

    chunk, comps = session.chunk, session._comps
    filled, last_report = 0, time.perf_counter()
    try:
        while filled < steps:
            n, failure = stepper.run(session.k, min(chunk - filled % chunk, steps - filled), block, filled)
            session.k += n
            filled += n
            stepper.take_seconds(comps)
            session._current = comps[-1].name
            if failure is not None:
                index, function, status = failure
                session._current = comps[index].name
                session._step_failed(comps[index], function, status, session.time)
                return  # (it raises unless the component asked to terminate)
            if filled % chunk == 0:
                session._keep(block[filled - chunk:filled])
            if progress is not None and time.perf_counter() - last_report > 0.1:
                progress(filled / steps)
                last_report = time.perf_counter()
    finally:
        done[0] = filled
