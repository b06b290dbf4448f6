"""Measured curves from the text exports people have.

- **REW** (Room EQ Wizard) "Export measurement as text": comment lines start with ``*``; data lines
  are ``frequency value [phase]`` separated by spaces, tabs or commas.
- **CSV with a header**: the columns are found by name (case-insensitive): frequency
  (``freq``, ``frequency``, ``f``, ``hz``, ``frequency_hz``), value (``spl``, ``db``, ``spl_db``,
  ``magnitude``, ``mag``, ``admittance``, ``y``, ``abs``, ``value``) and optionally phase
  (``phase``, ``phase_deg``, ``deg``). A header cell may carry a unit in brackets: ``SPL [dB]``.

Values: SPL in dB re 20 uPa; admittance magnitude in siemens. Phase in degrees.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from conedea.design.quantities import DesignError

FREQUENCY_NAMES = ("freq", "frequency", "f", "hz", "frequency_hz")
VALUE_NAMES = ("spl", "db", "spl_db", "magnitude", "mag", "admittance", "y", "abs", "value", "y_abs")
PHASE_NAMES = ("phase", "phase_deg", "deg")
MAX_BYTES = 50_000_000


@dataclass(frozen=True)
class Measurement:
    """A measured curve: frequencies [Hz] ascending, values, phase [deg] or None."""

    frequency_hz: np.ndarray
    value: np.ndarray
    phase_deg: np.ndarray | None
    source: str


def _number(text: str) -> float | None:
    try:
        x = float(text)
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def _header_name(cell: str) -> str:
    return re.sub(r"\s*[\[(].*?[\])]\s*", "", cell).strip().lower().replace(" ", "_")


def read_measurement(path: str | Path) -> Measurement:
    """Read a REW text export or a CSV with a header; one clear line on anything else."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_BYTES:
            raise DesignError(f"{path}: {path.stat().st_size} bytes is over the {MAX_BYTES}-byte limit of a measurement file")
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise DesignError(f"cannot read the measurement {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise DesignError(f"{path} is not UTF-8 text (byte {exc.start}): export the measurement as text") from None
    rows, header = [], None
    for lineno, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith(("*", "#")):
            continue
        cells = [c.strip() for c in next(csv.reader(io.StringIO(stripped.replace("\t", ",")))) if c.strip()]
        if len(cells) == 1:
            cells = stripped.split()
        numbers = [_number(c) for c in cells]
        if all(x is not None for x in numbers[:2]) and len(numbers) >= 2:
            rows.append((lineno, numbers))
        elif header is None and not rows:
            header = [_header_name(c) for c in cells]
        else:
            raise DesignError(f"{path}, line {lineno}: '{stripped[:60]}' is not a row of numbers")
    if len(rows) < 3:
        raise DesignError(f"{path}: {len(rows)} data rows; a measurement needs at least 3 (frequency, value)")
    col_f, col_v, col_p = 0, 1, 2
    if header is not None:
        col_f = _column(header, FREQUENCY_NAMES, path, "frequency")
        col_v = _column(header, VALUE_NAMES, path, "value (SPL or admittance)")
        col_p = next((i for i, h in enumerate(header) if h in PHASE_NAMES), None)
    width = max(col_f, col_v, col_p if col_p is not None else 0) + 1
    data = []
    for lineno, numbers in rows:
        if len(numbers) < width - (1 if col_p == width - 1 and header is None else 0) or any(
                numbers[i] is None for i in (col_f, col_v)):
            raise DesignError(f"{path}, line {lineno}: expected at least {width} numbers")
        phase = numbers[col_p] if col_p is not None and col_p < len(numbers) else None
        data.append((numbers[col_f], numbers[col_v], phase))
    f = np.array([d[0] for d in data])
    v = np.array([d[1] for d in data])
    has_phase = all(d[2] is not None for d in data)
    ph = np.array([d[2] for d in data], dtype=float) if has_phase else None
    if np.any(f <= 0.0):
        raise DesignError(f"{path}: every frequency must be > 0 Hz (found {f[f <= 0][0]:g})")
    order = np.argsort(f)
    if np.any(np.diff(f[order]) == 0.0):
        raise DesignError(f"{path}: a frequency appears twice ({f[order][np.argmax(np.diff(f[order]) == 0)]:g} Hz)")
    return Measurement(f[order], v[order], None if ph is None else ph[order], str(path))


def _column(header: list[str], names: tuple[str, ...], path: Path, what: str) -> int:
    for i, h in enumerate(header):
        if h in names:
            return i
    raise DesignError(f"{path}: no {what} column in the header {header} (one of {', '.join(names)})")


def write_rew(path: str | Path, frequency_hz, value, phase_deg=None, note: str = "") -> None:
    """A REW-style text export (what :func:`read_measurement` reads), written atomically."""
    from conedea.io import write_text

    lines = ["* Measurement data exported by conedea", f"* {note}" if note else "*", "* Freq(Hz) SPL(dB) Phase(degrees)"]
    for i, f in enumerate(frequency_hz):
        ph = f" {phase_deg[i]:.4f}" if phase_deg is not None else ""
        lines.append(f"{f:.6f} {value[i]:.6f}{ph}")
    write_text(path, "\n".join(lines) + "\n")
