r"""An audio file (WAV: PCM 8, 16, 24 or 32 bit, or float, any sample rate, channels averaged),
normalised to full scale, resampled to any time by linear interpolation between samples and mapped
onto the voltage like Eq. 21 or Eq. 22 (setting ``mapping``); the bias ``V0`` alone outside it.

Memory does not grow with the file: :class:`WavSignal` reads it through a window of
:data:`WINDOW` frames, moved forward as the drive's time goes on (the checks of the whole file,
peak and finiteness, read it in windows too). The data chunk's place and layout come from scipy's
memory map, or, where scipy maps none (24-bit PCM, which has no fixed-size NumPy type, and a data
chunk cut short), from the RIFF chunks themselves (:func:`_riff_layout`); 24-bit samples are
widened to left-justified 32-bit integers block by block, the values scipy gives. Only a format
neither reads (e.g. 12-bit PCM) is read whole by scipy into memory (:class:`AudioSignal`), as any
signal given as an array.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np

from .base import MAPPING, SINE, SQUARE_ROOTED, Drive, DriveError, Setting, map_signal, map_signals, square_root_problem


#: frames of a WAV file held in memory at a time (:class:`WavSignal`)
WINDOW = 1 << 16


def _check_block(block: np.ndarray, first: int, source: str) -> float:
    """The peak of a block of normalised samples (frames ``first..``), after checking them finite."""
    if not np.all(np.isfinite(block)):
        bad = int(np.flatnonzero(~np.isfinite(block))[0])
        raise DriveError(f"{source}: sample {first + bad} is not finite ({block[bad]})")
    return float(np.max(np.abs(block))) if block.size else 0.0


def _check_peak(peak: float, source: str) -> None:
    if peak > 1.0 + 1e-12:
        raise DriveError(f"{source}: samples reach {peak:.6g}, beyond full scale 1 (the mapping needs |s| <= 1)")


class AudioSignal:
    """A normalised audio signal held in memory: ``s(t)`` in [-1, 1], 0 outside the samples."""

    def __init__(self, samples: np.ndarray, sample_rate: float, source: str = "the signal"):
        samples = np.asarray(samples, dtype=float)
        if samples.ndim != 1 or samples.size == 0:
            raise DriveError(f"{source} has no samples")
        _check_peak(_check_block(samples, 0, source), source)
        if not (math.isfinite(sample_rate) and sample_rate > 0):
            raise DriveError(f"{source}: sample rate {sample_rate} Hz is not positive")
        self.samples = samples
        self.size = samples.size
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
            return self._at(last)
        w = x - j
        return (1.0 - w) * self._at(j) + w * self._at(j + 1)

    def _at(self, j: int) -> float:
        """Sample ``j`` (``0 <= j < size``)."""
        return float(self.samples[j])

    def values(self, tau: np.ndarray) -> np.ndarray:
        """:meth:`__call__` at an array of times: the same interpolation, the same doubles."""
        x = np.asarray(tau, dtype=float) * self.sample_rate
        last = self._last
        inside = (x >= 0.0) & (x <= last)
        x = np.where(inside, x, 0.0)
        j = x.astype(np.int64)  # int(x): x >= 0
        w = x - j
        low = self._many(j)
        high = self._many(np.minimum(j + 1, last))
        s = np.where(j >= last, low, (1.0 - w) * low + w * high)
        return np.where(inside, s, 0.0)

    def _many(self, j: np.ndarray) -> np.ndarray:
        """Samples ``j`` (an array, ``0 <= j < size``)."""
        return self.samples[j]


def _normalised(data: np.ndarray) -> np.ndarray:
    """PCM or float frames (one row per frame) as floats in [-1, 1], channels averaged."""
    if np.issubdtype(data.dtype, np.integer):
        if data.dtype == np.uint8:
            data = (data.astype(float) - 128.0) / 128.0
        else:
            data = data.astype(float) / float(2 ** (8 * data.dtype.itemsize - 1))
    else:
        data = data.astype(float)
    if data.ndim == 2:
        data = data.mean(axis=1)
    return data


class WavSignal(AudioSignal):
    """The normalised signal of a WAV file's data chunk (``frames`` frames of ``channels`` samples of
    ``dtype`` from byte ``offset``), read through a window of :data:`WINDOW` frames: the same values
    as :class:`AudioSignal` of the whole file, in memory that does not grow with it."""

    def __init__(self, path: Path, offset: int, dtype: np.dtype, frames: int, channels: int,
                 sample_rate: float, source: str):
        if frames == 0:
            raise DriveError(f"{source} has no samples")
        if not (math.isfinite(sample_rate) and sample_rate > 0):
            raise DriveError(f"{source}: sample rate {sample_rate} Hz is not positive")
        self.path, self.offset, self.dtype, self.channels = path, int(offset), np.dtype(dtype), int(channels)
        self.size = self.frames = int(frames)
        self._last = self.frames - 1
        self.sample_rate = float(sample_rate)
        self.duration = self.frames / self.sample_rate
        self.source = source
        self._start, self._window = 0, np.empty(0)
        peak = 0.0
        for first in range(0, self.frames, WINDOW):
            peak = max(peak, _check_block(self._read(first, WINDOW), first, source))
        _check_peak(peak, source)

    @property
    def samples(self) -> np.ndarray:
        """Every normalised sample, in memory (for small files and tests; the drive never needs it)."""
        return self._read(0, self.frames)

    def _read(self, first: int, count: int) -> np.ndarray:
        count = max(0, min(count, self.frames - first))
        frame = self.dtype.itemsize * self.channels
        try:
            raw = np.fromfile(self.path, self.dtype, count * self.channels, offset=self.offset + first * frame)
        except OSError as exc:
            raise DriveError(f"{self.source} could not be read: {exc}") from None
        if raw.size != count * self.channels:
            raise DriveError(f"{self.source} changed while it was read (frame {first + raw.size // self.channels} "
                             f"of {self.frames} is missing)")
        if self.dtype == PCM24:
            raw = _widen_pcm24(raw)
        return _normalised(raw.reshape(count, self.channels) if self.channels > 1 else raw)

    def _at(self, j: int) -> float:
        k = j - self._start
        if not 0 <= k < self._window.size:
            self._start = max(0, j - 1)  # one frame back: an interpolation reads j and j + 1
            self._window = self._read(self._start, WINDOW)
            k = j - self._start
        return float(self._window[k])

    def _many(self, j: np.ndarray) -> np.ndarray:
        if j.size == 0:
            return np.empty(0)
        first, top = int(j.min()), int(j.max())
        if not (first >= self._start and top < self._start + self._window.size):
            if top - first + 2 <= WINDOW:  # the window moved to hold them (as _at moves it)
                self._start = max(0, first - 1)
                self._window = self._read(self._start, WINDOW)
            else:  # more than a window apart: read what is needed, the window stays
                return self._read(first, top - first + 1)[j - first]
        return self._window[j - self._start]


#: a 24-bit PCM sample as read from the file (three bytes, little-endian)
PCM24 = np.dtype("V3")


def _widen_pcm24(raw: np.ndarray) -> np.ndarray:
    """24-bit samples (:data:`PCM24`) as left-justified int32 (the sample times 256), as scipy reads them."""
    b = raw.view(np.uint8).reshape(-1, 3).astype(np.int32)
    return (b[:, 0] << 8) | (b[:, 1] << 16) | (b[:, 2] << 24)


#: WAVE format tags: PCM, IEEE float, and the extensible form (its sub-format's first two bytes)
_PCM, _FLOAT, _EXTENSIBLE = 1, 3, 0xFFFE


def _riff_layout(path: Path, source: str) -> tuple[int, np.dtype, int, int, float] | None:
    """``(offset, dtype, frames, channels, rate)`` of the data chunk of the RIFF/WAVE file ``path``
    from its chunks (frames: the whole frames there, for a chunk cut short), or None for a format
    read whole (not 8, 16, 24, 32 or 64-bit PCM or float); a header cut short raises DriveError."""
    import struct

    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        head = f.read(12)
        if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"WAVE":
            return None  # scipy says what it is not
        fmt = None
        while True:
            chunk = f.read(8)
            if len(chunk) < 8:
                raise DriveError(f"{source} is not a readable WAV file: it ends before its data chunk")
            tag, length = chunk[:4], struct.unpack("<I", chunk[4:])[0]
            if tag == b"fmt ":
                body = f.read(length)
                if len(body) < 16:
                    raise DriveError(f"{source} is not a readable WAV file: its format chunk is cut short")
                code, channels, rate, _, align, bits = struct.unpack("<HHIIHH", body[:16])
                if code == _EXTENSIBLE and len(body) >= 26:
                    code = struct.unpack("<H", body[24:26])[0]
                fmt = (code, channels, rate, align, bits)
                f.seek(length % 2, os.SEEK_CUR)
                continue
            if tag == b"data":
                break
            f.seek(length + length % 2, os.SEEK_CUR)
        offset = f.tell()
    if fmt is None:
        raise DriveError(f"{source} is not a readable WAV file: no format chunk before its data")
    code, channels, rate, align, bits = fmt
    kinds = {(_PCM, 8): "u1", (_PCM, 16): "<i2", (_PCM, 24): PCM24, (_PCM, 32): "<i4", (_PCM, 64): "<i8",
             (_FLOAT, 32): "<f4", (_FLOAT, 64): "<f8"}
    if (code, bits) not in kinds or channels < 1 or align != channels * bits // 8:
        return None
    frames = min(length, max(size - offset, 0)) // align
    return offset, np.dtype(kinds[code, bits]), frames, channels, float(rate)


def read_wav(path: str | Path) -> AudioSignal:
    """Read a WAV file into a normalised :class:`AudioSignal`, with errors naming the file."""
    from scipy.io import wavfile

    if not str(path).strip():
        raise DriveError("no audio file given (the parameter 'file' is empty)")
    path = Path(path)
    if path.is_dir():
        raise DriveError(f"audio file '{path}' is a folder, not a WAV file")
    if not path.exists():
        raise DriveError(f"audio file '{path}' does not exist")
    if not path.is_file():
        raise DriveError(f"audio file '{path}' is not a regular file (a device or a pipe), not a WAV file")
    source = f"audio file '{path}'"
    try:
        with warnings.catch_warnings():  # scipy warns of chunks it skips; the samples are checked below
            warnings.simplefilter("ignore", wavfile.WavFileWarning)
            try:  # the data chunk's place and layout only (a memory map, dropped at once)
                rate, mapped = wavfile.read(str(path), mmap=True)
            except Exception:  # 24-bit PCM, or a data chunk cut short: its layout from the chunks
                layout = _riff_layout(path, source)
                if layout is not None:
                    if layout[2] == 0:
                        raise DriveError(f"{source} has no samples") from None
                    return WavSignal(path, *layout, source)
                rate, mapped = wavfile.read(str(path))  # another format: read whole
    except DriveError:
        raise
    except Exception as exc:  # scipy raises ValueError or others for a bad RIFF/WAVE file
        raise DriveError(f"{source} is not a readable WAV file: {exc}") from None
    if mapped.size == 0:
        raise DriveError(f"{source} has no samples")
    if not isinstance(mapped, np.memmap):
        return AudioSignal(_normalised(np.asarray(mapped)), float(rate), source=source)
    layout = (int(mapped.offset), mapped.dtype, int(mapped.shape[0]), int(mapped.shape[1]) if mapped.ndim == 2 else 1)
    del mapped
    return WavSignal(path, *layout, float(rate), source)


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

    def voltages(self, t: np.ndarray) -> np.ndarray:
        """:func:`audio` at an array of times (the signal's windowed reading included)."""
        tau = np.asarray(t, dtype=float) - self.t_start
        v = map_signals(self.signal.values(tau), self.V0, self.Va, self.mapping)
        return np.where((tau < 0.0) | (tau > self.signal.duration), self.V0, v)
