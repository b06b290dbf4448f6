r"""Sensitivities ``dQ/d ln p`` of a quantity (:mod:`.quantities`) to parameters ``p``.

Units are the quantity's own per unit of ``ln p``: a value of 2 dB for SPL means that 1 % more of
``p`` raises the SPL by 0.02 dB.

Two methods:

- ``central``: central differences of the whole evaluation in ``ln p``,
  ``(Q(p e^h) - Q(p e^-h)) / 2h``, error ``O(h^2)``; every quantity.
- ``direct`` (``z_disc``, ``modes``): the implicit function theorem on the static equilibrium
  ``g(q*, p) = grad Pi = 0`` (Eq. 10 with ``qdot = 0``),

      dq*/d ln p = -K^{-1} dg/d ln p |_q,        K = Hess Pi (Eq. 18)

  and for the eigenvalues ``lambda_i = omega_i^2`` of ``K phi = lambda M phi`` (Eq. 19, mass-normalised
  ``phi``) the first-order perturbation (Hellmann-Feynman)

      d lambda_i / d ln p = phi_i^T (dK/d ln p - lambda_i dM/d ln p) phi_i,
      dK/d ln p = d/dh K(q* + h dq*/d ln p, p e^h) |_0,     d f_i = d lambda_i / (8 pi^2 f_i).

  The partial derivatives at fixed ``q`` (``dg``, ``dK``, ``dM``) are central differences of the
  assembled residual and matrices, which cost no equilibrium solve. No new equilibrium is solved,
  which is the method's saving. Simple eigenvalues only: where two modes are closer than 1e-6 of
  their frequency the derivative does not exist and the method refuses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conedea_plant import ConeDEA, Parameters
from conedea_plant.linear import linearize, modes

from conedea.design.parallel import run_tasks, values_or_raise
from conedea.design.quantities import DesignError, QuantitySpec, bias_equilibrium, evaluate

METHODS = ("auto", "central", "direct")
#: relative step in ln p: h^2 truncation against round-off of the solves (1e-10 relative)
STEP = {"spl": 1e-4, "modes": 1e-4, "z_disc": 1e-4, "thd": 1e-3}


def check_parameters(params: Parameters, names: list[str]) -> None:
    """Names exist, are real-valued and non-zero (``ln p`` must exist)."""
    values = params.as_dict()
    for name in names:
        if name not in values:
            params.replace(**{name: 0.0})  # raises with a suggestion
        if name == "n":
            raise DesignError("the number of elements n is an integer: it has no sensitivity (leave it out of --wrt)")
        if values[name] == 0.0:
            raise DesignError(f"the parameter {name} = 0 has no logarithm: its sensitivity d/d ln p is not defined")
    if len(set(names)) != len(names):
        raise DesignError(f"a parameter is named twice in {', '.join(names)}")


def scaled(params: Parameters, name: str, factor: float) -> Parameters:
    return params.replace(**{name: getattr(params, name) * factor})


@dataclass(frozen=True)
class Sensitivities:
    """``dQ/d ln p`` for each parameter (an array over the quantity's points)."""

    spec: QuantitySpec
    parameters: dict[str, float]
    values: np.ndarray
    derivatives: dict[str, np.ndarray]
    method: str
    step: float

    def to_dict(self) -> dict:
        scalar = self.spec.name == "z_disc"
        out = self.spec.as_dict()
        out.update({"method": self.method, "step_ln_p": self.step, "parameters": self.parameters,
                    "values": float(self.values[0]) if scalar else self.values.tolist(),
                    "sensitivities": {k: float(v[0]) if scalar else v.tolist() for k, v in self.derivatives.items()},
                    "sensitivity_unit": f"{self.spec.unit} per unit of ln p"})
        return out

    def plot(self, ax=None):
        from conedea.design.plots import sensitivity_figure

        return sensitivity_figure(self, ax)


def sensitivities(params: Parameters, spec: QuantitySpec, names: list[str], method: str = "auto",
                  workers: int | None = None, dask_address: str | None = None) -> Sensitivities:
    """``dQ/d ln p`` of ``spec`` for each parameter of ``names``."""
    check_parameters(params, names)
    if method not in METHODS:
        raise DesignError(f"unknown method '{method}' (choose {', '.join(METHODS)})")
    if method == "auto":
        method = "direct" if spec.name in ("z_disc", "modes") else "central"
    if method == "direct" and spec.name not in ("z_disc", "modes"):
        raise DesignError(f"the direct method applies to z_disc and modes, not to {spec.name} (use central)")
    h = STEP[spec.name]
    eq = bias_equilibrium(params, spec.bias)
    nominal = evaluate(params, spec, start=eq, warn=True)
    if method == "direct":
        derivatives = _direct(params, spec, names, eq, h)
    elif spec.name == "thd":  # seconds a point: worth processes
        tasks = [(scaled(params, name, math.exp(s * h)).as_dict(), spec) for name in names for s in (1, -1)]
        rows = values_or_raise(run_tasks(tasks, workers, dask_address), "a finite-difference evaluation failed")
        derivatives = {name: (rows[2 * i] - rows[2 * i + 1]) / (2 * h) for i, name in enumerate(names)}
    else:
        derivatives = {name: (evaluate(scaled(params, name, math.exp(h)), spec, start=eq)
                              - evaluate(scaled(params, name, math.exp(-h)), spec, start=eq)) / (2 * h)
                       for name in names}
    return Sensitivities(spec, {k: getattr(params, k) for k in names}, nominal, derivatives, method, h)


def _direct(params: Parameters, spec: QuantitySpec, names: list[str], eq, h: float) -> dict[str, np.ndarray]:
    model, q, V = eq.model, eq.q, spec.bias
    K = eq.stiffness()
    out: dict[str, np.ndarray] = {}
    if spec.name == "modes":
        md = modes(linearize(model, V, 0.0, start=eq), count=min(spec.count + 1, model.N))
        f = md.frequencies_hz
        if np.any(np.diff(f[:spec.count + 1]) < 1e-6 * f[1:spec.count + 1]):
            raise DesignError("two eigenfrequencies coincide: their derivatives do not exist (use --method central)")
        phi, lam = md.shapes[:, :spec.count], (2 * np.pi * f[:spec.count]) ** 2
    for name in names:
        up, down = ConeDEA(scaled(params, name, math.exp(h))), ConeDEA(scaled(params, name, math.exp(-h)))
        dg = (up.potential(q, V, 0.0, want_hessian=False)[1] - down.potential(q, V, 0.0, want_hessian=False)[1]) / (2 * h)
        dq = -K.solve(dg)
        if spec.name == "z_disc":
            out[name] = np.array([dq[model.disc]])
            continue
        dK = (up.potential(q + h * dq, V, 0.0)[2].toarray() - down.potential(q - h * dq, V, 0.0)[2].toarray()) / (2 * h)
        dM = (up.mass.toarray() - down.mass.toarray()) / (2 * h)
        dlam = np.einsum("ij,ij->j", phi, dK @ phi) - lam * np.einsum("ij,ij->j", phi, dM @ phi)
        out[name] = dlam / (8 * np.pi**2 * f[:spec.count])
    return out
