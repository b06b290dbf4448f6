r"""A logarithmic sine sweep from ``f_start`` to ``f_stop`` over ``duration``, mapped onto the voltage
like Eq. 21 or Eq. 22 (setting ``mapping``):

    s = sin(phi(tau)),   phi = 2 pi f_start T / ln(f_stop/f_start) (exp(tau ln(f_stop/f_start)/T) - 1),

``tau = t - t_start`` in ``[0, T]`` (instantaneous frequency ``f_start (f_stop/f_start)^(tau/T)``); the
bias ``V0`` alone before and after. Not periodic.
"""

from __future__ import annotations

import math

import numpy as np

from .base import MAPPING, SINE, SQUARE_ROOTED, Drive, Setting, map_signal, map_signals, square_root_problem


def sweep_phase(tau: float, f_start: float, f_stop: float, duration: float) -> float:
    """Phase [rad] of the logarithmic sweep at ``tau`` [s] after its start."""
    if f_stop == f_start:
        return 2.0 * math.pi * f_start * tau
    rate = math.log(f_stop / f_start) / duration
    return 2.0 * math.pi * f_start * math.expm1(rate * tau) / rate


def log_sweep(t: float, V0: float, Va: float, f_start: float, f_stop: float, duration: float,
              t_start: float = 0.0, mapping: int = SINE) -> float:
    """A logarithmic sweep from ``f_start`` to ``f_stop`` [Hz] over ``duration`` [s], mapped by ``mapping``."""
    tau = t - t_start
    if tau < 0.0 or tau > duration:
        return V0
    return map_signal(math.sin(sweep_phase(tau, f_start, f_stop, duration)), V0, Va, mapping)


class Sweep(Drive):
    name = "sweep"
    title = "logarithmic sweep f_start -> f_stop over duration, sine (Eq. 21) or square-rooted (Eq. 22) mapping"
    settings = (Setting("f_start", "f_start", "Hz", 20.0, "start frequency"),
                Setting("f_stop", "f_stop", "Hz", 20000.0, "stop frequency"),
                Setting("duration", "duration", "s", 1.0, "duration of the sweep"),
                MAPPING)
    fmu_model = "ConeDEADriverSweep"

    f_start: float
    f_stop: float
    duration: float
    mapping: int

    @classmethod
    def relation_problems(cls, values):
        problem = square_root_problem(values["V0"], values["Va"]) if values["mapping"] == SQUARE_ROOTED else None
        return [problem] if problem else []

    def voltage(self, t: float) -> float:
        return log_sweep(t, self.V0, self.Va, self.f_start, self.f_stop, self.duration, self.t_start, self.mapping)

    def voltages(self, t: np.ndarray) -> np.ndarray:
        """:meth:`voltage` at an array of times: the same operations in the same order, the same
        doubles (``expm1`` from ``math``: NumPy's is 1 ulp off at times, which the phase of up to 2e4
        rad turns into 1e4 ulps of ``V``)."""
        tau = np.asarray(t, dtype=float) - self.t_start
        f_start, f_stop, duration = self.f_start, self.f_stop, self.duration
        if f_stop == f_start:
            phase = 2.0 * np.pi * f_start * tau
        else:
            rate = math.log(f_stop / f_start) / duration
            grown = np.fromiter(map(math.expm1, (rate * tau).ravel().tolist()), float, tau.size).reshape(tau.shape)
            phase = 2.0 * np.pi * f_start * grown / rate
        v = map_signals(np.sin(phase), self.V0, self.Va, self.mapping)
        return np.where((tau < 0.0) | (tau > duration), self.V0, v)
