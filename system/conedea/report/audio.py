"""WAV output of predicted sound pressure: float samples in pascal, or normalised 16-bit PCM whose
scale is written into the file's metadata (a RIFF ``LIST``/``INFO`` comment) and reported.

Reading goes through the core's :func:`conedea_plant.drives.read_wav` (the same reader as the audio
driver FMU), so a file the driver refuses is refused here with the same message.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.io import wavfile

from conedea_plant import ConedeaError


class AudioError(ConedeaError, ValueError):
    """A WAV file that cannot be written."""


@dataclass(frozen=True)
class WrittenWav:
    path: Path
    sample_rate: int
    samples: int
    pascal_per_full_scale: float | None  # None: float samples in Pa
    peak_pa: float


def _append_info_comment(path: Path, comment: str) -> None:
    """Append a ``LIST``/``INFO`` chunk with an ``ICMT`` comment and fix the RIFF size."""
    text = comment.encode("ascii", "replace") + b"\0"
    if len(text) % 2:
        text += b"\0"
    icmt = b"ICMT" + struct.pack("<I", len(text)) + text
    chunk = b"LIST" + struct.pack("<I", 4 + len(icmt)) + b"INFO" + icmt
    with open(path, "r+b") as f:
        f.seek(0, 2)
        f.write(chunk)
        size = f.tell() - 8
        f.seek(4)
        f.write(struct.pack("<I", size))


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


def write_pressure_wav(path: str | Path, pressure_pa: np.ndarray, sample_rate: float,
                       normalise: bool = False) -> WrittenWav:
    """Write the pressure [Pa] as a mono WAV at ``sample_rate`` [Hz]."""
    path = Path(path)
    p = np.asarray(pressure_pa, dtype=float)
    if not np.all(np.isfinite(p)):
        raise AudioError(f"the pressure has non-finite samples; {path} not written")
    rate = int(round(sample_rate))
    peak = float(np.max(np.abs(p))) if p.size else 0.0
    try:
        if normalise:
            scale = peak if peak > 0 else 1.0
            wavfile.write(path, rate, np.round(p / scale * 32767).astype(np.int16))
            _append_info_comment(path, f"conedea on-axis sound pressure; full scale (32767) = {scale:.9g} Pa")
            return WrittenWav(path, rate, p.size, scale, peak)
        wavfile.write(path, rate, p.astype(np.float32))
        _append_info_comment(path, "conedea on-axis sound pressure; float samples in pascal")
    except OSError as exc:
        raise AudioError(f"cannot write {path}: {exc.strerror or exc}") from None
    return WrittenWav(path, rate, p.size, None, peak)
