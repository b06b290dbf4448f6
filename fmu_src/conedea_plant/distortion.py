r"""Harmonics of a periodic signal and its total harmonic distortion (Eq. 20, misprint 5 corrected).

A steady-state signal of fundamental frequency ``f`` is fitted by least squares over the samples
given (best a whole number of periods) with

    p(t) ~ P_0 + sum_{k=1}^{K} (a_k cos(2 pi k f t) + b_k sin(2 pi k f t)),    P_k = sqrt(a_k^2 + b_k^2)

which on whole periods of uniform samples is the discrete Fourier series, and for any other window
still separates the harmonics. The THD refers to the fundamental and sums from the second harmonic:

    THD = sqrt(sum_{k=2}^{K} P_k^2) / P_1,          K = 10 by default (Sect. 4.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ConedeaError


class SignalError(ConedeaError, ValueError):
    """A signal that cannot be analysed (too short, not finite, no fundamental)."""


@dataclass(frozen=True)
class Harmonics:
    """Amplitudes ``P_k`` [signal units] of the harmonics ``k = 1..K`` of ``frequency`` [Hz]."""

    frequency: float
    amplitudes: np.ndarray  # P_1 .. P_K
    phases: np.ndarray  # of the sine components: a_k cos + b_k sin = P_k sin(2 pi k f t + phase_k)
    mean: float

    @property
    def thd(self) -> float:
        """sqrt(sum_{k>=2} P_k^2) / P_1 (a fraction, not percent)."""
        if self.amplitudes[0] <= 0.0:
            raise SignalError("the fundamental is zero: the THD is undefined")
        return float(np.sqrt(np.sum(self.amplitudes[1:] ** 2)) / self.amplitudes[0])


def harmonics(t: np.ndarray, signal: np.ndarray, frequency: float, count: int = 10) -> Harmonics:
    """Least-squares harmonics 1..``count`` of ``signal`` sampled at times ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(signal, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise SignalError(f"times and samples must be 1-D of one length (got {t.shape} and {y.shape})")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(t))):
        raise SignalError("the signal contains non-finite samples")
    if not (np.isfinite(frequency) and frequency > 0):
        raise SignalError(f"frequency = {frequency} Hz must be positive")
    if y.size < 2 * count + 1:
        raise SignalError(f"{y.size} samples cannot resolve {count} harmonics (need >= {2 * count + 1})")
    periods = (t[-1] - t[0]) * frequency * y.size / (y.size - 1)  # each sample stands for one spacing
    if periods < 1.0 - 1e-9:
        raise SignalError(f"the signal spans {periods:.3g} periods of {frequency:g} Hz; at least one is needed")
    w = 2 * np.pi * frequency * np.arange(1, count + 1)
    phase = np.outer(t, w)
    basis = np.column_stack([np.ones_like(t), np.cos(phase), np.sin(phase)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    a, b = coef[1 : count + 1], coef[count + 1 :]
    return Harmonics(float(frequency), np.hypot(a, b), np.arctan2(a, b), float(coef[0]))


def thd(t: np.ndarray, signal: np.ndarray, frequency: float, count: int = 10) -> float:
    """THD of Eq. 20 (corrected) from the first ``count`` harmonics."""
    return harmonics(t, signal, frequency, count).thd
