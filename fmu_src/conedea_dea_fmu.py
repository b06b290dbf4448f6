"""FMU slave: the electro-elastic dynamics of the cone DEA (Eq. 10), stepped by the compiled integrator.

Inputs ``V`` [V] and ``F_ext`` [N] (held over a communication step); parameters: every entry of the
parameter set (Table 1 start values) and the integrator settings. The initial state is the static
equilibrium at the inputs present at the end of initialisation. Outputs: the disc and node motion, the
per-element radiator inputs, the capacitance, the charge and the mean current over the last step.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np

from conedea_fmu_common import ConedeaSlave, Fmi2Causality, Fmi2Variability, Integer, submodule


class ConeDEADynamics(ConedeaSlave):
    """Cone DEA loudspeaker: nonlinear electro-elastic dynamics (conedea, Eq. 10)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        n = self.n_elements = int(self.config["elements"])
        core = self.core
        self.description = (f"Cone DEA loudspeaker, nonlinear electro-elastic dynamics with {n} "
                            f"membrane elements (n = {n}; pair with the radiator FMU of the same build)")
        parameters = submodule(core, "parameters")
        integrator = submodule(core, "integrator")
        # Table 1 read from the core in use (importlib.resources would name the package, which may
        # be another copy when the bundled one runs under an alias)
        table1 = parameters.parameters_from_mapping(
            tomllib.loads((self._core_dir() / "data" / "table1.toml").read_text(encoding="utf-8")),
            source="Table 1").as_dict()
        self._specs = [s for s in parameters.SPECS if s.name != "n"]
        self.constant_elements(n)
        for spec in self._specs:
            self.parameter(spec.name, float(table1[spec.name]), f"{spec.description} ({spec.bound})",
                           spec.unit)
        self.method = 2
        self.register_variable(Integer(
            "method", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description="integrator: " + ", ".join(f"{i + 1} = {m}" for i, m in enumerate(integrator.METHOD_NAMES)),
            getter=lambda: self.method, setter=lambda v: setattr(self, "method", v)))
        self.parameter("rtol", 1e-4, "relative tolerance of the integrator (1e-14 .. 0.1)", "1")
        self.parameter("h_max", 1e-3, "largest internal step of the integrator", "s")
        # inputs
        self.V = 0.0
        self.F_ext = 0.0
        self.real_input("V", lambda: self.V, lambda v: setattr(self, "V", v), "voltage across the DEA [V]")
        self.real_input("F_ext", lambda: self.F_ext, lambda v: setattr(self, "F_ext", v),
                        "external axial force on the disc, > 0 away from the listener [N]")
        # outputs (filled in exit_initialization_mode)
        # every output lives in one flat array (the layout of integrator.plant_outputs) + Q, i
        self._y = np.zeros(integrator.output_size(n) + 2)
        e0, m = 4 * n, n + 1
        iC = e0 + 4 * m
        y = lambda i: (lambda: self._y[i])  # noqa: E731  (the getter reads the current array)
        out = self.real_output
        out("z_disc", y(e0 + m + n), "disc position z_n, > 0 away from the listener [m]")
        out("v_disc", y(e0 + 3 * m + n), "disc velocity dz_n/dt [m/s]")
        for j in range(m):
            out(f"r[{j}]", y(e0 + j), f"radius of edge {j} [m]")
            out(f"z[{j}]", y(e0 + m + j), f"axial position of edge {j} [m]")
            out(f"vr[{j}]", y(e0 + 2 * m + j), f"radial velocity of edge {j} [m/s]")
            out(f"vz[{j}]", y(e0 + 3 * m + j), f"axial velocity of edge {j} [m/s]")
        for k in range(n):
            out(f"a_n[{k + 1}]", y(k), f"normal acceleration of element {k + 1}, towards the listener [m/s2]")
            out(f"S[{k + 1}]", y(n + k), f"lateral area of element {k + 1} [m2]")
            out(f"r_mid[{k + 1}]", y(2 * n + k), f"mid-point radius of element {k + 1} [m]")
            out(f"z_mid[{k + 1}]", y(3 * n + k), f"mid-point axial position of element {k + 1} [m]")
        out("C", y(iC), "capacitance [F]")
        out("Q", y(iC + 1), "charge C V [C]")
        out("i", y(iC + 2), "current d(CV)/dt drawn from the driver, mean over the last communication step [A]")
        self._iC = iC
        self._integ = None
        self._integration_error = integrator.IntegrationError
        self._t = 0.0

    def _core_dir(self):
        from pathlib import Path
        return Path(self.core.__file__).resolve().parent

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t = float(start_time)

    def exit_initialization_mode(self):
        core = self.core
        parameters = submodule(core, "parameters")
        integrator = submodule(core, "integrator")
        statics = submodule(core, "statics")
        try:
            values = {s.name: float(getattr(self, s.name)) for s in self._specs}
            values["n"] = self.n_elements
            params = parameters.parameters_from_mapping(values, source=f"the parameters of {self.instance_name}")
            methods = integrator.METHOD_NAMES
            if not 1 <= int(self.method) <= len(methods):
                raise parameters.ParameterError(
                    f"method = {self.method} is not one of " + ", ".join(f"{i + 1} ({m})" for i, m in enumerate(methods)))
            bad = self.non_finite_inputs((("V", self.V), ("F_ext", self.F_ext)))
            if bad:
                raise parameters.ParameterError(f"input {bad} at initialisation is not finite")
            self._model = model = core.ConeDEA(params)
            eq = statics.equilibrium(model, float(self.V), float(self.F_ext))
            self._integ = integrator.DeaIntegrator(model, eq.q, rtol=float(self.rtol),
                                                   h_max=float(self.h_max),
                                                   method=methods[int(self.method) - 1], t0=self._t)
            self._integ.state.a[:] = self._integ.acceleration(eq.q, np.zeros(model.N), self.V, self.F_ext)
        except (core.ConedeaError, ValueError) as exc:
            self.fail(f"{self.instance_name}: initialisation failed: {exc}")
            return
        self._V_prev = float(self.V)
        self._update_outputs(0.0)

    def _update_outputs(self, h: float) -> None:
        y, iC = self._y, self._iC
        Q_before = y[iC + 1]
        self._integ.plant_outputs(y)
        Q = y[iC] * self.V
        y[iC + 1] = Q
        y[iC + 2] = (Q - Q_before) / h if h > 0.0 else 0.0

    def do_step(self, current_time, step_size):
        if self.failed is not None or self._integ is None:
            return self.refuse_step()
        V, F = self.V, self.F_ext
        if not (math.isfinite(V) and math.isfinite(F)):
            return self.error(f"{self.instance_name}: at t = {current_time:.9g} s the input "
                              f"{self.non_finite_inputs((('V', V), ('F_ext', F)))} is not finite; step discarded")
        if not step_size > 0.0:
            return self.error(f"{self.instance_name}: communication step {step_size} s must be > 0")
        try:
            self._integ.step(step_size, V, F)
        except self._integration_error as exc:
            return self.error(f"{self.instance_name}: step of {step_size:.6g} s discarded: {exc}")
        self._t = current_time + step_size
        self._update_outputs(step_size)
        return True

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        values = {v.name: v.getter() for v in self.vars.values()
                  if v.causality in (Fmi2Causality.parameter, Fmi2Causality.input)}
        return {"values": values, "integ": None if self._integ is None else self._integ.state.copy(),
                "y": self._y.copy(), "t": self._t, "failed": self.failed}

    def _set_fmu_state(self, state):
        by_name = {v.name: v for v in self.vars.values()}
        for name, value in state["values"].items():
            if by_name[name].setter is not None:
                by_name[name].setter(value)
        if state["integ"] is not None and self._integ is not None:
            self._integ.state = state["integ"].copy()
        self._y = state["y"].copy()
        self._t = state["t"]
        self.failed = state["failed"]
