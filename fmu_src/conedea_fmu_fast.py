"""The fast paths of every conedea FMU slave (the mix-in :class:`FastPaths` of
:class:`conedea_fmu_common.ConedeaSlave`): slot variables (:class:`ArraySlot`), the Real get/set
paths that read and write them by one NumPy indexing per array, and the functions of conedea's FMI
front in C (``system/conedea/cosim/fmi_front.c``): the slot table that answers fmi2GetReal and
fmi2SetReal without Python, and the compiled step that answers fmi2DoStep without Python
(:meth:`FastPaths.fast_step`, :mod:`conedea_plant.native`).

Bundled into each FMU next to the slave scripts (``resources/``), with :mod:`conedea_fmu_common`.
No physics here.

A slave with a compiled step keeps everything its Python step updates in arrays that the compiled
step updates too (the table of :class:`conedea_plant.native.PointerTable`), among them where the
next step begins (``_t_next``, slot 0 of ``_clock``), and re-registers the step (its hook
:meth:`FastPaths.arm_fast_step`) whenever those arrays may have moved: at the end of
``exitInitializationMode``, after a restored FMU state, after a Python step that moved them.
"""

from __future__ import annotations

import os
from pathlib import Path

import conedea_fmu_core  # noqa: F401  (first: it finds the site-packages of the build)

import numpy as np  # noqa: E402
from pythonfmu.enums import Fmi2Causality  # noqa: E402
from pythonfmu.variables import Real  # noqa: E402

#: ``CONEDEA_FMU_FAST=0`` in the environment of an instantiation turns its fast paths off (every
#: value through its own getter or setter, as pythonfmu does, and every step in Python): for comparisons
FAST_SWITCH = "CONEDEA_FMU_FAST"
#: fast get/set plans kept per instance (one per distinct list of value references a master uses)
PLAN_LIMIT = 256


class ArraySlot:
    """A float attribute kept in slot ``index`` of the instance's 1-D float64 array attribute
    ``array``: the variable's value lives at a fixed place in memory, which the fast get/set paths
    read and write in one go (NumPy indexing in Python; conedea's FMI front in C, see
    :meth:`FastPaths.fast_slots`)."""

    def __init__(self, array: str, index: int):
        self.array, self.index = array, int(index)

    def __get__(self, obj, cls=None):
        if obj is None:
            return self
        return float(getattr(obj, self.array)[self.index])

    def __set__(self, obj, value) -> None:
        getattr(obj, self.array)[self.index] = value


