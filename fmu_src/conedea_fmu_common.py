"""What every conedea FMU slave shares: the base class with the FMI 2.0 life cycle and call
discipline (:class:`ConedeaSlave`), the variable declarations of the DEA, radiator and speaker, and
the drivers' base class.

Bundled into each FMU next to the slave script (``resources/``), with :mod:`conedea_fmu_core`
(which physics core to import). No physics here.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

from conedea_fmu_core import CONFIG, CORE, core_hash, load_core, read_config, submodule  # noqa: F401

import numpy as np  # noqa: E402  (after conedea_fmu_core: it finds the site-packages)
from pythonfmu import Fmi2Slave  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String  # noqa: E402

#: see ConedeaSlave.__init_subclass__
_LOADER_REFERENCES: list = []


class ConedeaSlave(Fmi2Slave):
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
        self._t0 = self._t_next = 0.0  # the start time, where the next step begins
        self._xml_extra: dict[str, dict[str, str]] = {}  # name -> min/max/nominal of its <Real>
        self._enumerations: dict[str, tuple[str, list]] = {}  # name -> (type, items)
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

    def real_input(self, name: str, getter, setter, description: str):
        self.register_variable(Real(name, causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous,
                                    description=description, getter=getter, setter=setter))

    def real_output(self, name: str, getter, description: str, initial=Fmi2Initial.calculated):
        self.register_variable(Real(name, causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous, initial=initial,
                                    description=description, getter=getter))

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

    def _front(self):
        try:
            return self.__dict__["_front_fn"]
        except KeyError:
            pass
        fn = None
        try:
            import ctypes
            import os

            path = Path(self.resources).parent / "binaries" / "linux64" / f"{type(self).__name__}.so"
            fn = ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW).conedea_fmi_refuse
            fn.argtypes, fn.restype = [ctypes.c_int], None
        except (OSError, AttributeError, TypeError):  # no front (built without a C compiler, or the builder)
            fn = None
        self._front_fn = fn
        return fn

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

    def _set_problem(self, vrs, kind) -> str:
        for vr in vrs:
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
                            f"{self._set_problem(vrs, kind)}")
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

    def get_real(self, vrs):
        return self._get(vrs, Real, float, 0.0)

    def get_integer(self, vrs):
        return self._get(vrs, Integer, int, 0)

    def get_boolean(self, vrs):
        return self._get(vrs, Boolean, bool, False)

    def get_string(self, vrs):
        return self._get(vrs, String, str, "")

    def set_real(self, vrs, values):
        self._set(vrs, values, Real)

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


# ---------------------------------------------------------------------------- shared declarations
# The DEA dynamics, the radiator and the fused speaker declare the same variables: each declaration
# exists once, here.

def core_dir(core) -> Path:
    """The folder of the core in use (importlib.resources would name the package, which may be
    another copy when the bundled one runs under an alias)."""
    return Path(core.__file__).resolve().parent


def table1(core) -> dict:
    """Table 1 (the default parameter set) as read by the core in use."""
    import tomllib

    parameters = submodule(core, "parameters")
    data = tomllib.loads((core_dir(core) / "data" / "table1.toml").read_text(encoding="utf-8"))
    return parameters.parameters_from_mapping(data, source="Table 1").as_dict()


def declare_plant_parameters(slave: ConedeaSlave, names=None) -> list:
    """The parameters of the parameter set (every entry but ``n``, fixed at build time, or those in
    ``names``) with the spec's unit, description and bound and the Table 1 start; returns the specs."""
    parameters = submodule(slave.core, "parameters")
    start = table1(slave.core)
    specs = [s for s in parameters.SPECS if s.name != "n" and (s.name in names if names is not None else s.fmu)]
    for spec in specs:
        value = float(start[spec.name])
        slave.parameter(spec.name, value, f"{spec.description} ({spec.bound})", spec.unit)
        slave.limits(spec.name, minimum=bound_minimum(spec.bound), nominal=abs(value) if value else None)
    return specs


def bound_minimum(bound: str) -> float | None:
    """The lower limit in a bound's text (``"t0 > 0"``, ``">= 1"``, ``"0 < r_i < r_o"``), or None.
    FMI's ``min`` is inclusive: a strict bound gives its limit too."""
    import re

    number = r"(-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)"
    match = re.search(r">=?\s*" + number + r"\s*$", bound) or re.match(r"^\s*" + number + r"\s*<", bound)
    return float(match.group(1)) if match else None


def method_codes(core) -> dict[str, int]:
    """The integrators by name with the FMU's fixed code of each (``integrator.METHOD_CODES``)."""
    return dict(submodule(core, "integrator").METHOD_CODES)


