"""FMU slave: the whole cone DEA loudspeaker in one block, the electro-elastic dynamics (Eq. 10) and the
pressure with retarded times (Eqs. 11-14; at h_r on the axis or at the angle theta from it), stepped by one
compiled call (:class:`conedea_plant.fused.FusedSpeaker`).

Inputs ``V`` [V], ``F_ext`` [N]; parameters: those of the DEA dynamics FMU and of the radiator FMU
(the same declarations, ``air_loading`` included); outputs: the DEA's (disc and node motion, per-element radiator quantities,
``C``, ``Q``, ``i``, ``E_peak``) and the radiator's ``p``. Per communication step it does what the separate
chain does with the radiator stepped before the DEA: the pressure at ``t_k + h`` comes from the
samples of the motion at ``t_k`` and before, then the DEA advances to ``t_k + h``.

Stepping: one compiled call (:func:`conedea_plant.fused_native.slave_step`) takes the step and all
the slave's bookkeeping (where the next step begins, the block's history, ``p``, ``V_el``, the
breakdown monitor's two ends), so that conedea's FMI front answers ``fmi2DoStep`` with it without
Python (the compiled step ``fused_native.fused_step``, registered while stepping with the fast
paths on and ``E_b = 0``); the Python step calls the same function and handles what it leaves
(a refused call, a non-finite input, a history that must grow, a failure's log message).
"""

from __future__ import annotations

import math

import numpy as np

from conedea_fmu_common import ArraySlot, ConedeaSlave, Fmi2Causality, submodule
from conedea_fmu_plant import (BreakdownMonitor, declare_air_loading, declare_electrode_line, element_voltages, PRESSURE, RADIATOR_PARAMETERS, plant_input_slots, declare_disc_radiation, declare_integrator_parameters, declare_receptor_angle, receptor_angle_problems, declare_plant_inputs, declare_plant_outputs, declare_plant_parameters, declare_pressure_output, plant_setup, radiator_failure, radiator_problems)


