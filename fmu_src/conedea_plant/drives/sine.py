r"""The sinusoidal drive of Eq. 21: ``V = V0 + Va sin(2 pi f (t - t_start))`` from ``t_start``, ``V0`` before."""

from __future__ import annotations

import math

import numpy as np

from .base import FREQUENCY, Drive, PeriodicForm


def sine(t: float, V0: float, Va: float, f: float, t_start: float = 0.0) -> float:
    """Eq. 21: ``V0 + Va sin(2 pi f (t - t_start))`` [V] from ``t_start``, ``V0`` before."""
    if t < t_start:
        return V0
    return V0 + Va * math.sin(2.0 * math.pi * f * (t - t_start))


class Sine(Drive):
    name = "sine"
    title = "sine, V = V0 + Va sin(2 pi f (t - t_start)) (Eq. 21)"
    settings = (FREQUENCY,)
    fmu_model = "ConeDEADriverSine"
    tone = True

    f: float

    def voltage(self, t: float) -> float:
        return sine(t, self.V0, self.Va, self.f, self.t_start)

    def voltages(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.where(t < self.t_start, self.V0, self.V0 + self.Va * np.sin(2.0 * np.pi * self.f * (t - self.t_start)))

    def periodic_form(self) -> PeriodicForm:
        V0, Va, f = self.V0, self.Va, self.f
        return PeriodicForm(f, lambda t: V0 + Va * np.sin(2.0 * np.pi * f * np.asarray(t, dtype=float)), (f,))
