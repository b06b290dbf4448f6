"""What every conedea FMU slave shares: the base class with the FMI 2.0 life cycle and call
discipline (:class:`ConedeaSlave`), the variable declarations of the DEA, radiator and speaker, and
the drivers' base class.

Bundled into each FMU next to the slave script (``resources/``), with :mod:`conedea_fmu_core`
(which physics core to import). No physics here.
"""

from __future__ import annotations

import math
import os
import sys
from xml.etree.ElementTree import Element, SubElement

from conedea_fmu_core import CONFIG, CORE, core_hash, load_core, read_config, submodule  # noqa: F401

import numpy as np  # noqa: E402  (after conedea_fmu_core: it finds the site-packages)
from pythonfmu import Fmi2Slave  # noqa: E402

from conedea_fmu_fast import FAST_SWITCH, PLAN_LIMIT, ArraySlot, FastPaths  # noqa: E402,F401
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String  # noqa: E402

#: see ConedeaSlave.__init_subclass__
_LOADER_REFERENCES: list = []


class ConedeaSlave(FastPaths, Fmi2Slave):
    """What every conedea slave shares: variable registration, logging, the failure state, and the
    FMI 2.0 initialisation done right.

    Initialisation: standard masters (libcosim, Ecos, OMSimulator) enter initialisation mode, read the
    outputs listed under ``InitialUnknowns``, set the connected inputs, and only then call
    ``exitInitializationMode``. So a slave's outputs must be true in initialisation mode: every
    parameter and input setter marks the slave *dirty*, and the first output read in initialisation
    mode after a change calls :meth:`compute_initial_outputs` (the subclass's hook: the outputs at
    ``t0`` from the parameters and inputs set so far). ``exitInitializationMode`` does the same if
    anything changed since, then :meth:`start` (the hook that prepares stepping). A failure in
    ``compute_initial_outputs`` is logged; it is cleared when a later change succeeds.

    ModelStructure (written by :meth:`to_xml`): every output's ``dependencies`` come from
    :meth:`output_dependencies` (default: none, no direct feed-through), every calculated output is
    an initial unknown with the knowns of :meth:`initial_dependencies` (default: every input and
    parameter).
    """

    def __init_subclass__(cls, **kwargs):
        # pythonfmu 0.7's loader (findClass in PySlaveInstance.cpp) executes the slave script once
        # more at every instantiation and then releases a reference to the script module's globals
        # that it never took: freed, the next instance failed ("module has no attribute ...").
        # Each execution defines the slave class again: take one reference here for each.
        super().__init_subclass__(**kwargs)
        module = sys.modules.get(cls.__module__)
        if module is not None:
            _LOADER_REFERENCES.append(vars(module))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.config = read_config(self.resources)
        self.core, self.core_origin = load_core(self.resources)
        self.author = "conedea developers"
        self.license = "MIT"
        self.version = self.config["core_version"]
        self.failed: str | None = None
        self._mode = "instantiated"  # -> "init" (enterInitializationMode) -> "step" (exit...)
        self._dirty = True  # the initial outputs are to be computed again
        self._clock = np.zeros(1)  # _t_next (FastPaths): where the next step begins
        self._t0 = self._t_next = 0.0  # the start time, where the next step begins
        self._xml_extra: dict[str, dict[str, str]] = {}  # name -> min/max/nominal of its <Real>
        self._enumerations: dict[str, tuple[str, list]] = {}  # name -> (type, items)
        #: Real variables whose value is a slot of an array attribute: value reference -> (attribute,
        #: index); the fast get/set paths (see fast_slots) read and write them without getters
        self._slots: dict[int, tuple[str, int]] = {}
        self._fast = os.environ.get(FAST_SWITCH, "1") != "0"
        self._plans: dict = {}
        # 50 kHz: a whole number of nanoseconds (libcosim's clock); a master may choose any step
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.1, tolerance=1e-4,
                                                    step_size=2e-5)
        self.log(f"{self.instance_name}: physics core {self.version} from {self.core_origin}")

    # ---------------------------------------------------------------- life cycle
    def compute_initial_outputs(self) -> None:
        """The outputs at ``t0`` from the parameters and inputs set so far (raise the core's
        ConedeaError or a ValueError for bad values)."""

    def start(self) -> None:
        """Prepare stepping, after a successful :meth:`compute_initial_outputs`."""

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = self._t_next = float(start_time)
        self._dirty = True

    def enter_initialization_mode(self):
        self._mode = "init"
        self._dirty = True
        self.fast_slots()

    def refresh_initial_outputs(self) -> None:
        """:meth:`compute_initial_outputs` if a parameter or input changed since the last call."""
        if not self._dirty:
            return
        self._dirty = False
        try:
            self.compute_initial_outputs()
            self.failed = None
        except self.core.ConedeaError as exc:
            self.fail(f"{self.instance_name}: initialisation failed: {exc}")
        except Exception as exc:  # noqa: BLE001 (a bug: logged, never fatal)
            self.fail(f"{self.instance_name}: initialisation failed: {type(exc).__name__}: {exc}")

    def exit_initialization_mode(self):
        self.refresh_initial_outputs()
        self._mode = "step"
        if self.failed is None:
            try:
                self.start()
            except self.core.ConedeaError as exc:
                self.fail(f"{self.instance_name}: initialisation failed: {exc}")
            except Exception as exc:  # noqa: BLE001 (a bug: logged, never fatal)
                self.fail(f"{self.instance_name}: initialisation failed: {type(exc).__name__}: {exc}")
        self.fast_slots()
        self.arm_fast_step()

    def changed(self) -> None:
        """A parameter or an input was set: the initial outputs are stale."""
        self._dirty = True

    # ---------------------------------------------------------------- model structure
    def output_dependencies(self, name: str) -> list[str]:
        """The inputs the output ``name`` depends on directly (FMI 2.0 ``Outputs``): none by default."""
        return []

    def initial_dependencies(self, name: str) -> list[str]:
        """The knowns the initial unknown ``name`` depends on: every input and parameter by default."""
        return [v.name for v in self.vars.values()
                if v.causality in (Fmi2Causality.input, Fmi2Causality.parameter)]

    def limits(self, name: str, minimum=None, maximum=None, nominal=None) -> None:
        """``min``/``max``/``nominal`` of the Real variable ``name`` in the model description."""
        extra = self._xml_extra.setdefault(name, {})
        for key, value in (("min", minimum), ("max", maximum), ("nominal", nominal)):
            if value is not None:
                extra[key] = repr(float(value))

    def enumeration(self, name: str, type_name: str, items) -> None:
        """Declare the Integer variable ``name`` as an enumeration of ``(item, value, description)``."""
        self._enumerations[name] = (type_name, list(items))

    def _declare_types(self, root) -> None:
        types = {}
        for sv in root.find("ModelVariables"):
            name = sv.get("name")
            if name in self._xml_extra:
                sv[0].attrib.update(self._xml_extra[name])
            if name in self._enumerations:
                type_name, items = self._enumerations[name]
                old = sv[0]
                sv.remove(old)
                SubElement(sv, "Enumeration", {"declaredType": type_name,
                                               **({"start": old.get("start")} if old.get("start") else {})})
                types[type_name] = items
        if types:
            definitions = Element("TypeDefinitions")
            for type_name, items in types.items():
                enum = SubElement(SubElement(definitions, "SimpleType", name=type_name), "Enumeration")
                for item, value, text in items:
                    SubElement(enum, "Item", name=item, value=str(value), description=text)
            root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)

    def to_xml(self, model_options=dict()):  # noqa: B006 (pythonfmu's signature)
        root = super().to_xml(model_options)
        self._declare_types(root)
        structure = root.find("ModelStructure")
        names = [v.name for v in self.vars.values()]
        index = {name: i + 1 for i, name in enumerate(names)}

        def deps(listed):
            return " ".join(str(i) for i in sorted(index[n] for n in listed))

        outputs = structure.find("Outputs")
        for unknown in (outputs if outputs is not None else []):
            listed = deps(self.output_dependencies(names[int(unknown.get("index")) - 1]))
            unknown.set("dependencies", listed)
            if listed:
                unknown.set("dependenciesKind", " ".join("dependent" for _ in listed.split()))
        calculated = [v for v in self.vars.values() if v.causality == Fmi2Causality.output
                      and v.initial in (Fmi2Initial.calculated, Fmi2Initial.approx)]
        if calculated:
            unknowns = SubElement(structure, "InitialUnknowns")
            for v in calculated:
                listed = deps(self.initial_dependencies(v.name))
                attrib = {"index": str(index[v.name]), "dependencies": listed}
                if listed:
                    attrib["dependenciesKind"] = " ".join("dependent" for _ in listed.split())
                SubElement(unknowns, "Unknown", attrib)
        return root

    # ---------------------------------------------------------------- variables
    def parameter(self, name: str, start, description: str, unit: str | None = None,
                  kind=Real, variability=Fmi2Variability.fixed):
        setattr(self, name, start)
        var = kind(name, causality=Fmi2Causality.parameter, variability=variability,
                   description=f"{description}" + (f" [{unit}]" if unit else ""),
                   getter=lambda: getattr(self, name), setter=lambda v: self._assign(name, v))
        self.register_variable(var)
        return var

    def _assign(self, name: str, value) -> None:
        setattr(self, name, value)
        self._dirty = True

    def real_input(self, name: str, getter, setter, description: str, slot: tuple[str, int] | None = None):
        """A continuous Real input; ``slot`` ``(array attribute, index)``: its value lives there (the
        getter and setter must read and write that slot, see :meth:`fast_slots`)."""
        var = Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                   description=description, getter=getter, setter=setter)
        self.register_variable(var)
        if slot is not None:
            self._slots[var.value_reference] = (slot[0], int(slot[1]))

    def real_output(self, name: str, getter, description: str, initial=Fmi2Initial.calculated,
                    slot: tuple[str, int] | None = None):
        """A continuous Real output; ``slot`` as for :meth:`real_input` (the getter reads it)."""
        var = Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                   initial=initial, description=description, getter=getter)
        self.register_variable(var)
        if slot is not None:
            self._slots[var.value_reference] = (slot[0], int(slot[1]))

    def constant_elements(self, n: int):
        """The number of elements of this build, a constant."""
        self.register_variable(Integer("n", causality=Fmi2Causality.local,
                                       variability=Fmi2Variability.constant, initial=Fmi2Initial.exact,
                                       description="number of membrane elements (fixed at build time)",
                                       getter=lambda: n))

    # ---------------------------------------------------------------- call discipline
    # Every FMI callback catches its own errors: pythonfmu turns an escaping exception into fmi2Fatal
    # and drops the instance's Python object. A refused call logs why and, through conedea's FMI
    # front (conedea.cosim.fmu_binary), answers fmi2Error; the instance stays usable.
    def refuse(self, message: str, status=Fmi2Status.error) -> bool:
        """Refuse the FMI call under way with ``status`` and the log ``message``; returns False."""
        self.log(message, status)
        front = self._front()
        if front is not None:
            front(int(status))
        return False

    def _access(self):
        """Per type: the accessors by value reference and the references that may be set now."""
        try:
            return self.__dict__["_acc"]
        except KeyError:
            pass
        acc = {"get": {vr: v.getter for vr, v in self.vars.items()},
               "set": {vr: v.setter for vr, v in self.vars.items()}}
        for kind in (Real, Integer, Boolean, String):
            mine = [(vr, v) for vr, v in self.vars.items() if isinstance(v, kind) and v.setter is not None
                    and v.variability != Fmi2Variability.constant
                    and v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)]
            acc[kind, "init"] = frozenset(vr for vr, _ in mine)
            acc[kind, "step"] = frozenset(vr for vr, v in mine if v.causality == Fmi2Causality.input
                                          or v.variability == Fmi2Variability.tunable)
            acc[kind] = frozenset(vr for vr, v in self.vars.items() if isinstance(v, kind))
        self._acc = acc
        return acc

    def _set_problem(self, vrs, kind, allowed) -> str:
        for vr in vrs:
            if vr in allowed:
                continue
            var = self.vars.get(vr)
            if var is None:
                return f"no variable has the value reference {vr}"
            if not isinstance(var, kind):
                return f"{var.name} is a {type(var).__name__}, not a {kind.__name__}"
            if var.variability == Fmi2Variability.constant:
                return f"{var.name} is a constant"
            if var.causality not in (Fmi2Causality.parameter, Fmi2Causality.input) or var.setter is None:
                return f"{var.name} is an {var.causality.name}: only parameters and inputs are set"
            if self._mode in ("step", "terminated"):
                return (f"{var.name} is a fixed parameter: it cannot change after initialisation "
                        f"(it stays {var.getter()!r})")
        return "a variable cannot be set now"

    def _set(self, vrs, values, kind) -> None:
        try:
            acc = self._access()
            allowed = acc[kind, "step" if self._mode in ("step", "terminated") else "init"]
            if not allowed.issuperset(vrs):
                self.refuse(f"{self.instance_name}: fmi2Set{kind.__name__} refused, nothing set: "
                            f"{self._set_problem(vrs, kind, allowed)}")
                return
            setters = acc["set"]
            for vr, value in zip(vrs, values):
                setters[vr](value)
            self._dirty = True  # the initial outputs are stale (see the class docstring)
        except Exception as exc:  # noqa: BLE001 (never fatal)
            self.refuse(f"{self.instance_name}: fmi2Set{kind.__name__} failed: {type(exc).__name__}: {exc}")

    def _get(self, vrs, kind, convert, zero):
        try:
            if self._dirty and self._mode == "init":
                self.refresh_initial_outputs()
            acc = self._access()
            if not acc[kind].issuperset(vrs):
                bad = next(vr for vr in vrs if vr not in acc[kind])
                self.refuse(f"{self.instance_name}: fmi2Get{kind.__name__} refused: no {kind.__name__} "
                            f"variable has the value reference {bad}")
                return [zero] * len(vrs)
            getters = acc["get"]
            return [convert(getters[vr]()) for vr in vrs]
        except Exception as exc:  # noqa: BLE001 (never fatal)
            self.refuse(f"{self.instance_name}: fmi2Get{kind.__name__} failed: {type(exc).__name__}: {exc}")
            return [zero] * len(vrs)

    def get_integer(self, vrs):
        return self._get(vrs, Integer, int, 0)

    def get_boolean(self, vrs):
        return self._get(vrs, Boolean, bool, False)

    def get_string(self, vrs):
        return self._get(vrs, String, str, "")

    def set_integer(self, vrs, values):
        self._set(vrs, values, Integer)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, Boolean)

    def set_string(self, vrs, values):
        self._set(vrs, values, String)

    # ---------------------------------------------------------------- stepping and FMU state
    def step(self, current_time: float, step_size: float) -> bool:
        """One communication step, after :meth:`do_step`'s checks (the subclass's hook); False
        discards it (log why first)."""
        raise NotImplementedError

    def _step_problem(self, t, h) -> str | None:
        if self._mode != "step":
            return "the instance is not in its stepping mode (fmi2ExitInitializationMode first)"
        if not (math.isfinite(h) and h > 0.0):
            return f"the communication step {h!r} s must be finite and > 0"
        if not (math.isfinite(t) and abs(t - self._t_next) <= 1e-3 * h + 1e-12 * abs(t)):
            return (f"the communication point t = {t!r} s is not where the last step ended "
                    f"(t = {self._t_next!r} s); to repeat or go back, restore a saved FMU state")
        return None

    def do_step(self, current_time, step_size):
        try:
            # the usual call passes this one test; any other goes through _step_problem's checks
            if not (self._mode == "step" and 0.0 < step_size < math.inf and -math.inf < current_time < math.inf
                    and abs(current_time - self._t_next) <= 1e-3 * step_size + 1e-12 * abs(current_time)):
                problem = self._step_problem(current_time, step_size)
                if problem is not None:
                    return self.refuse(f"{self.instance_name}: doStep refused: {problem}")
            if self.failed is not None:
                return self.refuse_step()
            if self.step(current_time, step_size):
                self._t_next = current_time + step_size
                return True
            return False
        except Exception as exc:  # noqa: BLE001 (never fatal)
            return self.refuse(f"{self.instance_name}: doStep at t = {current_time!r} s failed: "
                               f"{type(exc).__name__}: {exc}")

    def terminate(self):
        self._mode = "terminated"
        self.fast_slots()
        self.fast_step()

    def save_state(self):
        """The subclass's part of an FMU state (copies)."""
        return None

    def restore_state(self, state) -> None:
        """Restore what :meth:`save_state` returned."""

    def _get_fmu_state(self):
        try:
            return {"owner": id(self), "base": (self._mode, self._dirty, self._t0, self._t_next, self.failed),
                    "slave": self.save_state()}
        except Exception as exc:  # noqa: BLE001 (never fatal)
            self.refuse(f"{self.instance_name}: fmi2GetFMUstate failed: {type(exc).__name__}: {exc}")
            return {"owner": None}

    def _set_fmu_state(self, state):
        try:
            if not isinstance(state, dict) or state.get("owner") != id(self):
                self.refuse(f"{self.instance_name}: fmi2SetFMUstate refused: not a state of this "
                            "instance; nothing changed")
                return
            self.restore_state(state["slave"])
            self._mode, self._dirty, self._t0, self._t_next, self.failed = state["base"]
            self.fast_slots()
            self.arm_fast_step()
        except Exception as exc:  # noqa: BLE001 (never fatal)
            self.refuse(f"{self.instance_name}: fmi2SetFMUstate failed: {type(exc).__name__}: {exc}")

    # canSerializeFMUstate is false; conedea's FMI front answers fmi2Error before these run. Without
    # it they give an empty state that fmi2SetFMUstate refuses (pythonfmu: an exception is fatal).
    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return b""

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        return {"owner": None}

    # ---------------------------------------------------------------- errors
    def error(self, message: str, status=Fmi2Status.error) -> bool:
        """A step the physics cannot take: log ``message``; returns False (fmi2Discard)."""
        self.log(message, status)
        return False

    def fail(self, message: str) -> None:
        """A failure in initialisation: logged now; every later do_step is discarded with it."""
        self.failed = message
        self.log(message, Fmi2Status.error)

    def refuse_step(self) -> bool:
        return self.error(f"{self.instance_name}: cannot step: {self.failed}")

    def non_finite_inputs(self, names_values) -> str | None:
        bad = [f"{name} = {value}" for name, value in names_values if not math.isfinite(value)]
        return ", ".join(bad) if bad else None


__all__ = ["ArraySlot", "Boolean", "ConedeaSlave", "Fmi2Causality", "Fmi2Initial", "Fmi2Status",
           "Fmi2Variability", "Integer", "Real", "String", "core_hash", "load_core", "read_config",
           "submodule"]
