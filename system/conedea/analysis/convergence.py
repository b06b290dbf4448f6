r"""A converged answer with an error bar: refinement in the number of elements, observed order and
Richardson extrapolation.

A quantity ``v(n)`` (a scalar or a vector: the disc position, the eigenfrequencies, an SPL curve,
a THD) is computed for ``n_k = n_0 2^k``. With the differences ``d_k = v_k - v_{k-1}`` (max norm):

    observed order      p_k = log2(|d_{k-1}| / |d_k|)
    error of v_k        e_k = F_s |d_k| / (2^p - 1)          (Roache's grid convergence index)
    extrapolation       v_R = v_k + d_k / (2^p - 1)          (Richardson, order p)

In the asymptotic range (``|p_k - 2| <= 0.5``: the elements are second order, tests/
test_convergence.py and tests/test_periodic_banded.py) ``p = p_k`` and ``F_s = 1.25``; outside it
(fewer than three levels, or an order far from 2) ``F_s = 3`` with ``p = 2``, or with the observed
order where that is smaller (slower convergence, a larger estimate), and no extrapolation. The
extrapolated value is the answer when its own estimate, the change of the extrapolation from the
previous level ``|v_R,k - v_R,k-1|``, is the smaller one. Refinement stops at the first level (of at
least three) whose estimate meets the target; relative errors are taken against ``|v|_inf``, an SPL
curve's in dB.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from conedea_plant import ConedeaError, ConedeaWarning

THEORETICAL_ORDER = 2.0
ASYMPTOTIC_BAND = 0.5
SAFETY_ASYMPTOTIC, SAFETY_OTHERWISE = 1.25, 3.0
MIN_LEVELS = 3


class AccuracyWarning(ConedeaWarning):
    """The target was not reached within the largest number of elements tried."""


class ConvergenceError(ConedeaError, ValueError):
    """Bad settings of a refinement."""


@dataclass
class Level:
    elements: int
    values: np.ndarray
    seconds: float


@dataclass
class Converged:
    """The answer of a refinement: ``value`` with its ``error_estimate`` (relative, or dB)."""

    value: np.ndarray
    error_estimate: float
    extrapolated: bool
    observed_order: float | None
    elements: int  # the finest level
    levels: list[Level] = field(default_factory=list)
    reached: bool = True

    def summary(self) -> dict:
        return {"error_estimate": self.error_estimate, "extrapolated": self.extrapolated,
                "observed_order": self.observed_order, "elements": self.elements, "reached": self.reached,
                "levels": [{"elements": lv.elements, "seconds": lv.seconds,
                            "value": lv.values.tolist() if lv.values.size <= 8 else lv.values[:8].tolist()}
                           for lv in self.levels]}


def _norm(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else 0.0


def assess(levels: list[Level], relative: bool = True) -> Converged:
    """Error estimate and (where it is the better answer) the extrapolated value of the finest level."""
    v = [np.asarray(lv.values, dtype=float) for lv in levels]
    m = min(x.size for x in v)
    v = [x[:m] for x in v]
    finest = v[-1]
    scale = max(_norm(finest), 1e-300) if relative else 1.0
    if len(v) < 2:
        return Converged(finest, math.inf, False, None, levels[-1].elements, list(levels))
    d = finest - v[-2]
    p_obs = None
    if len(v) >= 3:
        prev = _norm(v[-2] - v[-3])
        last = _norm(d)
        p_obs = math.log2(prev / last) if prev > 0 and last > 0 else (math.inf if last == 0 else None)
    asymptotic = p_obs is not None and abs(p_obs - THEORETICAL_ORDER) <= ASYMPTOTIC_BAND
    if asymptotic:
        p, fs = p_obs, SAFETY_ASYMPTOTIC
    else:
        p = THEORETICAL_ORDER if p_obs is None or not math.isfinite(p_obs) else max(0.5, min(p_obs, THEORETICAL_ORDER))
        fs = SAFETY_OTHERWISE
    estimate = fs * _norm(d) / (2.0**p - 1.0) / scale
    result = Converged(finest, estimate, False, p_obs, levels[-1].elements, list(levels))
    if asymptotic and len(v) >= 4:
        previous = assess(levels[:-1], relative)
        if previous.observed_order is not None and abs(previous.observed_order - THEORETICAL_ORDER) <= ASYMPTOTIC_BAND:
            v_r = finest + d / (2.0**p - 1.0)
            v_r_prev = v[-2] + (v[-2] - v[-3]) / (2.0**previous.observed_order - 1.0)
            est_r = _norm(v_r - v_r_prev) / scale
            if est_r < estimate:
                result = Converged(v_r, est_r, True, p_obs, levels[-1].elements, list(levels))
    return result


def refine(compute: Callable[[int], np.ndarray], target: float, start: int, largest: int, relative: bool = True,
           progress: Callable[[str], None] | None = None) -> Converged:
    """Double the elements from ``start`` until the error estimate meets ``target`` (relative, or in
    the quantity's units if not ``relative``); at ``largest`` stop with :class:`AccuracyWarning`."""
    if not (math.isfinite(target) and target > 0):
        raise ConvergenceError(f"accuracy target {target} must be > 0")
    if not 1 <= start <= largest:
        raise ConvergenceError(f"start = {start} elements must lie in 1 .. {largest}")
    levels: list[Level] = []
    n = start
    while True:
        t = time.perf_counter()
        values = np.atleast_1d(np.asarray(compute(n), dtype=float))
        levels.append(Level(n, values, time.perf_counter() - t))
        result = assess(levels, relative)
        if progress is not None:
            progress(f"n = {n}: error estimate {result.error_estimate:.3g}")
        if len(levels) >= MIN_LEVELS and result.error_estimate <= target:
            return result
        if 2 * n > largest:
            import warnings

            warnings.warn(AccuracyWarning(
                f"accuracy {target:g} not reached: error estimate {result.error_estimate:.3g} at n = {n} "
                f"elements, the largest tried (bound {largest})"), stacklevel=2)
            result.reached = False
            return result
        n *= 2
