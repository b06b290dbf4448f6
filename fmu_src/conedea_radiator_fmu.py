"""FMU slave: the on-axis pressure of the cone DEA (Eqs. 11-14) from the element motion, with exact
retarded times from a history buffer (:mod:`conedea_plant.streaming`).

Inputs: per element the normal acceleration ``a_n[k]``, area ``S[k]`` and mid-point ``r_mid[k]``,
``z_mid[k]`` (the DEA FMU's outputs of the same names), and the disc's ``z_disc``, ``v_disc``.
Output: ``p`` [Pa] at the end of each communication step, from the samples received at the start of
this and of the earlier steps.
"""

from __future__ import annotations

import math

import numpy as np

from conedea_fmu_common import Boolean, ConedeaSlave, Fmi2Causality, Fmi2Initial, Fmi2Variability, submodule


class ConeDEARadiator(ConedeaSlave):
    """Cone DEA loudspeaker: on-axis radiated pressure with retarded times (conedea, Eqs. 11-14)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        n = self.n_elements = int(self.config["elements"])
        self.description = (f"Cone DEA loudspeaker, on-axis radiated pressure of {n} membrane elements "
                            f"(n = {n}; pair with the DEA dynamics FMU of the same build)")
        specs = submodule(self.core, "parameters").SPEC_BY_NAME
        self._specs = [specs[name] for name in ("h_r", "rho0", "c0", "r_i")]
        self.constant_elements(n)
        starts = {"h_r": 1.0, "rho0": 1.2, "c0": 343.0, "r_i": 16.5e-3}  # MODEL_NOTES, Table 1
        for spec in self._specs:
            what = "radius of the disc (for its radiation)" if spec.name == "r_i" else spec.description
            self.parameter(spec.name, starts[spec.name], f"{what} ({spec.bound})", spec.unit)
        self.disc_radiation = False
        self.register_variable(Boolean(
            "disc_radiation", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description="add the rigid disc's own radiation (off by default: Eq. 11 sums the membrane only)",
            getter=lambda: self.disc_radiation, setter=lambda v: setattr(self, "disc_radiation", bool(v))))
        self._u = np.zeros((4, n))  # a_n, S, r_mid, z_mid
        self._disc = np.zeros(2)  # z_disc, v_disc
        names = (("a_n", "normal acceleration of element {k}, towards the listener [m/s2]"),
                 ("S", "lateral area of element {k} [m2]"), ("r_mid", "mid-point radius of element {k} [m]"),
                 ("z_mid", "mid-point axial position of element {k} [m]"))
        for row, (name, text) in enumerate(names):
            for k in range(1, n + 1):
                self.real_input(f"{name}[{k}]", lambda row=row, k=k: self._u[row, k - 1],
                                lambda v, row=row, k=k: self._u.__setitem__((row, k - 1), v),
                                text.format(k=k))
        self.real_input("z_disc", lambda: self._disc[0], lambda v: self._disc.__setitem__(0, v),
                        "disc position z_n [m]")
        self.real_input("v_disc", lambda: self._disc[1], lambda v: self._disc.__setitem__(1, v),
                        "disc velocity dz_n/dt [m/s]")
        self.p = 0.0
        self.real_output("p", lambda: self.p, "on-axis sound pressure at h_r [Pa]", initial=Fmi2Initial.exact)
        self._rad = None

    def exit_initialization_mode(self):
        problems = []
        for spec in self._specs:
            x = float(getattr(self, spec.name))
            if not (math.isfinite(x) and spec.check(x)):
                problems.append(f"{spec.name} = {x:g} {spec.unit} violates {spec.bound}")
        if problems:
            self.fail(f"{self.instance_name}: initialisation failed: " + "; ".join(problems))
            return
        streaming = submodule(self.core, "streaming")
        self._rad = streaming.StreamingRadiator(self.n_elements, self.h_r, self.rho0, self.c0,
                                                bool(self.disc_radiation), self.r_i)
        self.p = 0.0

    def do_step(self, current_time, step_size):
        if self.failed is not None or self._rad is None:
            return self.refuse_step()
        u, d = self._u, self._disc
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(d))):
            names = ("a_n", "S", "r_mid", "z_mid")
            bad = [f"{names[r]}[{k + 1}] = {u[r, k]}" for r, k in zip(*np.nonzero(~np.isfinite(u)))]
            bad += [f"{('z_disc', 'v_disc')[i]} = {d[i]}" for i in np.flatnonzero(~np.isfinite(d))]
            return self.error(f"{self.instance_name}: at t = {current_time:.9g} s the input "
                              f"{', '.join(bad)} is not finite; step discarded")
        streaming = submodule(self.core, "streaming")
        status, p = self._rad.push(current_time, current_time + step_size, u[0], u[1], u[2], u[3],
                                   d[0], d[1])
        if status == streaming.BEYOND_HISTORY:
            return self.error(f"{self.instance_name}: the communication step {step_size:.6g} s is longer "
                              f"than the shortest sound delay (about h_r/c0 = {self.h_r / self.c0:.6g} s); "
                              "the pressure at its end is not known yet; step discarded")
        if status != streaming.OK:
            return self.error(f"{self.instance_name}: non-finite distance or contribution at t = {current_time:.9g} s")
        self.p = p
        return True

    def _get_fmu_state(self):
        return {"u": self._u.copy(), "disc": self._disc.copy(), "p": self.p, "failed": self.failed,
                "rad": None if self._rad is None else self._rad.snapshot(),
                "params": {s.name: getattr(self, s.name) for s in self._specs},
                "disc_radiation": self.disc_radiation}

    def _set_fmu_state(self, state):
        self._u = state["u"].copy()
        self._disc = state["disc"].copy()
        self.p = state["p"]
        self.failed = state["failed"]
        for name, value in state["params"].items():
            setattr(self, name, value)
        self.disc_radiation = state["disc_radiation"]
        if state["rad"] is not None and self._rad is not None:
            self._rad.restore(state["rad"])