def declare_integrator_parameters(slave: ConedeaSlave) -> None:
    """``method`` (the fixed code of an integrator, ``integrator.METHOD_CODES``), ``rtol``, ``h_max``."""
    codes = method_codes(slave.core)
    slave.method = codes["esdirk3"]
    ordered = sorted(codes.items(), key=lambda x: x[1])
    slave.register_variable(Integer(
        "method", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
        description="integrator: " + ", ".join(f"{c} = {m}" for m, c in ordered),
        getter=lambda: slave.method, setter=lambda v: slave._assign("method", int(v))))
    slave.enumeration("method", "IntegratorMethod", [(m, c, f"the {m} integrator") for m, c in ordered])
    slave.parameter("rtol", 1e-4, "relative tolerance of the integrator (1e-14 .. 0.1)", "1")
    slave.limits("rtol", minimum=1e-14, maximum=0.1, nominal=1e-4)
    slave.parameter("h_max", 1e-3, "largest internal step of the integrator", "s")
    slave.limits("h_max", minimum=0.0, nominal=1e-3)


def declare_disc_radiation(slave: ConedeaSlave) -> None:
    """The Boolean parameter ``disc_radiation`` of the radiator (off by default)."""
    slave.disc_radiation = False
    slave.register_variable(Boolean(
        "disc_radiation", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
        description="add the rigid disc's own radiation (off by default: Eq. 11 sums the membrane only)",
        getter=lambda: slave.disc_radiation, setter=lambda v: setattr(slave, "disc_radiation", bool(v))))


def declare_receptor_angle(slave: ConedeaSlave) -> None:
    """The parameter ``theta`` [deg] of a radiator: the receptor's angle from the axis (0, on the axis,
    by default; issue 15 directivity)."""
    slave.parameter("theta", 0.0, "receptor angle from the axis, 0 <= theta <= 90 (0: on the axis at h_r; "
                    "off the axis without disc radiation)", "deg")


def receptor_angle_problems(slave: ConedeaSlave, off_axis: bool = True) -> list[str]:
    """Bounds of ``theta``; ``off_axis`` False: a block that computes the on-axis pressure only."""
    theta = float(slave.theta)
    if not (math.isfinite(theta) and 0.0 <= theta <= 90.0):
        return [f"theta = {theta:g} deg violates 0 <= theta <= 90"]
    if theta != 0.0 and not off_axis:
        return [f"theta = {theta:g} deg: this FMU computes the on-axis pressure only (theta = 0); "
                "the radiator FMU has the receptor angle"]
    if theta != 0.0 and slave.disc_radiation:
        return [f"theta = {theta:g} deg with disc_radiation: the disc's radiation is on the axis only"]
    return []


def declare_plant_inputs(slave: ConedeaSlave) -> None:
    """The inputs ``V`` [V] and ``F_ext`` [N] (attributes of the same names)."""
    slave.V = 0.0
    slave.F_ext = 0.0
    slave.real_input("V", lambda: slave.V, lambda v: setattr(slave, "V", v), "voltage across the DEA [V]")
    slave.real_input("F_ext", lambda: slave.F_ext, lambda v: setattr(slave, "F_ext", v),
                     "external axial force on the disc, > 0 away from the listener [N]")


def declare_plant_outputs(slave: ConedeaSlave, n: int) -> None:
    """The outputs of the DEA, generated from the core's ``layout.OUTPUTS`` table: every one reads
    ``slave._y`` (the FMU's output array of that layout), a zero array until initialisation."""
    layout = submodule(slave.core, "layout")
    slave._y = np.zeros(layout.output_size(n, charge=True))
    y = lambda i: (lambda: slave._y[i])  # noqa: E731  (the getter reads the current array)
    for name, index, description in layout.fmu_outputs(n):
        slave.real_output(name, y(index), description)


def declare_radiator_inputs(slave: ConedeaSlave, n: int) -> None:
    """The radiator's inputs (the DEA outputs it needs, ``layout.RADIATOR_INPUTS``) in one plain list
    ``slave._u`` (cheap to set one by one), in the order of ``layout.radiator_inputs``."""
    layout = submodule(slave.core, "layout")
    rows = layout.radiator_inputs(n)
    slave._u = [0.0] * len(rows)
    slave._u_names = [name for name, _ in rows]
    for i, (name, description) in enumerate(rows):
        slave.real_input(name, lambda i=i: slave._u[i], lambda v, i=i: slave._u.__setitem__(i, v),
                         description)


