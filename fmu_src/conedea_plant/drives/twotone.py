r"""The two-tone drive of intermodulation tests (IEC 60268-5, modulation distortion): a low tone
``f1`` and a high tone ``f2`` with the amplitude ratio ``r = Va1 / Va2`` (4:1 by default), on the
bias ``V0`` (the sine mapping of Eq. 21):

    V(t) = V0 + Va1 sin(2 pi f1 tau) + Va2 sin(2 pi f2 tau),     tau = t - t_start >= 0 (V0 before),
    Va1 = Va r / (1 + r)   (the low tone f1, the larger),   Va2 = Va / (1 + r)   (the high tone f2),

so that the amplitude ``Va = Va1 + Va2`` is the peak excursion from the bias, as for the sine drive
(the peak voltage is ``V0 + Va``). Settings: ``f1 < f2`` [Hz], ``ratio`` > 0.

Periodic form: the waveform repeats with the common period of both tones, ``T = 1/f0`` with
``f0 = f1 / q`` when ``f2 / f1 = p / q`` in lowest terms; the tones are required commensurate with
``q <= MAX_DENOMINATOR`` (``f2 / f1`` within ``1e-9`` relative of such a fraction), otherwise the
periodic form is refused with the nearest commensurate ``f2`` named.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from .base import Drive, DriveError, PeriodicForm, Setting

#: the largest denominator q of f2/f1 = p/q for a common period (T = q / f1)
MAX_DENOMINATOR = 16


def two_tone(t: float, V0: float, Va1: float, Va2: float, f1: float, f2: float, t_start: float = 0.0) -> float:
    """``V0 + Va1 sin(2 pi f1 tau) + Va2 sin(2 pi f2 tau)`` [V], ``tau = t - t_start``; ``V0`` before."""
    if t < t_start:
        return V0
    tau = t - t_start
    return V0 + Va1 * math.sin(2.0 * math.pi * f1 * tau) + Va2 * math.sin(2.0 * math.pi * f2 * tau)


def common_frequency(f1: float, f2: float) -> tuple[float, int, int]:
    """``(f0, p, q)`` with ``f2 / f1 = p / q`` in lowest terms, ``f0 = f1 / q``; DriveError if
    ``f2 / f1`` is no fraction with ``q <= MAX_DENOMINATOR``."""
    ratio = Fraction(f2 / f1).limit_denominator(MAX_DENOMINATOR)
    if abs(float(ratio) * f1 - f2) > 1e-9 * f2:
        raise DriveError(f"f2 / f1 = {f2:g} / {f1:g} is not a fraction p/q with q <= {MAX_DENOMINATOR}: the tones "
                         f"have no common period (the nearest commensurate f2 is {float(ratio) * f1:.10g} Hz)")
    return f1 / ratio.denominator, ratio.numerator, ratio.denominator


class TwoTone(Drive):
    name = "twotone"
    title = "two tones, V = V0 + Va1 sin(2 pi f1 (t - t_start)) + Va2 sin(2 pi f2 (t - t_start)), Va1 = ratio Va2, Va1 + Va2 = Va"
    settings = (Setting("f1", "f1", "Hz", 250.0, "frequency of the low tone (the larger amplitude Va1)", required=True),
                Setting("f2", "f2", "Hz", 2125.0, "frequency of the high tone (amplitude Va2 = Va1 / ratio)", required=True),
                Setting("ratio", "ratio", "1", 4.0, "amplitude ratio Va1 / Va2 of the low to the high tone",
                        limit=1e6, limit_reason="beyond, the high tone is below a millionth of Va"))
    fmu_model = "ConeDEADriverTwoTone"

    f1: float
    f2: float
    ratio: float

    @classmethod
    def relation_problems(cls, values):
        if values["f1"] >= values["f2"]:
            return [f"f1 = {float(values['f1'])!r} Hz violates f1 < f2 = {float(values['f2'])!r} Hz "
                    "(f1 is the low tone that modulates the high tone f2)"]
        return []

    @property
    def amplitudes(self) -> tuple[float, float]:
        """``(Va1, Va2)`` [V] of the low and the high tone."""
        return self.Va * self.ratio / (1.0 + self.ratio), self.Va / (1.0 + self.ratio)

    def voltage(self, t: float) -> float:
        Va1, Va2 = self.amplitudes
        return two_tone(t, self.V0, Va1, Va2, self.f1, self.f2, self.t_start)

    def _periodic(self, tau: np.ndarray) -> np.ndarray:
        Va1, Va2 = self.amplitudes
        tau = np.asarray(tau, dtype=float)
        return self.V0 + Va1 * np.sin(2.0 * np.pi * self.f1 * tau) + Va2 * np.sin(2.0 * np.pi * self.f2 * tau)

    def voltages(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.where(t < self.t_start, self.V0, self._periodic(t - self.t_start))

    def periodic_form(self) -> PeriodicForm:
        f0, _, _ = common_frequency(self.f1, self.f2)
        return PeriodicForm(f0, self._periodic, (self.f1, self.f2))
