r"""Monte Carlo over manufacturing tolerances.

A tolerance per parameter: ``name=5%`` draws ``p = p0 (1 + 0.05 z)`` with ``z`` standard normal;
``name=lo:hi`` draws ``p`` uniformly in ``[lo, hi]`` (SI units). All draws come from one
``numpy.random.default_rng(seed)`` in the order of the samples and, within a sample, of the
parameters as given, before anything runs: a study is reproducible with its seed whether it runs
serially, in processes or on Dask, and whatever order its samples finish in.

A sample whose parameters are out of bounds or that has no solution is counted as failed and left
out of the statistics (their number is reported). The statistics per point of the quantity: mean,
standard deviation (``ddof = 1``), and the 5, 50 and 95 % percentiles (linear interpolation).

Resumable: with ``out``, the settings go to ``study.json`` and each sample, as it finishes, to a line
of ``samples.jsonl``; a second run with the same settings computes only what is missing (a last line
cut short by an interruption is dropped first). A lock file keeps two runs off one folder.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from conedea_plant import Parameters

from conedea.io import ensure_folder, locked, output_error, write_text
from conedea.design.parallel import run_tasks
from conedea.design.quantities import DesignError, QuantitySpec, evaluate
from conedea.design.sensitivity import check_parameters

MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class Tolerance:
    name: str
    kind: str  # "normal" (relative sigma) or "uniform" (absolute bounds)
    a: float
    b: float = 0.0

    def describe(self) -> str:
        return f"{self.name}: normal, sigma {100 * self.a:g} %" if self.kind == "normal" else \
            f"{self.name}: uniform {self.a:g} .. {self.b:g}"


def parse_tolerances(text: str) -> list[Tolerance]:
    """``"t0=5%,lambda_p=2%,k_e=40:60"`` -> tolerances (one clear line on a bad entry)."""
    out = []
    for item in [s.strip() for s in text.split(",") if s.strip()]:
        m = re.fullmatch(r"([A-Za-z_]\w*)\s*=\s*(.+)", item)
        if not m:
            raise DesignError(f"'{item}' is not NAME=P% or NAME=LO:HI")
        name, spec = m.group(1), m.group(2).strip()
        try:
            numbers = [float(spec[:-1])] if spec.endswith("%") else [float(v) for v in spec.split(":")]
        except ValueError:
            numbers = []
        if spec.endswith("%") and len(numbers) == 1:
            sigma = numbers[0] / 100.0
            if not (math.isfinite(sigma) and 0 < sigma <= 1):
                raise DesignError(f"the tolerance of {name} ({spec}) must be > 0 % and <= 100 %")
            out.append(Tolerance(name, "normal", sigma))
        elif len(numbers) == 2:
            lo, hi = numbers
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise DesignError(f"the range of {name} ({spec}) needs finite LO < HI")
            out.append(Tolerance(name, "uniform", lo, hi))
        else:
            raise DesignError(f"'{item}': the tolerance must be P% or LO:HI with numbers")
    if not out:
        raise DesignError("--vary names no tolerance (e.g. t0=5%,lambda_p=2%)")
    return out


def draw(params: Parameters, tolerances: list[Tolerance], samples: int, seed: int) -> list[dict[str, float]]:
    """The parameter values of every sample (only the varied ones), from the seed alone."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(samples):
        row = {}
        for t in tolerances:
            p0 = getattr(params, t.name)
            row[t.name] = float(p0 * (1.0 + t.a * rng.standard_normal())) if t.kind == "normal" \
                else float(rng.uniform(t.a, t.b))
        rows.append(row)
    return rows


@dataclass(frozen=True)
class StudyResult:
    spec: QuantitySpec
    tolerances: list[Tolerance]
    seed: int
    samples: int
    nominal: np.ndarray
    values: np.ndarray  # (successful samples, points)
    failed: int
    first_error: str | None

    def statistics(self) -> dict[str, list[float]]:
        v = self.values
        if v.shape[0] == 0:
            return {}
        pct = np.percentile(v, [5, 50, 95], axis=0)
        return {"mean": v.mean(axis=0).tolist(), "std": (v.std(axis=0, ddof=1) if v.shape[0] > 1 else 0 * v[0]).tolist(),
                "p5": pct[0].tolist(), "p50": pct[1].tolist(), "p95": pct[2].tolist()}

    def to_dict(self) -> dict:
        out = self.spec.as_dict()
        out.update({"samples": self.samples, "succeeded": int(self.values.shape[0]), "failed": self.failed,
                    "first_error": self.first_error, "seed": self.seed,
                    "tolerances": [t.describe() for t in self.tolerances],
                    "nominal": self.nominal.tolist(), "statistics": self.statistics()})
        return out

    def plot(self, ax=None):
        from conedea.design.plots import study_figure

        return study_figure(self, ax)