class FastPaths:
    """The fast paths of :class:`conedea_fmu_common.ConedeaSlave` (see the module docstring)."""

    #: where the next communication step begins [s]: slot 0 of the array ``_clock`` (a compiled
    #: step reads and advances it)
    _t_next = ArraySlot("_clock", 0)

    def arm_fast_step(self) -> None:
        """(Re)register the slave's compiled step with :meth:`fast_step`, or take it back where it
        cannot serve (the subclass's hook; none by default). Called at the end of
        ``exitInitializationMode`` and after a restored FMU state, during the FMI call."""

    def _front(self, name: str = "conedea_fmi_refuse"):
        """The function ``name`` of conedea's FMI front (conedea_fmi_refuse, conedea_fmi_fast), or
        None without the front (built without a C compiler, or in the builder)."""
        fronts = self.__dict__.setdefault("_front_fns", {})
        if name in fronts:
            return fronts[name]
        fn = None
        try:
            import ctypes

            path = Path(self.resources).parent / "binaries" / "linux64" / f"{type(self).__name__}.so"
            fn = getattr(ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW), name)
            fn.argtypes, fn.restype = {
                "conedea_fmi_refuse": ([ctypes.c_int], None),
                "conedea_fmi_fast": ([ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint),
                                      ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)], ctypes.c_int),
                "conedea_fmi_fast_step": ([ctypes.c_void_p, ctypes.c_void_p], ctypes.c_int),
            }[name]
        except (OSError, AttributeError, TypeError):
            fn = None
        fronts[name] = fn
        return fn

    def fast_slots(self) -> None:
        """Hand conedea's FMI front the places in memory of the slot variables while stepping (and
        take them back otherwise): fmi2GetReal of slot variables and fmi2SetReal of slot inputs are
        then answered in C, without Python. Called whenever the mode changes; the arrays must not be
        rebound while stepping (they are kept alive here as long as the front holds their places)."""
        fn = self._front("conedea_fmi_fast")
        if fn is None:
            return
        import ctypes

        rows = []
        if self._fast and self._mode == "step":
            for vr, (attr, index) in self._slots.items():
                array = getattr(self, attr)
                if not (isinstance(array, np.ndarray) and array.dtype == np.float64 and array.ndim == 1
                        and 0 <= index < array.shape[0]):
                    rows = []  # not a slot after all: no fast path for this instance
                    break
                settable = self.vars[vr].causality == Fmi2Causality.input
                rows.append((vr, array.ctypes.data + index * array.strides[0], int(settable), array))
        n = len(rows)
        vrs = (ctypes.c_uint * max(n, 1))(*[r[0] for r in rows])
        where = (ctypes.c_void_p * max(n, 1))(*[r[1] for r in rows])
        settable = (ctypes.c_int * max(n, 1))(*[r[2] for r in rows])
        ok = fn(n, vrs, where, settable) == 0
        self._fast_arrays = [r[3] for r in rows] if ok else []

    def fast_step(self, step=None, table=None) -> bool:
        """Hand the FMI front a compiled step (a cfunc of conedea_plant.native.STEP_SIGNATURE) and its
        PointerTable, while stepping with the fast paths on (during an FMI call); None takes it back."""
        fn = self._front("conedea_fmi_fast_step")
        held = fn is not None and step is not None and table is not None and self._fast and self._mode == "step"
        if fn is not None:
            held = fn(step.address if held else None, table.address if held else None) == 0 and held
        self._step_table = table if held else None  # its arrays stay alive while the front holds them
        return held


    # ---------------------------------------------------------------- fast Real get/set
    # pythonfmu calls get_real(vrs) / set_real(vrs, values) once per fmi2GetReal / fmi2SetReal. The
    # fast path reads or writes every variable with a slot (ArraySlot, real_input/real_output's
    # ``slot``) by one NumPy indexing per array, from a plan made once per list of value references;
    # the others through their getters and setters. It gives the same values as the per-variable
    # path (the same doubles, copied), which takes over for anything it does not plan: a bad or
    # repeated value reference, a variable that cannot be set now (refused there, with its message).
    def _plan(self, key: tuple, setting: str | None):
        """The plan of ``key`` (value references) for reading (``setting`` None) or writing in the
        phase ``setting``; None for the per-variable path."""
        acc = self._access()
        if not (acc[Real, setting] if setting else acc[Real]).issuperset(key) or len(set(key)) != len(key):
            return None
        table = acc["set" if setting else "get"]
        groups: dict[str, tuple[list, list]] = {}
        others = []
        for pos, vr in enumerate(key):
            slot = self._slots.get(vr)
            if slot is None:
                others.append((pos, table[vr]))
            else:
                groups.setdefault(slot[0], ([], []))
                groups[slot[0]][0].append(pos)
                groups[slot[0]][1].append(slot[1])
        if not others and len(groups) == 1:
            ((attr, (_, indices)),) = groups.items()
            plan = (attr, _index(indices), None)
        else:
            plan = (None, [(attr, np.array(p, dtype=np.intp), _index(i)) for attr, (p, i) in groups.items()], others)
        if len(self._plans) >= PLAN_LIMIT:
            self._plans.clear()
        self._plans[setting, key] = plan
        return plan

    def get_real(self, vrs):
        if not self._fast:
            return self._get(vrs, Real, float, 0.0)
        try:
            if self._dirty and self._mode == "init":
                self.refresh_initial_outputs()
            key = tuple(vrs)
            plan = self._plans.get((None, key)) or self._plan(key, None)
            if plan is None:
                return self._get(vrs, Real, float, 0.0)
            attr, index, others = plan
            if others is None:
                return getattr(self, attr)[index].tolist()
            out = np.empty(len(key))
            for attr, positions, index in index:
                out[positions] = getattr(self, attr)[index]
            for pos, getter in others:
                out[pos] = float(getter())
            return out.tolist()
        except Exception as exc:  # noqa: BLE001 (never fatal)
            self.refuse(f"{self.instance_name}: fmi2GetReal failed: {type(exc).__name__}: {exc}")
            return [0.0] * len(vrs)

    def set_real(self, vrs, values):
        if not self._fast:
            return self._set(vrs, values, Real)
        try:
            key = tuple(vrs)
            phase = "step" if self._mode in ("step", "terminated") else "init"
            plan = self._plans.get((phase, key)) or self._plan(key, phase)
            if plan is None:
                return self._set(vrs, values, Real)
            attr, index, others = plan
            if others is None:
                getattr(self, attr)[index] = values
            else:
                for attr, positions, index in index:
                    getattr(self, attr)[index] = [values[p] for p in positions]
                for pos, setter in others:
                    setter(values[pos])
            self._dirty = True  # the initial outputs are stale (see the class docstring)
        except Exception as exc:  # noqa: BLE001 (never fatal)
            self.refuse(f"{self.instance_name}: fmi2SetReal failed: {type(exc).__name__}: {exc}")


def _index(indices: list[int]):
    """A slice for consecutive ascending indices, else an index array."""
    first = indices[0]
    if indices == list(range(first, first + len(indices))):
        return slice(first, first + len(indices))
    return np.array(indices, dtype=np.intp)
