r"""Identify parameters from a measured SPL curve or electrical admittance.

With ``x = ln p`` for the parameters varied, the residual at the measured frequencies ``f_i`` is

    e_i(x) = L_model(f_i; x) - L_meas(f_i)          (levels in dB: SPL re 20 uPa, or |Y| re 1 S)
    r_i(x) = w_i e_i(x),   w_i^2 = (ln f_{i+1} - ln f_{i-1}) / 2 / mean(...)   (trapezoid weights in ln f)

so that a curve sampled densely at high frequencies is not fitted there alone; with the phase
(``use_phase``) a second block ``w_i (20/ln 10) wrap(phi_model - phi_meas)`` (radians scaled to dB
per neper) joins it, the model's phase taken with the delay ``h_r/c0`` to the baffle plane removed.
:func:`scipy.optimize.least_squares` (trust region reflective, bounds in ``x``) minimises
``sum r_i^2`` from several starts (the nominal set and ``starts - 1`` points drawn uniformly in the
box with a seeded generator) and keeps the best.

Error bars: for independent errors of equal variance ``s^2 = sum e_i^2 / (m - k)``, the covariance
of the weighted estimate is the sandwich ``(J^T W J)^-1 J^T W^2 J (J^T W J)^-1 s^2`` with
``J = de/dx`` and ``W = diag(w^2)``; ``sigma_p = p sigma_x`` and the 95 % interval is
``p exp(+-1.96 sigma_x)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from conedea_plant import ConedeaError, Parameters

from conedea.design.measurement import Measurement
from conedea.design.quantities import DesignError, bias_equilibrium
from conedea.design.sensitivity import check_parameters

KINDS = ("spl", "admittance")
DEFAULT_SPAN = 5.0  # default bounds: p0 / 5 .. 5 p0 (within the parameter table's bounds)


def model_level(params: Parameters, kind: str, f: np.ndarray, bias: float, amplitude: float,
                start=None) -> tuple[np.ndarray, np.ndarray]:
    """The model's level [dB] and phase [rad] at ``f`` (SPL for ``amplitude``; |Y| re 1 S)."""
    from conedea.analysis.linear import LinearPlant
    from conedea_plant.linear import linearize
    from conedea_plant.radiator import spl

    eq = bias_equilibrium(params, bias, start)
    plant = LinearPlant(linearize(eq.model, bias, 0.0, start=eq))
    omega = 2 * np.pi * f
    if kind == "spl":
        h = plant.pressure_per_volt(omega) * amplitude * np.exp(1j * omega * params.h_r / params.c0)
        return spl(h), np.angle(h)
    resp = plant.admittance_response(f)
    y = np.asarray(getattr(resp, "frdata", None) if hasattr(resp, "frdata") else resp.fresp)[0, 0]
    return 20 * np.log10(np.abs(y)), np.angle(y)


def _weights(f: np.ndarray) -> np.ndarray:
    lf = np.log(f)
    w2 = np.gradient(lf) if f.size > 1 else np.ones(1)
    return np.sqrt(w2 / w2.mean())


@dataclass(frozen=True)
class FitResult:
    kind: str
    names: list[str]
    nominal: dict[str, float]
    fitted: Parameters
    standard_errors: dict[str, float]
    intervals_95: dict[str, tuple[float, float]]
    rms_residual_db: float
    measurement: Measurement
    fitted_level_db: np.ndarray
    nominal_level_db: np.ndarray
    starts: int
    evaluations: int

    def to_dict(self) -> dict:
        return {"kind": self.kind, "parameters": {k: getattr(self.fitted, k) for k in self.names},
                "nominal": self.nominal, "standard_errors": self.standard_errors,
                "confidence_intervals_95": {k: list(v) for k, v in self.intervals_95.items()},
                "residual_rms_db": self.rms_residual_db, "starts": self.starts, "evaluations": self.evaluations,
                "frequencies_hz": self.measurement.frequency_hz.tolist(),
                "measured_db": self.measurement.value.tolist() if self.kind == "spl"
                else (20 * np.log10(self.measurement.value)).tolist(),
                "fitted_db": self.fitted_level_db.tolist(), "source": self.measurement.source}

    def plot(self, ax=None):
        from conedea.design.plots import fit_figure

        return fit_figure(self, ax)


