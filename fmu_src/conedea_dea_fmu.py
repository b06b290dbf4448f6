"""FMU slave: the electro-elastic dynamics of the cone DEA (Eq. 10), stepped by the compiled integrator.

Inputs ``V`` [V] and ``F_ext`` [N] (held over a communication step); parameters: every entry of the
parameter set (Table 1 start values) and the integrator settings. The initial state is the static
equilibrium at the inputs present at the end of initialisation. Outputs: the disc and node motion, the
per-element radiator inputs, the capacitance, the charge and the mean current over the last step.
Breakdown margin: the parameter ``E_b`` and the output ``E_peak`` (:class:`BreakdownMonitor`). Air
loading: the Boolean parameter ``air_loading`` (off by default), the air's added mass about the initial
equilibrium (``conedea_plant.air_time``).
Electrode resistance: the parameters ``R_sq``, ``R_s`` (0: the paper's ideal source) make ``V`` the
amplifier's open-circuit voltage behind the electrodes' RC line (:mod:`conedea_plant.rc_line`); the
outputs ``V_el[k]`` are the element voltages, ``i`` the mean current drawn (``V i`` the mean power).

``fmi2DoStep`` is answered in C by a compiled step (``conedea_plant.fmu_steps.dea_fast_step``, through
conedea's FMI front) in the usual case; the Python :meth:`ConeDEADynamics.step` calls the same body
(``fmu_steps.dea_step``) and takes every other case: non-finite inputs, a step that does not begin
where the last ended, a failure of the integrator (reported from the compiled call's record), and
every step with ``E_b > 0`` (the breakdown warning is Python's).
"""

from __future__ import annotations

import math

import numpy as np

from conedea_fmu_common import ConedeaSlave, Fmi2Causality, submodule
from conedea_fmu_plant import (BreakdownMonitor, compiled_step, step_clock, declare_air_loading, declare_electrode_line, declare_integrator_parameters, plant_input_slots, declare_plant_inputs, declare_plant_outputs, declare_plant_parameters, element_voltages, plant_setup)


class ConeDEADynamics(ConedeaSlave):
    """Cone DEA loudspeaker: nonlinear electro-elastic dynamics (conedea, Eq. 10)."""

    V, F_ext = plant_input_slots().values()  # the inputs, slots of self._inputs

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        n = self.n_elements = int(self.config["elements"])
        self.description = (f"Cone DEA loudspeaker, nonlinear electro-elastic dynamics with {n} "
                            f"membrane elements (n = {n}; pair with the radiator FMU of the same build)")
        self.constant_elements(n)
        self._specs = declare_plant_parameters(self)
        declare_integrator_parameters(self)
        declare_plant_inputs(self)
        # every output lives in one flat array (the core's layout.OUTPUTS)
        declare_plant_outputs(self, n)
        self._breakdown = BreakdownMonitor(self)
        self._specs += self._breakdown.specs
        declare_air_loading(self)  # last: the value references before it stay as they were
        self._specs += declare_electrode_line(self, n)  # R_sq, R_s; the outputs V_el[k] (after air_loading)
        self._integ = None
        self._integrator = submodule(self.core, "integrator")
        self._steps = submodule(self.core, "fmu_steps")
        self._clock = step_clock(self._t_next)  # _t_next and the count of compiled steps
        self._pending = np.zeros(self._steps.PENDING)  # a failure of the compiled call

    #: the time of the state [s]: where the next step begins
    _t = property(lambda self: self._t_next)

    # ------------------------------------------------------------------ life cycle
    def compute_initial_outputs(self):
        # the static equilibrium at the V, F_ext set so far: what a master reads in initialisation
        self._integ = None
        self._model, integ = plant_setup(self, self._specs, self.n_elements)
        self._integ = integ
        self._rc, self._V_el = integ.rc, element_voltages(integ, self.V)
        self._y = integ.state.segment("y")  # the outputs are the state's own (the getters read self._y)
        if self._rc:  # the charge of the RC line's state
            submodule(self.core, "rc_line").update_outputs_rc(integ.fb, integ.ib, 0.0)
        else:
            self._integrator.update_outputs(integ.fb, integ.ib, float(self.V), 0.0)
        # E_peak from the state and the start of the last step, which the step's body keeps
        self._q_prev, self._V_prev = np.zeros(self._model.N), np.zeros(self.n_elements)
        self._breakdown.watch(self._model, integ.state.q, self._V_el, self._q_prev, self._V_prev)
        self._pending[0] = 0.0

    def arm_fast_step(self) -> None:
        integ = self._integ
        arrays = None if integ is None or self._model.params.E_b > 0.0 else [
            self._clock, integ.fb, integ.ib, self._inputs, self._V_el, self._q_prev, self._V_prev,
            integ.last_interval, self._pending]
        compiled_step(self, "dea_fast_step", arrays)

    def initial_dependencies(self, name):
        # the equilibrium depends on the inputs and the speaker's parameters, not on the integrator's
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.input
                or (v.causality == Fmi2Causality.parameter and v.name not in ("method", "rtol", "h_max"))]

    def step(self, current_time, step_size):
        if self.failed is not None or self._integ is None:
            return self.refuse_step()
        V, F = self._inputs.tolist()  # self.V, self.F_ext
        if not (math.isfinite(V) and math.isfinite(F)):
            return self.error(f"{self.instance_name}: at t = {current_time:.9g} s the input "
                              f"{self.non_finite_inputs((('V', V), ('F_ext', F)))} is not finite; step discarded")
        integ, pending = self._integ, self._pending
        if pending[0] == 1.0 and pending[1:5].tolist() == [current_time, step_size, V, F]:
            status, info = int(pending[5]), int(pending[6])  # the compiled call's failure of this very step
        else:  # the compiled step's body
            status, info = self._steps.dea_step(integ.fb, integ.ib, self._inputs, self._V_el, self._q_prev,
                                                self._V_prev, integ.last_interval, step_size)
        pending[0] = 0.0
        if status != self._integrator.OK:
            exc = integ.failure(status, info, step_size, V, F)
            return self.error(f"{self.instance_name}: step of {step_size:.6g} s discarded: {exc}")
        self._breakdown.check(self._model, current_time)
        return True

    # ------------------------------------------------------------------ FMU state
    def save_state(self):
        values = {v.name: v.getter() for v in self.vars.values()
                  if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)}
        ends = None if self._integ is None else (self._q_prev.copy(), self._V_prev.copy(), self._V_el.copy())
        return {"values": values, "integ": None if self._integ is None else self._integ.state.copy(),
                "y": self._y.copy(), "failed": self.failed, "breakdown": self._breakdown.snapshot(), "ends": ends}

    def restore_state(self, state):
        by_name = {v.name: v for v in self.vars.values()}
        for name, value in state["values"].items():
            if by_name[name].setter is not None:
                by_name[name].setter(value)
        if state["integ"] is not None and self._integ is not None:
            self._integ.state = state["integ"].copy()
        self._y[:] = state["y"]  # in place: the outputs stay where the fast path reads them
        self.failed = state["failed"]
        self._breakdown.restore(state["breakdown"])
        if state["ends"] is not None and self._integ is not None:  # in place: the compiled step's arrays
            self._q_prev[:], self._V_prev[:], self._V_el[:] = state["ends"]
        self._pending[0] = 0.0
