"""WAV output of predicted sound pressure, by default float samples scaled to the peak (which every
player plays as it is), or 16-bit PCM scaled to the peak, or float samples in pascal; the scale is
written into the file's metadata (a RIFF ``LIST``/``INFO`` comment) and reported. The file is
written atomically, in memory that does not grow with its length (:class:`PressureWavWriter`).

Reading goes through the core's :func:`conedea_plant.drives.read_wav` (the same reader as the audio
driver FMU), so a file the driver refuses is refused here with the same message.
"""

from __future__ import annotations

import os
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from conedea_plant import ConedeaError, ConedeaWarning

from conedea.io import AtomicFile, atomic_open, output_error


class AudioError(ConedeaError, ValueError):
    """A WAV file that cannot be written."""


@dataclass(frozen=True)
class WrittenWav:
    path: Path
    sample_rate: int
    samples: int
    pascal_per_full_scale: float | None  # None: float samples in Pa
    peak_pa: float


def input_wav_warnings(path: str | Path) -> list[str]:
    """What a reader of the WAV ``path`` does silently that a user should know: a data chunk cut
    short (only the samples there are used) and more than one channel (mixed to mono by their
    mean). Reads the RIFF chunk headers only; a file that is not RIFF/WAVE gives no warning here
    (the reader refuses it with its own line)."""
    problems: list[str] = []
    try:
        with open(path, "rb") as f:
            head = f.read(12)
            if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"WAVE":
                return problems
            size = os.fstat(f.fileno()).st_size
            while True:
                chunk = f.read(8)
                if len(chunk) < 8:
                    break
                tag, length = chunk[:4], struct.unpack("<I", chunk[4:])[0]
                start = f.tell()
                if tag == b"fmt ":
                    fmt = f.read(min(length, 16))
                    channels = struct.unpack("<H", fmt[2:4])[0] if len(fmt) >= 4 else 1
                    if channels > 1:
                        problems.append(f"{path} has {channels} channels: they are mixed to mono (their mean)")
                elif tag == b"data" and start + length > size:
                    problems.append(f"{path}: the data chunk declares {length} bytes but the file holds "
                                    f"{size - start}: it is cut short, and only the samples there are used")
                    break
                f.seek(start + length + (length % 2))
    except OSError:
        return problems
    return problems


def read_info_comment(path: str | Path) -> str | None:
    """The ``ICMT`` comment of a WAV file, if any."""
    data = Path(path).read_bytes()
    pos = 12
    while pos + 8 <= len(data):
        tag, size = data[pos:pos + 4], struct.unpack("<I", data[pos + 4:pos + 8])[0]
        if tag == b"LIST" and data[pos + 8:pos + 12] == b"INFO":
            sub = pos + 12
            while sub + 8 <= pos + 8 + size:
                stag, ssize = data[sub:sub + 4], struct.unpack("<I", data[sub + 4:sub + 8])[0]
                if stag == b"ICMT":
                    return data[sub + 8:sub + 8 + ssize].rstrip(b"\0").decode("ascii", "replace")
                sub += 8 + ssize + (ssize % 2)
        pos += 8 + size + (size % 2)
    return None


#: the sample formats of the pressure WAV: 32-bit float or 16-bit PCM
SAMPLE_FORMATS = ("float", "pcm16")
#: the scales: ``peak`` (the peak is full scale; the pascal per full scale in the metadata) or
#: ``pascal`` (float samples in pascal; a player clips them beyond +-1 Pa)
SCALES = ("peak", "pascal")
#: 20 uPa, the reference of SPL: a file whose peak is below it holds no audible sound
HEARING_THRESHOLD_PA = 20e-6


def _header(rate: int, sample_format: str, frames: int) -> tuple[bytes, int]:
    """The format chunk (and fact chunk) for ``frames`` mono samples, and the data chunk's size."""
    if sample_format == "pcm16":
        fmt = struct.pack("<HHIIHH", 1, 1, rate, 2 * rate, 2, 16)
        head = b"fmt " + struct.pack("<I", len(fmt)) + fmt
        data_bytes = 2 * frames
    else:  # IEEE float: the 18-byte fmt (cbSize 0) and a fact chunk, as the format asks
        fmt = struct.pack("<HHIIHHH", 3, 1, rate, 4 * rate, 4, 32, 0)
        head = b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"fact" + struct.pack("<II", 4, frames)
        data_bytes = 4 * frames
    return head, data_bytes


def _info_chunk(comment: str) -> bytes:
    text = comment.encode("ascii", "replace") + b"\0"
    if len(text) % 2:
        text += b"\0"
    icmt = b"ICMT" + struct.pack("<I", len(text)) + text
    return b"LIST" + struct.pack("<I", 4 + len(icmt)) + b"INFO" + icmt


