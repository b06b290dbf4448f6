r"""An audio file (WAV: PCM 8, 16, 24 or 32 bit, or float, any sample rate, channels averaged),
normalised to full scale, resampled to any time by linear interpolation between samples and mapped
onto the voltage like Eq. 21 or Eq. 22 (setting ``mapping``); the bias ``V0`` alone outside it.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .base import MAPPING, SINE, SQUARE_ROOTED, Drive, DriveError, Setting, map_signal, square_root_problem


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


class Wav(Drive):
    name = "wav"
    title = "audio file (WAV) s(t) in [-1, 1], sine (Eq. 21) or square-rooted (Eq. 22) mapping"
    settings = (Setting("file", "file", "", "", "path of the WAV file", "file", required=True), MAPPING)
    fmu_model = "ConeDEADriverWav"

    file: str
    mapping: int
    signal: AudioSignal

    @classmethod
    def relation_problems(cls, values):
        problem = square_root_problem(values["V0"], values["Va"]) if values["mapping"] == SQUARE_ROOTED else None
        return [problem] if problem else []

    def prepare(self, model) -> None:
        self.signal = read_wav(self.file)

    def voltage(self, t: float) -> float:
        return audio(t, self.signal, self.V0, self.Va, self.t_start, self.mapping)
