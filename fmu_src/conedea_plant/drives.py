r"""Driving voltages (Sect. 4.2, Eqs. 21-22): sine, square-rooted sine, logarithmic sweep, audio file.

Every drive maps a normalised signal ``s(t)`` in [-1, 1] onto the voltage with the bias ``V0`` and
the amplitude ``Va`` [V] in one of two ways:

    SINE (Eq. 21):          V = V0 + Va s
    SQUARE_ROOTED (Eq. 22): V = sqrt(V0^2 + Va^2 + 2 V0 Va s)      (V^2 is then affine in s)

With ``s = sin(2 pi f (t - t_start))`` these are Eqs. 21 and 22. Before ``t_start`` (and after the
end of a sweep or of an audio file) the drive holds the bias ``V0`` alone, so that a speaker started
at its bias equilibrium is at rest until the drive starts.

- logarithmic sweep: ``s = sin(phi(tau))``, ``phi = 2 pi f1 T / ln(f2/f1) (exp(tau ln(f2/f1)/T) - 1)``,
  ``tau = t - t_start`` in ``[0, T]`` (instantaneous frequency ``f1 (f2/f1)^(tau/T)``);
- audio file: a WAV file (PCM 8, 16, 24 or 32 bit, or float, any sample rate, channels averaged),
  normalised to full scale, resampled to any time by linear interpolation between samples.

Pure Python ``math`` (no NumPy) in the per-sample functions: a driver FMU computes one value per
communication step and NumPy's per-call overhead would dominate.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .errors import ConedeaError

SINE, SQUARE_ROOTED = 1, 2
MAPPINGS = {SINE: "sine (Eq. 21)", SQUARE_ROOTED: "square-rooted sine (Eq. 22)"}


#: the square-rooted drive stands in for the sine drive of the same V0 and Va: it keeps its range
#: of V^2, [(V0 - Va)^2, (V0 + Va)^2], only for Va <= V0 (beyond, V no longer reaches V0 - Va < 0)
SQUARE_ROOT_RANGE = ("Va = {Va:g} V exceeds V0 = {V0:g} V: the square-rooted drive (Eq. 22) needs Va <= V0 "
                     "(only then does it span the sine drive's range of V^2, from (V0 - Va)^2 to (V0 + Va)^2)")


class DriveError(ConedeaError, ValueError):
    """A drive that cannot produce a voltage: bad parameter, missing or unreadable audio file."""


def check_drive(V0: float, Va: float, mapping: int = SINE, **frequencies: float) -> None:
    """Raise :class:`DriveError` naming every bad drive parameter."""
    problems = []
    for name, x in (("V0", V0), ("Va", Va)):
        if not math.isfinite(x) or x < 0.0:
            problems.append(f"{name} = {x} V violates {name} >= 0 (finite)")
    if mapping not in MAPPINGS:
        problems.append(f"mapping = {mapping} is not one of {', '.join(f'{k} ({v})' for k, v in MAPPINGS.items())}")
    elif mapping == SQUARE_ROOTED and not problems and Va > V0:
        problems.append(SQUARE_ROOT_RANGE.format(Va=Va, V0=V0))
    for name, x in frequencies.items():
        if not (math.isfinite(x) and x > 0.0):
            problems.append(f"{name} = {x} violates {name} > 0 (finite)")
    if problems:
        raise DriveError("; ".join(problems))


def map_signal(s: float, V0: float, Va: float, mapping: int) -> float:
    """The voltage [V] of the normalised signal ``s`` (Eq. 21 or Eq. 22)."""
    if mapping == SINE:
        return V0 + Va * s
    return math.sqrt(max(V0 * V0 + Va * Va + 2.0 * V0 * Va * s, 0.0))


def sine(t: float, V0: float, Va: float, f: float, t_start: float = 0.0) -> float:
    """Eq. 21: ``V0 + Va sin(2 pi f (t - t_start))`` [V] from ``t_start``, ``V0`` before."""
    if t < t_start:
        return V0
    return V0 + Va * math.sin(2.0 * math.pi * f * (t - t_start))


def square_rooted_sine(t: float, V0: float, Va: float, f: float, t_start: float = 0.0) -> float:
    """Eq. 22: ``sqrt(V0^2 + Va^2 + 2 V0 Va sin(2 pi f (t - t_start)))`` [V] from ``t_start``."""
    if t < t_start:
        return V0
    return map_signal(math.sin(2.0 * math.pi * f * (t - t_start)), V0, Va, SQUARE_ROOTED)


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


class AudioSignal:
    """A normalised audio signal read from a WAV file: ``s(t)`` in [-1, 1], 0 outside the file."""

    def __init__(self, samples: np.ndarray, sample_rate: float, source: str = "the signal"):
        samples = np.asarray(samples, dtype=float)
        if samples.ndim != 1 or samples.size == 0:
            raise DriveError(f"{source} has no samples")
        if not np.all(np.isfinite(samples)):
            bad = int(np.flatnonzero(~np.isfinite(samples))[0])
            raise DriveError(f"{source}: sample {bad} is not finite ({samples[bad]})")
        peak = float(np.max(np.abs(samples)))
        if peak > 1.0 + 1e-12:
            raise DriveError(f"{source}: samples reach {peak:.6g}, beyond full scale 1 (the mapping needs |s| <= 1)")
        if not (math.isfinite(sample_rate) and sample_rate > 0):
            raise DriveError(f"{source}: sample rate {sample_rate} Hz is not positive")
        self.samples = samples
        self._last = samples.size - 1
        self.sample_rate = float(sample_rate)
        self.duration = samples.size / self.sample_rate

    def __call__(self, tau: float) -> float:
        """``s`` at ``tau`` [s] after the start: linear interpolation, 0 outside the samples."""
        x = tau * self.sample_rate
        last = self._last
        if x < 0.0 or x > last:
            return 0.0
        j = int(x)
        if j >= last:
            return float(self.samples[last])
        w = x - j
        return (1.0 - w) * float(self.samples[j]) + w * float(self.samples[j + 1])


def read_wav(path: str | Path) -> AudioSignal:
    """Read a WAV file into a normalised :class:`AudioSignal`, with errors naming the file."""
    from scipy.io import wavfile

    if not str(path).strip():
        raise DriveError("no audio file given (the parameter 'file' is empty)")
    path = Path(path)
    if path.is_dir():
        raise DriveError(f"audio file '{path}' is a folder, not a WAV file")
    if not path.is_file():
        raise DriveError(f"audio file '{path}' does not exist")
    try:
        with warnings.catch_warnings():  # scipy warns of chunks it skips; the samples are checked below
            warnings.simplefilter("ignore", wavfile.WavFileWarning)
            rate, data = wavfile.read(str(path))
    except Exception as exc:  # scipy raises ValueError or others for a bad RIFF/WAVE file
        raise DriveError(f"audio file '{path}' is not a readable WAV file: {exc}") from None
    data = np.asarray(data)
    if data.size == 0:
        raise DriveError(f"audio file '{path}' has no samples")
    if np.issubdtype(data.dtype, np.integer):
        if data.dtype == np.uint8:
            data = (data.astype(float) - 128.0) / 128.0
        else:
            data = data.astype(float) / float(2 ** (8 * data.dtype.itemsize - 1))
    else:
        data = data.astype(float)
    if data.ndim == 2:
        data = data.mean(axis=1)
    return AudioSignal(data, float(rate), source=f"audio file '{path}'")


def audio(t: float, signal: AudioSignal, V0: float, Va: float, t_start: float = 0.0,
          mapping: int = SINE) -> float:
    """The voltage [V] of an audio signal started at ``t_start``; the bias ``V0`` outside it."""
    tau = t - t_start
    if tau < 0.0 or tau > signal.duration:
        return V0
    return map_signal(signal(tau), V0, Va, mapping)