def run_study(params: Parameters, spec: QuantitySpec, tolerances: list[Tolerance], samples: int, seed: int = 0,
              out: str | Path | None = None, workers: int | None = None, dask_address: str | None = None,
              progress: Callable[[int, int], None] | None = None) -> StudyResult:
    """The Monte Carlo study (see the module docstring)."""
    if not 1 <= samples <= MAX_SAMPLES:
        raise DesignError(f"--samples {samples} must be between 1 and {MAX_SAMPLES}")
    check_parameters(params, [t.name for t in tolerances])
    rows = draw(params, tolerances, samples, seed)
    base = params.as_dict()
    tasks = [({**base, **row}, spec) for row in rows]
    with contextlib.ExitStack() as stack:
        done: dict[int, dict[str, Any]] = {}
        sink = None
        if out is not None:
            folder = ensure_folder(out)
            stack.enter_context(locked(folder, ".study.lock", wait=False, what="another study"))
            settings = {"parameters": base, "spec": spec.as_dict(), "tolerances": [t.describe() for t in tolerances],
                        "samples": samples, "seed": seed}
            done = _resume(folder, settings)
            try:
                sink = stack.enter_context(open(folder / "samples.jsonl", "a", encoding="utf-8"))
            except OSError as exc:
                raise output_error(folder / "samples.jsonl", exc) from None
        todo = [i for i in range(samples) if i not in done]

        def keep(j: int, result: dict[str, Any]) -> None:
            i = todo[j]
            done[i] = result
            if sink:
                try:
                    sink.write(json.dumps({"index": i, **result}) + "\n")
                    sink.flush()
                except OSError as exc:  # a full disk: a line cut short is repaired on resume
                    with contextlib.suppress(OSError):
                        sink.close()  # its buffer cannot be written either: no second error on leaving
                    raise output_error(folder / "samples.jsonl", exc) from None
            if progress:
                progress(len(done), samples)

        if progress:
            progress(len(done), samples)
        run_tasks([tasks[i] for i in todo], workers, dask_address, keep)
    ok = [done[i]["values"] for i in range(samples) if "values" in done[i]]
    errors = [done[i]["error"] for i in range(samples) if "error" in done[i]]
    nominal = evaluate(params, spec)
    values = np.array(ok, dtype=float).reshape(len(ok), nominal.size)
    return StudyResult(spec, tolerances, seed, samples, nominal, values, len(errors), errors[0] if errors else None)


def _resume(folder: Path, settings: dict) -> dict[int, dict[str, Any]]:
    settings_file, samples_file = folder / "study.json", folder / "samples.jsonl"
    if settings_file.exists():
        try:
            previous = json.loads(settings_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            previous = None
        if previous != json.loads(json.dumps(settings)):
            raise DesignError(f"{folder} holds a study with other settings; choose another --out or remove it")
    else:
        write_text(settings_file, json.dumps(settings, indent=1))
    done: dict[int, dict[str, Any]] = {}
    if samples_file.exists():
        try:  # a line that is not UTF-8 is a bad line like any other: dropped, computed again
            text = samples_file.read_bytes().decode("utf-8", errors="replace")
        except OSError as exc:
            raise output_error(samples_file, exc) from None
        lines = text.split("\n")
        good = []
        for line in lines:
            try:
                rec = json.loads(line)
                i = int(rec["index"])
                if 0 <= i < settings["samples"] and ("values" in rec or "error" in rec):
                    done[i] = {k: v for k, v in rec.items() if k != "index"}
                    good.append(line)
            except (ValueError, KeyError, TypeError):
                continue  # a line cut short by an interruption: computed again
        if len(good) != len([ln for ln in lines if ln]):
            write_text(samples_file, "".join(g + "\n" for g in good))
    return done