class PressureWavWriter:
    """A mono WAV of the pressure [Pa] written block by block, in memory that does not grow with
    the length: the samples go to a temporary file beside ``path`` as they come, and
    :meth:`close` writes the WAV (scaled to its peak if asked) atomically in blocks.

    ``sample_format``: ``float`` (32-bit) or ``pcm16``; ``scale``: ``peak`` (the default: the
    largest magnitude is full scale, so that every player plays the file as it is; the pascal per
    full scale goes into the file's ``ICMT`` comment and the result) or ``pascal`` (float samples
    in pascal; a warning if the peak passes 1 Pa, which players clip).
    """

    BLOCK = 1 << 16

    def __init__(self, path: str | Path, sample_rate: float, sample_format: str = "float", scale: str = "peak"):
        if sample_format not in SAMPLE_FORMATS:
            raise AudioError(f"sample format '{sample_format}' is not one of {', '.join(SAMPLE_FORMATS)}")
        if scale not in SCALES:
            raise AudioError(f"scale '{scale}' is not one of {', '.join(SCALES)}")
        if sample_format == "pcm16" and scale == "pascal":
            raise AudioError("16-bit PCM holds -1..1 of full scale: use it with the scale 'peak'")
        self.path, self.rate = Path(path), int(round(sample_rate))
        width = 2 if sample_format == "pcm16" else 4
        if not 1 <= self.rate <= 0xFFFFFFFF // width:  # the header's byte rate is a 32-bit count
            raise AudioError(f"cannot write {self.path}: a WAV of {8 * width}-bit samples holds sample rates of 1 to "
                             f"{0xFFFFFFFF // width} Hz, not {sample_rate:g} Hz")
        self.sample_format, self.scale = sample_format, scale
        self.raw = AtomicFile(self.path.with_name(self.path.name + ".samples"), "wb", "the samples of")
        self.frames, self.peak, self.finite = 0, 0.0, True

    def write(self, pressure_pa: np.ndarray) -> None:
        p = np.asarray(pressure_pa, dtype=float).ravel()
        if p.size == 0:
            return
        if not np.all(np.isfinite(p)):
            self.finite = False
            p = np.nan_to_num(p, nan=0.0, posinf=0.0, neginf=0.0)
        self.peak = max(self.peak, float(np.max(np.abs(p))))
        try:
            self.raw.file.write(p.astype("<f4").tobytes())
        except OSError as exc:
            raise output_error(self.path, exc) from None
        self.frames += p.size

    def discard(self) -> None:
        self.raw.discard()

    def close(self) -> WrittenWav:
        """Write the WAV (atomically) and drop the temporary samples."""
        try:
            self.raw.file.flush()
            if not self.finite:
                raise AudioError(f"the pressure has non-finite samples; {self.path} not written")
            return self._write()
        finally:
            self.raw.discard()

    def _write(self) -> WrittenWav:
        full_scale = (self.peak if self.peak > 0 else 1.0) if self.scale == "peak" else None
        if full_scale is None:
            comment = "conedea on-axis sound pressure; float samples in pascal"
            if self.peak > 1.0:
                warnings.warn(ConedeaWarning(
                    f"{self.path}: the pressure peaks at {self.peak:.4g} Pa, beyond the +-1 full scale of a "
                    "float WAV: players clip it (the default scale 'peak' does not)"), stacklevel=3)
        else:
            if 0 < self.peak < HEARING_THRESHOLD_PA:
                warnings.warn(ConedeaWarning(
                    f"{self.path}: the pressure peaks at {self.peak:.3g} Pa ({20 * np.log10(self.peak / 20e-6):.0f} dB "
                    "SPL, below the threshold of hearing; for a silent input, numerical noise): scaled to its peak, "
                    "the file plays it at full scale"), stacklevel=3)
            comment = (f"conedea on-axis sound pressure; full scale "
                       f"({'32767' if self.sample_format == 'pcm16' else '1.0'}) = {full_scale:.9g} Pa")
        fmt, data_bytes = _header(self.rate, self.sample_format, self.frames)
        info = _info_chunk(comment)
        pad = data_bytes % 2
        riff = 4 + len(fmt) + 8 + data_bytes + pad + len(info)
        with atomic_open(self.path, "wb") as out, open(self.raw.temporary, "rb") as src:
            out.write(b"RIFF" + struct.pack("<I", riff) + b"WAVE" + fmt + b"data" + struct.pack("<I", data_bytes))
            while True:
                block = np.frombuffer(src.read(4 * self.BLOCK), dtype="<f4")
                if block.size == 0:
                    break
                if full_scale is not None:
                    block = block / full_scale
                if self.sample_format == "pcm16":
                    out.write(np.clip(np.round(block * 32767), -32767, 32767).astype("<i2").tobytes())
                else:
                    out.write(block.astype("<f4").tobytes())
            out.write(b"\0" * pad + info)
        return WrittenWav(self.path, self.rate, self.frames, full_scale, self.peak)


def write_pressure_wav(path: str | Path, pressure_pa: np.ndarray, sample_rate: float,
                       normalise: bool = False, sample_format: str = "float", scale: str = "peak") -> WrittenWav:
    """Write the pressure [Pa] as a mono WAV at ``sample_rate`` [Hz] (atomically; see
    :class:`PressureWavWriter`). ``normalise=True`` is 16-bit PCM scaled to the peak."""
    if normalise:
        sample_format, scale = "pcm16", "peak"
    writer = PressureWavWriter(path, sample_rate, sample_format, scale)
    try:
        writer.write(pressure_pa)
    except BaseException:
        writer.discard()
        raise
    return writer.close()