class ConeDEASpeaker(ConedeaSlave):
    """Cone DEA loudspeaker: dynamics and radiated pressure in one block (conedea, Eqs. 10-14)."""

    V, F_ext = plant_input_slots().values()  # the inputs, slots of self._inputs
    p = PRESSURE  # the pressure output, the slot of self._p
    _t = ArraySlot("_clock", 1)  # the time of the state [s] (slot 0: _t_next)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._clock = np.zeros(2)
        n = self.n_elements = int(self.config["elements"])
        self.description = (f"Cone DEA loudspeaker, nonlinear electro-elastic dynamics with {n} membrane "
                            f"elements and the radiated pressure in one block (n = {n})")
        self.constant_elements(n)
        self._specs = declare_plant_parameters(self)
        self._radiator_specs = [s for s in self._specs if s.name in RADIATOR_PARAMETERS]
        declare_disc_radiation(self)
        declare_receptor_angle(self)
        declare_integrator_parameters(self)
        declare_plant_inputs(self)
        declare_plant_outputs(self, n)
        declare_pressure_output(self)
        self._breakdown = BreakdownMonitor(self)
        self._specs += self._breakdown.specs
        declare_air_loading(self)  # last: the value references before it stay as they were
        self._specs += declare_electrode_line(self, n)  # R_sq, R_s; the outputs V_el[k] (after air_loading)
        self._speaker = None
        self._t = 0.0

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        super().setup_experiment(start_time, stop_time, tolerance)
        self._t = float(start_time)

    def compute_initial_outputs(self):
        self._speaker = None
        problems = radiator_problems(self, self._radiator_specs) + receptor_angle_problems(self)
        if problems:
            raise submodule(self.core, "parameters").ParameterError("; ".join(problems))
        self._model, integ = plant_setup(self, self._specs, self.n_elements)
        fused = submodule(self.core, "fused")
        self._integrator = submodule(self.core, "integrator")
        self._speaker = fused.FusedSpeaker(integ, float(self.h_r), float(self.rho0), float(self.c0),
                                           bool(self.disc_radiation), float(self.r_i), V=float(self.V),
                                           theta=math.radians(float(self.theta)))
        self._y = self._speaker.outputs  # a view: the output getters read the block's own array
        self._rc = integ.rc
        self._V_el = self._speaker.element_voltages if self._rc else element_voltages(integ, self.V)
        self.p = 0.0
        self._native = native = submodule(self.core, "fused_native")
        N, n = self._model.N, self.n_elements
        self._q_prev, self._V_prev = np.zeros(2 * N), np.zeros(2 * n)  # see fused_native.slave_step
        self._status, self._pending_at = np.zeros(native.STATUS_SIZE, dtype=np.int64), np.zeros(2)
        self._breakdown.watch(self._model, self._speaker.positions, self._V_el, self._q_prev, self._V_prev,
                              self._status[native.STEPS:native.STEPS + 1])

    def _step_arrays(self, flat: bool = False) -> tuple:
        """The arguments of ``fused_native.slave_step`` after ``(t, h)`` (``flat``: the history
        flattened, for the compiled step's pointer table)."""
        sp = self._speaker
        history = (sp.arrival.reshape(-1), sp.value.reshape(-1)) if flat else (sp.arrival, sp.value)
        return (sp.fb, sp.ib, sp.rfb, sp.rib, *history, sp.scalars, sp.counters, self._inputs, self._clock,
                self._p, self._V_el, self._q_prev, self._V_prev, self._status)

    def arm_fast_step(self):
        """The compiled step, with the arrays where they are now (none with E_b > 0: the breakdown
        warning is Python's)."""
        if self._speaker is None or self.failed is not None or self._model.params.E_b > 0.0:
            self.fast_step()
            return
        table = submodule(self.core, "native").PointerTable([*self._step_arrays(flat=True), self._pending_at])
        self.fast_step(self._native.fused_step, table)

    def initial_dependencies(self, name):
        return [v.name for v in self.vars.values() if v.causality == Fmi2Causality.input
                or (v.causality == Fmi2Causality.parameter and v.name not in ("method", "rtol", "h_max"))]

    def step(self, current_time, step_size):
        speaker = self._speaker
        if speaker is None or self.failed is not None:
            return self.refuse_step()
        native, status = self._native, self._status
        if status[native.PENDING] and tuple(self._pending_at) == (current_time, step_size):
            done = native.DEA if status[native.LAST_STATUS] == native.DEA_FAILED else native.RADIATOR  # met by the compiled step
        else:
            done = native.slave_step(current_time, step_size, *self._step_arrays())
            if done == native.FULL:
                speaker.make_room()
                done = native.slave_step(current_time, step_size, *self._step_arrays())
                self.arm_fast_step()  # the history may be in new arrays
        status[native.PENDING] = 0
        if done == native.TAKEN:
            self._breakdown.check(self._model, current_time)
            return True
        V, F = self._inputs.tolist()  # self.V, self.F_ext
        code, info = int(status[native.LAST_CODE]), int(status[native.LAST_INFO])
        if done == native.NOT_FINITE:
            return self.error(f"{self.instance_name}: at t = {current_time:.9g} s the input "
                              f"{self.non_finite_inputs((('V', V), ('F_ext', F)))} is not finite; step discarded")
        if done == native.RADIATOR:
            return radiator_failure(self, code, current_time, step_size, speaker.last_time)
        if done == native.DEA:
            return self.error(f"{self.instance_name}: step of {step_size:.6g} s discarded: at t = "
                              f"{current_time:.9g} s, V = {V:.6g} V, F_ext = {F:.6g} N: "
                              + speaker.dea_failure(code, info))
        return self.error(f"{self.instance_name}: the step ({current_time!r}, {step_size!r}) s was refused "
                          f"by the compiled step (status {done}); step discarded")

    # ------------------------------------------------------------------ FMU state
    def save_state(self):
        values = {v.name: v.getter() for v in self.vars.values()
                  if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)}
        ends = None if self._speaker is None else (self._q_prev.copy(), self._V_prev.copy(), self._V_el.copy())
        return {"values": values, "speaker": None if self._speaker is None else self._speaker.snapshot(),
                "p": self.p, "t": self._t, "failed": self.failed, "breakdown": self._breakdown.snapshot(),
                "ends": ends}

    def restore_state(self, state):
        by_name = {v.name: v for v in self.vars.values()}
        for name, value in state["values"].items():
            if by_name[name].setter is not None:
                by_name[name].setter(value)
        if state["speaker"] is not None and self._speaker is not None:
            self._speaker.restore(state["speaker"])
            self._q_prev[:], self._V_prev[:], self._V_el[:] = state["ends"]
            self._status[self._native.PENDING] = 0
        self.p, self._t, self.failed = state["p"], state["t"], state["failed"]
        self._breakdown.restore(state["breakdown"])
