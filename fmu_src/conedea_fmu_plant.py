"""The variable declarations and set-up shared by the DEA dynamics, radiator and fused speaker slaves:
each declaration exists once, here (bundled into each FMU next to the slave scripts, with
:mod:`conedea_fmu_common`, the slaves' base class).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from conedea_fmu_common import (ArraySlot, Boolean, ConedeaSlave, Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability,
                                Integer, submodule)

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


def declare_air_loading(slave: ConedeaSlave) -> None:
    """The Boolean parameter ``air_loading`` of a plant slave (off by default): the air's added mass
    about the initial equilibrium in the mass matrix (``conedea_plant.air_time``)."""
    slave.air_loading = False
    slave.register_variable(Boolean(
        "air_loading", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
        description="add the air's added mass on the membrane and disc (the low-frequency limit of the "
                    "radiation impedance, taken at the initial equilibrium; off by default, as in the paper)",
        getter=lambda: slave.air_loading, setter=lambda v: setattr(slave, "air_loading", bool(v))))


def declare_receptor_angle(slave: ConedeaSlave) -> None:
    """The parameter ``theta`` [deg] of a radiator: the receptor's angle from the axis (0, on the axis,
    by default; issue 15 directivity)."""
    slave.parameter("theta", 0.0, "receptor angle from the axis, 0 <= theta <= 90 (0: on the axis at h_r)", "deg")


def receptor_angle_problems(slave: ConedeaSlave) -> list[str]:
    """Bounds of ``theta``."""
    theta = float(slave.theta)
    if not (math.isfinite(theta) and 0.0 <= theta <= 90.0):
        return [f"theta = {theta:g} deg violates 0 <= theta <= 90"]
    return []


#: the plant slaves' inputs ``V``, ``F_ext``: slots of the array ``_inputs`` (class attributes of
#: the DEA and speaker slaves; see ConedeaSlave's fast get/set paths)
PLANT_INPUTS = ("V", "F_ext")


def plant_input_slots() -> dict[str, ArraySlot]:
    return {name: ArraySlot("_inputs", i) for i, name in enumerate(PLANT_INPUTS)}


def declare_plant_inputs(slave: ConedeaSlave) -> None:
    """The inputs ``V`` [V] and ``F_ext`` [N] (attributes of the same names, slots of ``_inputs``:
    the class defines them by :func:`plant_input_slots`)."""
    for name in PLANT_INPUTS:
        if not isinstance(type(slave).__dict__.get(name), ArraySlot):
            raise TypeError(f"{type(slave).__name__} lacks the class attribute {name} = plant_input_slots()[{name!r}]")
    slave._inputs = np.zeros(len(PLANT_INPUTS))
    slave.real_input("V", lambda: slave.V, lambda v: setattr(slave, "V", v),
                     "voltage across the DEA; with R_sq > 0 the amplifier's open-circuit voltage behind R_s [V]",
                     slot=("_inputs", 0))
    slave.real_input("F_ext", lambda: slave.F_ext, lambda v: setattr(slave, "F_ext", v),
                     "external axial force on the disc, > 0 away from the listener [N]", slot=("_inputs", 1))


def declare_plant_outputs(slave: ConedeaSlave, n: int) -> None:
    """The outputs of the DEA, generated from the core's ``layout.OUTPUTS`` table: every one reads
    ``slave._y`` (the FMU's output array of that layout), a zero array until initialisation."""
    layout = submodule(slave.core, "layout")
    slave._y = np.zeros(layout.output_size(n, charge=True))
    y = lambda i: (lambda: slave._y[i])  # noqa: E731  (the getter reads the current array)
    for name, index, description in layout.fmu_outputs(n):
        slave.real_output(name, y(index), description, slot=("_y", index))


def declare_radiator_inputs(slave: ConedeaSlave, n: int) -> None:
    """The radiator's inputs (the DEA outputs it needs, ``layout.RADIATOR_INPUTS``) in one array
    ``slave._u`` (set in one go by the fast path), in the order of ``layout.radiator_inputs``."""
    layout = submodule(slave.core, "layout")
    rows = layout.radiator_inputs(n)
    slave._u = np.zeros(len(rows))
    slave._u_names = [name for name, _ in rows]
    for i, (name, description) in enumerate(rows):
        slave.real_input(name, lambda i=i: slave._u[i], lambda v, i=i: slave._u.__setitem__(i, v),
                         description, slot=("_u", i))


def declare_electrode_line(slave: ConedeaSlave, n: int) -> list:
    """The electrodes' RC line (issue 15 item 2, :mod:`conedea_plant.rc_line`): the parameters
    ``R_sq`` [ohm/sq] and ``R_s`` [ohm] (0: the paper's ideal source) and the outputs ``V_el[k]``
    [V], the element voltages (``V`` at every element without the line), slots of ``slave._V_el``
    (set at initialisation by :func:`element_voltages`); returns the specs. The mean power drawn
    over the last step is ``V i`` (``V`` held over the step)."""
    specs = declare_plant_parameters(slave, ("R_sq", "R_s"))
    slave._V_el = np.zeros(n)
    for k in range(n):
        slave.real_output(f"V_el[{k + 1}]", lambda k=k: float(slave._V_el[k]),
                          f"voltage across element {k + 1} (with R_sq > 0 behind the electrodes' RC line) [V]",
                          slot=("_V_el", k))
    return specs


def element_voltages(integ, V: float) -> np.ndarray:
    """What ``V_el`` reads: the integrator's element voltages (a view of its state) with the RC line,
    else an array of ``V`` (the slave fills it with ``V`` at every step)."""
    return integ.state.V_el if integ.rc else np.full(integ.model.n, float(V))


class BreakdownMonitor:
    """The breakdown margin of a plant slave (issue 15 item 4): its parameter ``E_b`` [V/m] (0: no
    check, declared from the parameter spec) and the output ``E_peak`` [V/m], the largest element
    field ``V lambda_1 lambda_2 / t0`` at the two ends of the last communication step (internal steps
    are not sampled); the first step whose field reaches ``E_b`` logs a warning, once (the step is kept).
    """

    def __init__(self, slave: ConedeaSlave):
        self.slave = slave
        self.specs = declare_plant_parameters(slave, ("E_b",))
        # the fields are computed when E_peak is read or E_b is set, not at every step (at n = 5 they
        # cost more than the rest of the slave's step): an end not yet evaluated is kept as (model, q, V)
        self._start: float | tuple = 0.0  # the last step's start: its field, or the end to evaluate
        self._last: tuple | None = None  # the last step's end, if not evaluated yet
        self._arrays: tuple | None = None  # or the arrays of both ends (watch)
        self._stamp: int | None = None  # the step count E_peak was evaluated at (watch)
        self.E_peak, self._end, self._warned = 0.0, 0.0, False
        slave.real_output("E_peak", self.peak,
                          "largest element field V lambda1 lambda2 / t0 at the ends of the last step [V/m]")

    @staticmethod
    def _field(end: tuple) -> float:
        model, q, V = end  # V: the voltage, or the element voltages (the RC line)
        return float(max(model.element_fields(q, V)))

    def peak(self) -> float:
        """``E_peak`` [V/m]: the larger field of the last step's two ends (evaluated on first use)."""
        if self._arrays is not None:  # watched arrays: (model, q, V_el) now and before the last step
            model, q, V_el, q_prev, V_prev, stamp = self._arrays
            if stamp is None or int(stamp[0]) != self._stamp:
                self.E_peak = max(self._field((model, q_prev, V_prev)), self._field((model, q, V_el)))
                self._stamp = None if stamp is None else int(stamp[0])
        elif self._last is not None:
            start = self._start if isinstance(self._start, float) else self._field(self._start)
            self._end = self._field(self._last)
            self.E_peak, self._start, self._last = max(start, self._end), start, None
        return self.E_peak

    def start(self, model, q, V: float) -> None:
        self._start, self._last, self._arrays = 0.0, None, None
        self.E_peak = self._end = self._field((model, q, V))
        self._start = self._end

    def watch(self, model, q, V_el, q_prev, V_prev, stamp=None) -> None:
        """Start with the two ends of every step kept in arrays by the slave's step (a compiled
        step keeps them without Python): ``q`` and ``V_el`` (the element voltages) are views of
        the current state, ``q_prev[:N]`` and ``V_prev[:n]`` get them before each step (set to
        them now). ``E_peak`` is evaluated from them when it is read, once per value of ``stamp[0]``
        (a count of the steps taken, if given); :meth:`check` warns."""
        N, n = q.shape[0], V_el.shape[0]
        q_prev[:N], V_prev[:n] = q, V_el
        self._start, self._last, self._end, self._stamp = 0.0, None, 0.0, None
        self._arrays = (model, q, V_el, q_prev[:N], V_prev[:n], stamp)
        self.peak()

    def update(self, model, q, V: float, current_time: float) -> None:
        self._start = self._end if self._last is None else self._last
        self._last = (model, q.copy(), V.copy() if isinstance(V, np.ndarray) else float(V))
        self.check(model, current_time)

    def check(self, model, current_time: float) -> None:
        """After the step from ``current_time``: the first field that reaches ``E_b`` > 0 warns, once."""
        E_b = model.params.E_b
        if E_b > 0.0 and not self._warned and self.peak() >= E_b:
            self._warned = True
            self.slave.log(f"{self.slave.instance_name}: the field {self.E_peak / 1e6:.4g} kV/mm reaches the "
                           f"dielectric strength E_b = {E_b / 1e6:.4g} kV/mm in the step from t = "
                           f"{current_time:.9g} s (breakdown; warned once)", Fmi2Status.warning)

    def snapshot(self) -> tuple:
        return self.peak(), self._end, self._warned

    def restore(self, state: tuple) -> None:
        """Back to a :meth:`snapshot` (watched arrays: restored by the slave, E_peak follows them)."""
        self.E_peak, self._end, self._warned = state
        self._start, self._last, self._stamp = self._end, None, None


def step_clock(t_next: float) -> np.ndarray:
    """The clock array ``_clock`` of a slave with a compiled step (``conedea_plant.fmu_steps.CLOCK``):
    ``[t_next [s], steps taken by the compiled path]`` (slot 0 is ``_t_next``, FastPaths')."""
    return np.array([float(t_next), 0.0])


def compiled_step(slave: ConedeaSlave, name: str, arrays) -> bool:
    """Register the compiled step ``name`` of ``conedea_plant.fmu_steps`` with the FMI front, its
    table made of ``arrays`` (the clock first), or take it back if ``arrays`` is None. Returns whether
    the front holds it (only while stepping with the fast paths on, see ``ConedeaSlave.fast_step``)."""
    if arrays is None or not slave._fast or slave._mode != "step" or slave.failed is not None:
        return slave.fast_step()
    native = submodule(slave.core, "native")
    return slave.fast_step(getattr(submodule(slave.core, "fmu_steps"), name), native.PointerTable(arrays))


#: the pressure output ``p``: the slot of the array ``_p`` (a class attribute of the radiator and
#: speaker slaves)
PRESSURE = ArraySlot("_p", 0)


def declare_pressure_output(slave: ConedeaSlave) -> None:
    if type(slave).__dict__.get("p") is not PRESSURE:
        raise TypeError(f"{type(slave).__name__} lacks the class attribute p = PRESSURE")
    slave._p = np.zeros(1)
    slave.real_output("p", lambda: slave.p, "on-axis sound pressure at h_r [Pa]", initial=Fmi2Initial.exact,
                      slot=("_p", 0))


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
                                     method=by_code[int(slave.method)], t0=slave._t,
                                     air_loading=bool(getattr(slave, "air_loading", False)), V0=float(slave.V))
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
