"""Accuracy targets: the cheapest measured settings that meet a relative error, from the table that
``tests/benchmarks/accuracy_study.py`` measures (``data/accuracy.json``, shown in docs/accuracy.md).

A target is a relative error (``1e-2`` is 1 %); for an SPL curve it is read as the pressure's, i.e.
``20 log10(1 + target)`` dB. The choice comes with the error the table measured for it; the command
line adds an estimate from a second run with twice the elements.

An error is only known down to what the table's reference resolves: :data:`RESOLUTION` times the
change of the reference's last refinement (the project's rule for a converged reference: the next
refinement changes it by less than a tenth of the error quoted). A row whose measured error is below
that counts as having that error, so a target finer than the reference resolves is refused, not met
by an error that was never resolved.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any

from conedea_plant import ConedeaError

#: result -> the table's quantity and the key of its error
QUANTITIES = {"z_disc": "error", "eigenfrequencies": "error", "spl": "error_db", "thd": "error", "thd_cosim": "error"}


class AccuracyError(ConedeaError, ValueError):
    """A target that no measured setting reaches, or a bad target."""


@lru_cache(maxsize=1)
def table() -> dict[str, Any]:
    text = resources.files("conedea").joinpath("data/accuracy.json").read_text(encoding="utf-8")
    return json.loads(text)


#: an error is quoted only where the reference's last refinement changed it by less than a tenth of it
RESOLUTION = 10.0


def floors(convergence: dict[str, Any] | None = None) -> dict[str, float]:
    """The smallest error each quantity's reference resolves (the module docstring), from the table's
    ``references.convergence`` (or the one given): ``RESOLUTION`` times the change of its last
    refinement; ``thd`` (the larger of the 400 Hz and 2 kHz errors) takes the larger floor."""
    conv = table()["references"]["convergence"] if convergence is None else convergence
    out = {k: RESOLUTION * v.get("change", v.get("change_db", 0.0)) for k, v in conv.items()}
    if "thd_2000" in out:
        out["thd_2000_methods"] = out["thd_2000"]
    if "thd_400" in out and "thd_2000" in out:
        out["thd"] = max(out["thd_400"], out["thd_2000"])
    return out


def threshold(quantity: str, target: float) -> float:
    """The target in the table's units (dB for the SPL curve)."""
    return 20.0 * math.log10(1.0 + target) if quantity == "spl" else target


def choose(quantity: str, target: float) -> dict[str, Any]:
    """The cheapest measured row of ``quantity`` whose error is at most ``target``."""
    if not (isinstance(target, (int, float)) and math.isfinite(target) and 0 < target < 1):
        raise AccuracyError(f"accuracy target {target} must be a relative error in (0, 1), e.g. 1e-2 for 1 %")
    if quantity not in QUANTITIES:
        raise AccuracyError(f"no accuracy table for '{quantity}' (have {', '.join(QUANTITIES)})")
    key = QUANTITIES[quantity]
    rows = [r for r in table()["quantities"][quantity] if r.get(key) is not None]
    bound = threshold(quantity, target)
    floor = floors().get(quantity, 0.0)
    ok = [r for r in rows if max(r[key], floor) <= bound]
    if not ok:
        best = min(rows, key=lambda r: r[key])
        wanted = f"a {quantity} error of {target:g}" + (f" ({bound:.3g} dB)" if quantity == "spl" else "")
        if best[key] <= bound:  # measured below the target, but below what the reference resolves too
            raise AccuracyError(
                f"no measured setting is known to reach {wanted}: the table's reference resolves errors down "
                f"to {floor:.3g} only (its last refinement changed it by a tenth of that; see docs/accuracy.md)")
        raise AccuracyError(f"no measured setting reaches {wanted}: the best measured is {best[key]:.3g} "
                            f"with {_describe(best)} (see docs/accuracy.md)")
    row = min(ok, key=lambda r: r["seconds"])
    return dict(row, resolved_error=max(row[key], floor))


def _describe(row: dict[str, Any]) -> str:
    parts = [f"n = {row['elements']}"]
    for k in ("harmonics", "sample_rate", "method", "rtol"):
        if k in row:
            parts.append(f"{k} = {row[k]:g}" if isinstance(row[k], float) else f"{k} = {row[k]}")
    return ", ".join(parts)
