r"""Design optimisation: the parameters ``names`` (varied as ``x = ln p`` within bounds) that make

- ``flat-spl``: the flattest SPL over the band, ``J = std_i L_i`` (the standard deviation of the
  dB curve over log-spaced frequencies, Eq. 15);
- ``max-spl``: the loudest, ``J = -mean_i L_i``;
- ``min-thd``: the lowest distortion at the level ``(V0, Va)``, ``J = mean_i THD_i`` (Eq. 20, over a
  few log-spaced frequencies),

subject to constraints that keep the design real, all evaluated at the top of the drive
``V_top = V0 + Va``:

- a stable equilibrium exists there (``EquilibriumError`` counts as violated), with
  ``c_stab = lambda_min(K) / lambda_min(K_nominal) >= 0`` (``K`` of Eq. 18, positive definite);
- every element keeps its tension: ``c_tension = min_k min(s1_k, s2_k) / s_ref >= 0``
  (the loss-of-tension check of the statics, ``s_ref`` the nominal minimum);
- where ``E_b`` is set, the breakdown margin ``c_break = 1 - max_k (V lambda1 lambda2 / t0) / E_b >= 0``.

:func:`scipy.optimize.minimize` (SLSQP) runs on ``x``; the objective's gradient comes from the
sensitivities (:mod:`.sensitivity`: ``dJ/dx_j = sum_i (dJ/dL_i) dL_i/d ln p_j``), the constraints'
from central differences. A constraint is reported active where it ends within 1e-3 of its bound,
a bound where ``x`` ends within 1e-6 of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from conedea_plant import ConedeaError, Parameters

from conedea.design.fit import _bounds
from conedea.design.quantities import DesignError, QuantitySpec, bias_equilibrium, evaluate
from conedea.design.sensitivity import check_parameters, sensitivities

OBJECTIVES = ("flat-spl", "max-spl", "min-thd")
THD_POINTS = 5


@dataclass(frozen=True)
class DesignResult:
    objective: str
    names: list[str]
    before: Parameters
    after: Parameters
    objective_before: float
    objective_after: float
    spec: QuantitySpec
    curve_before: np.ndarray
    curve_after: np.ndarray
    constraints: dict[str, float]
    active: list[str]
    iterations: int
    message: str

    def to_dict(self) -> dict:
        unit = "dB" if self.objective != "min-thd" else "ratio"
        figure = -1.0 if self.objective == "max-spl" else 1.0  # the mean SPL itself, not its negative
        return {"objective": self.objective, "objective_unit": unit,
                "objective_sense": "maximise" if self.objective == "max-spl" else "minimise",
                "objective_before": figure * self.objective_before, "objective_after": figure * self.objective_after,
                "parameters_before": {k: getattr(self.before, k) for k in self.names},
                "parameters_after": {k: getattr(self.after, k) for k in self.names},
                "constraints_after": self.constraints, "active_constraints": self.active,
                "frequencies_hz": list(self.spec.frequencies), "curve_unit": self.spec.unit,
                "curve_before": self.curve_before.tolist(), "curve_after": self.curve_after.tolist(),
                "iterations": self.iterations, "optimiser": self.message}

    def plot(self, ax=None):
        from conedea.design.plots import design_figure

        return design_figure(self, ax)


def _objective_value(objective: str, values: np.ndarray) -> float:
    if objective == "flat-spl":
        return float(np.std(values))
    if objective == "max-spl":
        return float(-np.mean(values))
    return float(np.mean(values))


def _objective_gradient(objective: str, values: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``dJ/dx`` from ``d[j] = dL/d ln p_j`` (one row per parameter)."""
    if objective == "flat-spl":
        std = np.std(values)
        return (d @ (values - values.mean())) / (values.size * std) if std > 0 else np.zeros(d.shape[0])
    if objective == "max-spl":
        return -d.mean(axis=1)
    return d.mean(axis=1)


