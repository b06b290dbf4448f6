r"""The square-rooted sinusoidal drive of Eq. 22,
``V = sqrt(V0^2 + Va^2 + 2 V0 Va sin(2 pi f (t - t_start)))`` from ``t_start``, ``V0`` before: ``V^2``
(hence the electrostatic load of Eq. 10) is a pure tone. Needs ``Va <= V0`` (:data:`SQUARE_ROOT_RANGE`)."""

from __future__ import annotations

import math

import numpy as np

from .base import FREQUENCY, SQUARE_ROOTED, Drive, PeriodicForm, map_signal, map_signals, square_root_problem


def square_rooted_sine(t: float, V0: float, Va: float, f: float, t_start: float = 0.0) -> float:
    """Eq. 22: ``sqrt(V0^2 + Va^2 + 2 V0 Va sin(2 pi f (t - t_start)))`` [V] from ``t_start``."""
    if t < t_start:
        return V0
    return map_signal(math.sin(2.0 * math.pi * f * (t - t_start)), V0, Va, SQUARE_ROOTED)


class SquareRootedSine(Drive):
    name = "sqrt"
    title = "square-rooted sine, V = sqrt(V0^2 + Va^2 + 2 V0 Va sin(2 pi f (t - t_start))) (Eq. 22)"
    settings = (FREQUENCY,)
    fmu_model = "ConeDEADriverSqrtSine"
    tone = True

    f: float

    @classmethod
    def relation_problems(cls, values):
        problem = square_root_problem(values["V0"], values["Va"])
        return [problem] if problem else []

    def voltage(self, t: float) -> float:
        return square_rooted_sine(t, self.V0, self.Va, self.f, self.t_start)

    def voltages(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        v = map_signals(np.sin(2.0 * np.pi * self.f * (t - self.t_start)), self.V0, self.Va, SQUARE_ROOTED)
        return np.where(t < self.t_start, self.V0, v)

    def periodic_form(self) -> PeriodicForm:
        V0, Va, f = self.V0, self.Va, self.f
        return PeriodicForm(f, lambda t: map_signals(np.sin(2.0 * np.pi * f * np.asarray(t, dtype=float)),
                                                     V0, Va, SQUARE_ROOTED), (f,))
