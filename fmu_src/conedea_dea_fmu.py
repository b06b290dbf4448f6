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
"""

from __future__ import annotations

import math

from conedea_fmu_common import ConedeaSlave, Fmi2Causality, submodule
from conedea_fmu_plant import (BreakdownMonitor, declare_air_loading, declare_electrode_line, declare_integrator_parameters, plant_input_slots, declare_plant_inputs, declare_plant_outputs, declare_plant_parameters, element_voltages, plant_setup)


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
        self._integration_error = self._integrator.IntegrationError
        self._t = 0.0

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        self._t = float(start_time)

    def compute_initial_outputs(self):
        # the static equilibrium at the V, F_ext set so far: what a master reads in initialisation
        self._integ = None
        self._model, integ = plant_setup(self, self._specs, self.n_elements)
        self._y[:] = 0.0
        self._integ = integ
        self._rc, self._V_el = integ.rc, element_voltages(integ, self.V)
        self._update_outputs(0.0, self.V)
        self._breakdown.start(self._model, integ.state.q, integ.state.V_el if self._rc else float(self.V))

    def initial_dependencies(self, name):
        # the equilibrium depends on the inputs and the speaker's parameters, not on the integrator's
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.input
                or (v.causality == Fmi2Causality.parameter and v.name not in ("method", "rtol", "h_max"))]

    def _update_outputs(self, h: float, V: float) -> None:
        self._integ.plant_outputs(self._y, float(h))  # the mean acceleration over the step of h
        if self._rc:  # the charge of the RC line's state
            submodule(self.core, "rc_line").charge_outputs_rc(self._y, self.n_elements, self._integ.state.Q_el,
                                                               float(h))
        else:
            self._integrator.charge_outputs(self._y, self.n_elements, V, float(h))
            self._V_el.fill(V)  # every element at V

    def step(self, current_time, step_size):
        if self.failed is not None or self._integ is None:
            return self.refuse_step()
        V, F = self._inputs.tolist()  # self.V, self.F_ext
        if not (math.isfinite(V) and math.isfinite(F)):
            return self.error(f"{self.instance_name}: at t = {current_time:.9g} s the input "
                              f"{self.non_finite_inputs((('V', V), ('F_ext', F)))} is not finite; step discarded")
        try:
            self._integ.step(step_size, V, F)
        except self._integration_error as exc:
            return self.error(f"{self.instance_name}: step of {step_size:.6g} s discarded: {exc}")
        self._t = current_time + step_size
        self._update_outputs(step_size, V)
        # each element's voltage (the monitor copies the RC line's view), or V
        self._breakdown.update(self._model, self._integ.state.q, self._integ.state.V_el if self._rc else V,
                               current_time)
        return True

    # ------------------------------------------------------------------ FMU state
    def save_state(self):
        values = {v.name: v.getter() for v in self.vars.values()
                  if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)}
        return {"values": values, "integ": None if self._integ is None else self._integ.state.copy(),
                "y": self._y.copy(), "t": self._t, "failed": self.failed,
                "breakdown": self._breakdown.snapshot()}

    def restore_state(self, state):
        by_name = {v.name: v for v in self.vars.values()}
        for name, value in state["values"].items():
            if by_name[name].setter is not None:
                by_name[name].setter(value)
        if state["integ"] is not None and self._integ is not None:
            self._integ.state = state["integ"].copy()
        self._y[:] = state["y"]  # in place: the outputs stay where the fast path reads them
        self._t = state["t"]
        self.failed = state["failed"]
        self._breakdown.restore(state["breakdown"])
