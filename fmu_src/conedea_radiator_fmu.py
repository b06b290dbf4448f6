"""FMU slave: the pressure of the cone DEA (Eqs. 11-14) at h_r on the axis or at the angle theta from it,
from the element motion, with exact retarded times from a history buffer (:mod:`conedea_plant.streaming`).

Inputs: per element the normal acceleration ``a_n[k]``, area ``S[k]`` and mid-point ``r_mid[k]``,
``z_mid[k]`` (the DEA FMU's outputs of the same names), and the disc's ``z_disc``, ``v_disc``.
Output: ``p`` [Pa] at the end of each communication step, from the samples received at the start of
this and of the earlier steps.

``fmi2DoStep`` is answered in C by a compiled step (``conedea_plant.fmu_steps.radiator_step``, through
conedea's FMI front) in the usual case; the Python :meth:`ConeDEARadiator.step` calls the same body
(``StreamingRadiator.push_inputs``) and takes every other case: non-finite inputs, a step that does
not begin where the last ended, a full history (it makes room and registers the moved arrays), a
failure of the radiator.
"""

from __future__ import annotations

import math

import numpy as np

from conedea_fmu_common import ConedeaSlave, submodule
from conedea_fmu_plant import (PRESSURE, RADIATOR_PARAMETERS, compiled_step, step_clock, declare_disc_radiation, declare_receptor_angle, receptor_angle_problems, declare_plant_parameters, declare_pressure_output, declare_radiator_inputs, radiator_failure, radiator_problems)


class ConeDEARadiator(ConedeaSlave):
    """Cone DEA loudspeaker: radiated pressure at h_r on the axis, or at the angle theta [deg] from it,
    with retarded times (conedea, Eqs. 11-14; off the axis each element's ring by azimuth sources and the
    disc by its edge wave)."""

    p = PRESSURE  # the pressure output, the slot of self._p

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._clock = step_clock(self._t_next)  # _t_next and the count of compiled steps
        self._table_history = None  # the history arrays of the registered compiled step
        n = self.n_elements = int(self.config["elements"])
        self.description = (f"Cone DEA loudspeaker, radiated pressure of {n} membrane elements "
                            f"(n = {n}; pair with the DEA dynamics FMU of the same build)")
        self.constant_elements(n)
        self._specs = declare_plant_parameters(self, RADIATOR_PARAMETERS)
        declare_disc_radiation(self)
        declare_receptor_angle(self)
        declare_radiator_inputs(self, n)
        self._zeros = np.zeros_like(self._u)
        declare_pressure_output(self)
        self._rad = None

    def compute_initial_outputs(self):
        problems = radiator_problems(self, self._specs) + receptor_angle_problems(self)
        if problems:
            raise submodule(self.core, "parameters").ParameterError("; ".join(problems))
        self._streaming = streaming = submodule(self.core, "streaming")
        self._rad = streaming.StreamingRadiator(self.n_elements, self.h_r, self.rho0, self.c0,
                                                bool(self.disc_radiation), self.r_i,
                                                theta=math.radians(float(self.theta)))
        self.p = 0.0  # at rest before t0: no sound has arrived

    def step(self, current_time, step_size):
        if self.failed is not None or self._rad is None:
            return self.refuse_step()
        u = self._u  # the inputs (push copies what it keeps)
        if math.isnan(u.dot(self._zeros)):  # a NaN or an infinity anywhere (inf * 0 is NaN)
            bad = [f"{name} = {float(x)}" for name, x in zip(self._u_names, u) if not math.isfinite(x)]
            return self.error(f"{self.instance_name}: at t = {current_time:.9g} s the input "
                              f"{', '.join(bad)} is not finite; step discarded")
        rad = self._rad
        status, p = rad.push_inputs(current_time, current_time + step_size, u)  # the compiled step's body
        if status != self._streaming.OK:
            return radiator_failure(self, status, current_time, step_size, rad.last_time)
        self.p = p
        if self._table_history is not None and self._table_history[0] is not rad.arrival:
            self.arm_fast_step()  # the history grew: the compiled step reads the new arrays
        return True

    def arm_fast_step(self) -> None:
        rad = self._rad
        arrays = None if rad is None else [self._clock, self._u, self._p, rad.rfb, rad.rib,
                                           rad.arrival.reshape(-1), rad.value.reshape(-1)]
        held = compiled_step(self, "radiator_step", arrays)
        self._table_history = (rad.arrival, rad.value) if held else None

    def save_state(self):
        return {"u": self._u.copy(), "p": self.p, "failed": self.failed,
                "rad": None if self._rad is None else self._rad.snapshot(),
                "params": {s.name: getattr(self, s.name) for s in self._specs} | {"theta": self.theta},
                "disc_radiation": self.disc_radiation}

    def restore_state(self, state):
        self._u[:] = state["u"]  # in place: the inputs stay where the fast path writes them
        self.p = state["p"]
        self.failed = state["failed"]
        for name, value in state["params"].items():
            setattr(self, name, value)
        self.disc_radiation = state["disc_radiation"]
        if state["rad"] is not None and self._rad is not None:
            self._rad.restore(state["rad"])
