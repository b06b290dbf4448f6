"""Writing results so that no file is half-written: a temporary file in the same folder, then an
atomic rename over the target."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from conedea_plant import ConedeaError


class OutputFileError(ConedeaError, OSError):
    """A result file could not be written."""


def write_text_atomic(path: str | Path, text: str) -> Path:
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise OutputFileError(f"cannot write {path}: {exc.strerror or exc}") from None
    return path


def parameters_toml(params, header: str) -> str:
    """A complete parameter file (every entry of the parameter table, SI units) that
    :func:`conedea_plant.load_parameters` reads back to the same set."""
    from conedea_plant.parameters import SPECS

    lines = [f"# {line}" for line in header.splitlines()] + [""]
    for spec in SPECS:
        value = getattr(params, spec.name)
        text = str(int(value)) if spec.name == "n" else repr(float(value))
        lines.append(f'{spec.name} = {{ value = {text}, unit = "{spec.unit}" }}')
    return "\n".join(lines) + "\n"