def _bounds(params: Parameters, names: list[str], bounds: dict[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = [], []
    for name in names:
        p0 = getattr(params, name)
        a, b = bounds.get(name, (p0 / DEFAULT_SPAN, p0 * DEFAULT_SPAN) if p0 > 0 else (p0 * DEFAULT_SPAN, p0 / DEFAULT_SPAN))
        if not (0 < a < b) and not (a < b < 0):
            raise DesignError(f"the bounds of {name} ({a:g}:{b:g}) must be ordered and of one sign (the fit varies ln |p|)")
        if not a <= p0 <= b:
            raise DesignError(f"the starting value {name} = {p0:g} lies outside its bounds {a:g}:{b:g}")
        lo.append(math.log(abs(a)) if p0 > 0 else math.log(abs(b)))
        hi.append(math.log(abs(b)) if p0 > 0 else math.log(abs(a)))
    return np.array(lo), np.array(hi)


def fit(params: Parameters, meas: Measurement, names: list[str], kind: str = "spl", bias: float = 1500.0,
        amplitude: float = 200.0, bounds: dict[str, tuple[float, float]] | None = None, starts: int = 4,
        use_phase: bool = False, seed: int = 0) -> FitResult:
    """The parameters ``names`` that fit ``meas`` best (see the module docstring)."""
    if kind not in KINDS:
        raise DesignError(f"unknown kind '{kind}' (choose {', '.join(KINDS)})")
    check_parameters(params, names)
    if use_phase and meas.phase_deg is None:
        raise DesignError(f"{meas.source} has no phase column: fit without --use-phase")
    if meas.frequency_hz.size <= len(names):
        raise DesignError(f"{meas.frequency_hz.size} points cannot determine {len(names)} parameters")
    if kind == "admittance" and np.any(meas.value <= 0):
        raise DesignError("an admittance magnitude must be > 0 S")
    f = meas.frequency_hz
    target = meas.value if kind == "spl" else 20 * np.log10(meas.value)
    w = _weights(f)
    sign = np.array([1.0 if getattr(params, k) > 0 else -1.0 for k in names])
    lo, hi = _bounds(params, names, bounds or {})
    start_eq = bias_equilibrium(params, bias)
    count = [0]

    def errors(x):
        count[0] += 1
        trial = params.replace(**{k: float(s * math.exp(v)) for k, s, v in zip(names, sign, x)})
        try:
            level, phase = model_level(trial, kind, f, bias, amplitude, start_eq)
        except ConedeaError:
            return np.full(f.size * (2 if use_phase else 1), 1e3)  # no equilibrium there: far off
        e = level - target
        if use_phase:
            dphi = np.angle(np.exp(1j * (phase - np.radians(meas.phase_deg))))
            e = np.concatenate([e, 20 / math.log(10) * dphi])
        return e

    ww = np.concatenate([w, w]) if use_phase else w
    x0s = [np.log(np.abs([getattr(params, k) for k in names]))]
    rng = np.random.default_rng(seed)
    x0s += [rng.uniform(lo, hi) for _ in range(max(0, starts - 1))]
    best = None
    for x0 in x0s:
        res = so.least_squares(lambda x: ww * errors(x), np.clip(x0, lo, hi), bounds=(lo, hi), x_scale=1.0,
                               diff_step=1e-4, xtol=1e-10, ftol=1e-10)
        if best is None or res.cost < best.cost:
            best = res
    x = best.x
    e = errors(x)
    J = best.jac / ww[:, None]  # de/dx
    m, k = e.size, len(names)
    s2 = float(e @ e) / max(1, m - k)
    W = ww**2
    A = J.T @ (W[:, None] * J)
    try:
        Ainv = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        raise DesignError(f"the measurement does not determine {', '.join(names)} together (singular fit)") from None
    cov = Ainv @ (J.T @ ((W**2)[:, None] * J)) @ Ainv * s2
    sx = np.sqrt(np.maximum(np.diag(cov), 0.0))
    fitted = params.replace(**{kk: float(s * math.exp(v)) for kk, s, v in zip(names, sign, x)})
    se = {kk: abs(getattr(fitted, kk)) * float(sxi) for kk, sxi in zip(names, sx)}
    ci = {kk: tuple(sorted((float(s * math.exp(v - 1.96 * sxi)), float(s * math.exp(v + 1.96 * sxi)))))
          for kk, s, v, sxi in zip(names, sign, x, sx)}
    fitted_level = model_level(fitted, kind, f, bias, amplitude, start_eq)[0]
    nominal_level = model_level(params, kind, f, bias, amplitude, start_eq)[0]
    rms = float(np.sqrt(np.mean((fitted_level - target) ** 2)))
    return FitResult(kind, names, {kk: getattr(params, kk) for kk in names}, fitted, se, ci, rms, meas,
                     fitted_level, nominal_level, len(x0s), count[0])