def constraint_values(params: Parameters, top: float, reference: dict[str, float] | None = None) -> dict[str, float]:
    """The constraints of the module docstring at ``V_top`` (``-1`` each where no equilibrium exists)."""
    try:
        eq = bias_equilibrium(params, top)
    except ConedeaError:
        keys = ["stability", "tension"] + (["breakdown"] if _breakdown_field(params) else [])
        return {k: -1.0 for k in keys}
    model = eq.model
    lam = float(np.linalg.eigvalsh(eq.stiffness().toarray())[0])
    s1, s2 = model.element_stresses(eq.q, top)
    smin = float(min(np.min(s1), np.min(s2)))
    ref = reference or {"stability": abs(lam), "tension": abs(smin)}
    out = {"stability": lam / ref["stability"], "tension": smin / ref["tension"]}
    if _breakdown_field(params):
        l1, l2 = model.stretches(eq.q)
        out["breakdown"] = 1.0 - float(np.max(top * l1 * l2 / params.t0)) / float(params.E_b)
    return out


def _breakdown_field(params: Parameters) -> bool:
    e_b = getattr(params, "E_b", None)
    return e_b is not None and math.isfinite(e_b) and e_b > 0


def design(params: Parameters, objective: str, names: list[str], fmin: float, fmax: float, bias: float = 1500.0,
           amplitude: float = 200.0, points: int = 60, bounds: dict[str, tuple[float, float]] | None = None,
           max_iterations: int = 30) -> DesignResult:
    """Optimise ``names`` for ``objective`` over ``[fmin, fmax]`` (see the module docstring)."""
    if objective not in OBJECTIVES:
        raise DesignError(f"unknown objective '{objective}' (choose {', '.join(OBJECTIVES)})")
    if not (0 < fmin < fmax):
        raise DesignError(f"the band needs 0 < fmin < fmax (got {fmin:g} .. {fmax:g} Hz)")
    check_parameters(params, names)
    name = "thd" if objective == "min-thd" else "spl"
    freqs = np.geomspace(fmin, fmax, THD_POINTS if name == "thd" else points)
    spec = QuantitySpec(name, bias=bias, amplitude=amplitude, frequencies=tuple(freqs.tolist()))
    top = bias + amplitude
    lo, hi = _bounds(params, names, bounds or {})
    sign = np.array([1.0 if getattr(params, k) > 0 else -1.0 for k in names])
    ref_raw = constraint_values(params, top, {"stability": 1.0, "tension": 1.0})
    if min(ref_raw.values()) <= 0:
        raise DesignError(f"the starting design has no stable, tensioned equilibrium at V0 + Va = {top:g} V: "
                          "lower the bias or the amplitude")
    reference = {"stability": ref_raw["stability"], "tension": ref_raw["tension"]}

    def at(x) -> Parameters:
        return params.replace(**{k: float(s * math.exp(v)) for k, s, v in zip(names, sign, x)})

    cache: dict[bytes, tuple[float, np.ndarray]] = {}

    def value_and_grad(x):
        key = np.asarray(x).tobytes()
        if key not in cache:
            try:
                sens = sensitivities(at(x), spec, names)
            except ConedeaError:
                cache[key] = (1e6, np.zeros(len(names)))
            else:
                d = np.array([sens.derivatives[k] for k in names])
                cache[key] = (_objective_value(objective, sens.values), _objective_gradient(objective, sens.values, d))
        return cache[key]

    def constraints(x):
        return np.array(list(constraint_values(at(x), top, reference).values()))

    x0 = np.log(np.abs([getattr(params, k) for k in names]))
    res = so.minimize(lambda x: value_and_grad(x)[0], x0, jac=lambda x: value_and_grad(x)[1], method="SLSQP",
                      bounds=list(zip(lo, hi)), constraints=[{"type": "ineq", "fun": constraints}],
                      options={"maxiter": max_iterations, "ftol": 1e-9})
    after = at(res.x)
    final = constraint_values(after, top, reference)
    active = [k for k, v in final.items() if abs(v) < 1e-3]
    active += [f"{k} at its {'lower' if abs(x - l) < 1e-6 else 'upper'} bound" for k, x, l, h in zip(names, res.x, lo, hi)
               if abs(x - l) < 1e-6 or abs(x - h) < 1e-6]
    eq0 = bias_equilibrium(params, bias)
    before_curve = evaluate(params, spec, start=eq0)
    after_curve = evaluate(after, spec, start=eq0)
    return DesignResult(objective, names, params, after, _objective_value(objective, before_curve),
                        _objective_value(objective, after_curve), spec, before_curve, after_curve, final, active,
                        int(res.nit), str(res.message))