class BreakdownMonitor:
    """The breakdown margin of a plant slave (issue 15 item 4): its parameter ``E_b`` [V/m] (0: no
    check, declared from the parameter spec) and the output ``E_peak`` [V/m], the largest element
    field ``V lambda_1 lambda_2 / t0`` at the two ends of the last communication step (internal steps
    are not sampled); the first step whose field reaches ``E_b`` logs a warning, once (the step is kept).
    """

    def __init__(self, slave: ConedeaSlave):
        self.slave = slave
        self.specs = declare_plant_parameters(slave, ("E_b",))
        self.E_peak, self._end, self._warned = 0.0, 0.0, False
        slave.real_output("E_peak", lambda: self.E_peak,
                          "largest element field V lambda1 lambda2 / t0 at the ends of the last step [V/m]")

    def start(self, model, q, V: float) -> None:
        self.E_peak = self._end = float(max(model.element_fields(q, V)))

    def update(self, model, q, V: float, current_time: float) -> None:
        start, self._end = self._end, float(max(model.element_fields(q, V)))
        self.E_peak = max(start, self._end)
        E_b = model.params.E_b
        if E_b > 0.0 and self.E_peak >= E_b and not self._warned:
            self._warned = True
            self.slave.log(f"{self.slave.instance_name}: the field {self.E_peak / 1e6:.4g} kV/mm reaches the "
                           f"dielectric strength E_b = {E_b / 1e6:.4g} kV/mm in the step from t = "
                           f"{current_time:.9g} s (breakdown; warned once)", Fmi2Status.warning)

    def snapshot(self) -> tuple:
        return self.E_peak, self._end, self._warned

    def restore(self, state: tuple) -> None:
        self.E_peak, self._end, self._warned = state


def declare_pressure_output(slave: ConedeaSlave) -> None:
    slave.p = 0.0
    slave.real_output("p", lambda: slave.p, "on-axis sound pressure at h_r [Pa]", initial=Fmi2Initial.exact)


def plant_setup(slave: ConedeaSlave, specs, n: int):
    """The parameter set, the integrator method's name and the initial static equilibrium from the
    slave's parameters and inputs; raises the core's ParameterError (or another ConedeaError)."""
    core = slave.core
    parameters = submodule(core, "parameters")
    integrator = submodule(core, "integrator")
    statics = submodule(core, "statics")
    values = {s.name: float(getattr(slave, s.name)) for s in specs}
    values["n"] = n
    params = parameters.parameters_from_mapping(values, source=f"the parameters of {slave.instance_name}")
    codes = sorted(method_codes(core).items(), key=lambda x: x[1])
    by_code = {c: m for m, c in codes}
    if int(slave.method) not in by_code:
        raise parameters.ParameterError(
            f"method = {slave.method} is not one of " + ", ".join(f"{c} ({m})" for m, c in codes))
    bad = slave.non_finite_inputs((("V", slave.V), ("F_ext", slave.F_ext)))
    if bad:
        raise parameters.ParameterError(f"input {bad} at initialisation is not finite")
    model = core.ConeDEA(params)
    eq = statics.equilibrium(model, float(slave.V), float(slave.F_ext))
    integ = integrator.DeaIntegrator(model, eq.q, rtol=float(slave.rtol), h_max=float(slave.h_max),
                                     method=by_code[int(slave.method)], t0=slave._t)
    integ.state.a[:] = integ.acceleration(eq.q, np.zeros(model.N), slave.V, slave.F_ext)
    return model, integ


def radiator_problems(slave: ConedeaSlave, specs) -> list[str]:
    """Bounds of the radiator's parameters (``h_r``, ``rho0``, ``c0``, ``r_i``)."""
    problems = []
    for spec in specs:
        x = float(getattr(slave, spec.name))
        if not (math.isfinite(x) and spec.check(x)):
            problems.append(f"{spec.name} = {x:g} {spec.unit} violates {spec.bound}")
    return problems


def radiator_failure(slave: ConedeaSlave, code: int, current_time: float, step_size: float,
                     last_time: float) -> bool:
    """Log the radiator's failure ``code`` (``conedea_plant.streaming``) and discard the step."""
    streaming = submodule(slave.core, "streaming")
    if code == streaming.BEYOND_HISTORY:
        return slave.error(f"{slave.instance_name}: the communication step {step_size:.6g} s is longer "
                           f"than the shortest sound delay (about h_r/c0 = {slave.h_r / slave.c0:.6g} s); "
                           "the pressure at its end is not known yet; step discarded")
    if code == streaming.NOT_AFTER_LAST:
        return slave.error(f"{slave.instance_name}: communication point t = {current_time:.9g} s is not "
                           f"after the last sample (t = {last_time:.9g} s); to go back, "
                           "restore a saved FMU state; step discarded")
    return slave.error(f"{slave.instance_name}: non-finite distance or contribution at t = {current_time:.9g} s")


RADIATOR_PARAMETERS = ("h_r", "rho0", "c0", "r_i")

__all__ = ["Boolean", "BreakdownMonitor", "ConedeaSlave", "Fmi2Causality", "Fmi2Initial", "Fmi2Status",
           "Fmi2Variability", "Integer", "RADIATOR_PARAMETERS", "Real", "String", "core_hash",
           "declare_disc_radiation", "declare_integrator_parameters", "declare_plant_inputs",
           "declare_receptor_angle", "receptor_angle_problems",
           "declare_plant_outputs", "declare_plant_parameters", "declare_pressure_output",
           "declare_radiator_inputs", "load_core", "method_codes", "plant_setup", "radiator_failure", "radiator_problems", "read_config",
           "submodule", "table1"]

