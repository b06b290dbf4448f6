"""The converged model beside the paper's n = 5 one, for ``conedea paper`` (Figs. 3-7).

What "converged" means here is measured (docs/accuracy.md, tests/test_periodic_banded.py,
tests/test_modes_sparse.py): every quantity converges at second order in n, so

- the eigenfrequencies and shapes come from n = 5000 (sparse shift-invert solve; the last doubling
  changes the first 8 frequencies by about 1e-5);
- the SPL curve from n = 800 (the last doubling changes it by about 0.04 dB at the anti-resonances);
- the THD and the SPL of the fundamental from the Richardson extrapolation ``v_2n + (v_2n - v_n)/3``
  of n = 80 and 160 (quick: at fewer points), whose estimate ``|v_2n - v_n| / 3`` is reported with it
  (at 2 kHz the THD of n = 80, 160 extrapolates to within what the n = 1280 reference resolves,
  4.4e-3 relative: docs/accuracy.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from conedea_plant import ConeDEA, Parameters
from conedea_plant.linear import Modes, linearize, modes

BIAS = 1500.0  # V0 of Sect. 4.2-4.3 [V]
MODES_ELEMENTS = 5000
SPL_ELEMENTS = 800


def thd_pair(quick: bool) -> tuple[int, int]:
    """n = 40 and 80 extrapolate the square-rooted drive's THD at 2 kHz to 70 % off (pre-asymptotic):
    quick runs take fewer points, not fewer elements."""
    return (80, 160)


def converged_modes(params: Parameters, bias: float, fmax: float) -> tuple[ConeDEA, Any, Modes]:
    model = ConeDEA(params.replace(n=MODES_ELEMENTS))
    lin = linearize(model, bias)
    return model, lin, modes(lin, fmax=fmax)


def aligned_shape(model5: ConeDEA, shape5: np.ndarray, model: ConeDEA, shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The converged mode's edge displacements (dr, dz), scaled and signed to match the n = 5 shape at
    the n = 5 edges (the converged mesh contains them: n divides MODES_ELEMENTS)."""
    dr5, dz5 = model5.edge_displacements(shape5)
    dr, dz = model.edge_displacements(shape)
    step = model.n // model5.n
    a = np.concatenate([dr[::step], dz[::step]])
    b = np.concatenate([dr5, dz5])
    scale = float(a @ b / max(a @ a, 1e-300))
    return scale * dr, scale * dz


def frequency_offsets(f5: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Relative offset of the n = 5 frequencies from the converged ones (mode by mode)."""
    m = min(f5.size, f.size)
    return f5[:m] / f[:m] - 1.0


def converged_spl(params: Parameters, bias: float, f: np.ndarray, amplitude: float) -> np.ndarray:
    from conedea.analysis.linear import LinearPlant

    return LinearPlant.at_bias(ConeDEA(params.replace(n=SPL_ELEMENTS)), bias).spl_curve(f, amplitude).spl_db


def converged_thd(params: Parameters, specs: list[tuple[float, float, float, str]], quick: bool,
                  workers: int | None, progress=None) -> dict[tuple, dict[str, float]]:
    """``{(bias, amplitude, frequency, drive): {thd, spl_db, estimate}}`` by Richardson extrapolation
    of the pair of element counts :func:`thd_pair` (16 harmonics)."""
    from conedea.analysis.distortion import thd_points

    n1, n2 = thd_pair(quick)
    total = 2 * len(specs)
    coarse = thd_points(params.replace(n=n1), specs, 16, workers=workers,
                        progress=None if progress is None else (lambda d, t: progress(d, total)))
    fine = thd_points(params.replace(n=n2), specs, 16, workers=workers,
                      progress=None if progress is None else (lambda d, t: progress(len(specs) + d, total)))
    failed = [pt for pt in coarse + fine if "error" in pt]
    if failed:
        raise RuntimeError(f"{len(failed)} converged point(s) failed, e.g. {failed[0]['error']}")
    out = {}
    for spec, a, b in zip(specs, coarse, fine):
        thd = b["thd"] + (b["thd"] - a["thd"]) / 3.0
        out[tuple(spec)] = {"thd": thd, "spl_db": b["spl_db"] + (b["spl_db"] - a["spl_db"]) / 3.0,
                            "estimate": abs(b["thd"] - a["thd"]) / 3.0 / abs(thd)}
    return out


def describe(quick: bool) -> str:
    n1, n2 = thd_pair(quick)
    return (f"converged: modes n = {MODES_ELEMENTS}, SPL n = {SPL_ELEMENTS}, THD Richardson of n = {n1}, {n2}")


# ----------------------------------------------------------------- where the n-element model is off
def modes_offset(n: int, quick: bool, md, fine) -> tuple[str, str]:
    off = frequency_offsets(md.frequencies_hz[md.frequencies_hz < 3000.0], fine.frequencies_hz)
    worst = int(np.argmax(np.abs(off)))
    same = list(md.kinds[: off.size]) == list(fine.kinds[: off.size])
    return (f"(against the converged model, n = {MODES_ELEMENTS}) where n = {n} is off",
                     f"modes 1-{off.size} off by " + ", ".join(f"{100 * x:+.1f}" for x in off) + " %; worst: mode "
                     f"{worst + 1}, {md.frequencies_hz[worst]:.0f} Hz against {fine.frequencies_hz[worst]:.0f} Hz; "
                     f"kinds {'the same' if same else 'differ: ' + ', '.join(fine.kinds[: off.size])}; "
                     f"{fine.frequencies_hz.size} converged modes below 3 kHz")


def spl_offset(n: int, quick: bool, f, s, fine) -> tuple[str, str]:
    d = s - fine
    worst = int(np.argmax(np.abs(d)))
    bands = [(20.0, 300.0), (300.0, 1000.0), (1000.0, 3000.0)]
    per_band = ", ".join(f"{lo:g}-{hi:g} Hz {np.mean(np.abs(d[(f >= lo) & (f <= hi)])):.1f} dB" for lo, hi in bands)
    return (f"(against the converged model, n = {SPL_ELEMENTS}) where n = {n} is off",
                     f"mean |SPL error| {per_band}; largest {d[worst]:+.1f} dB at {f[worst]:.0f} Hz "
                     "(where the resonances and anti-resonances of the coarse model sit elsewhere)")


def thd_offset(n: int, quick: bool, pairs: list[tuple[str, float, float, float]]) -> tuple[str, str]:
    """``pairs``: (where, THD of n, converged THD, its estimate)."""
    rel = [(w, a, b, e, a / b - 1) for w, a, b, e in pairs]
    worst = max(rel, key=lambda r: abs(r[4]))
    est = max(r[3] for r in rel)
    return (f"(against the converged model) where n = {n} is off",
                     "; ".join(f"{w}: {100 * a:.2f} % against {100 * b:.2f} % ({100 * x:+.0f} %)" for w, a, b, _, x in rel)
                     + f"; worst {worst[0]} (converged values good to {100 * est:.2g} % of themselves, "
                       f"{describe(quick)})")


def ratio_offset(n: int, quick: bool, data, cv) -> tuple[str, str]:
    a = cv["amplitudes"][-1]
    parts = []
    for f in (400.0, 2000.0):
        coarse = data["points"][("sine", f, a)]["thd"] / data["points"][("sqrt", f, a)]["thd"]
        fine = cv["points"][(BIAS, a, f, "sine")]["thd"] / cv["points"][(BIAS, a, f, "sqrt")]["thd"]
        parts.append(f"{f:g} Hz: sine/sqrt THD ratio {coarse:.2f} against {fine:.2f} converged")
    return (f"(against the converged model, Va = {a:g} V) where n = {n} is off",
                     "; ".join(parts))


def sweep_offset(n: int, quick: bool, freqs, curves, cv) -> tuple[str, str]:
    parts = []
    for d in ("sine", "sqrt"):
        coarse = np.array(curves[d]["thd"])[:: cv["step"]]
        fine = np.array([cv["points"][(BIAS, 600.0, f, d)]["thd"] for f in cv["frequencies"]])
        rel = coarse / fine - 1
        k = int(np.argmax(np.abs(rel)))
        parts.append(f"{d}: THD off by {100 * np.median(np.abs(rel)):.0f} % (median), worst {100 * rel[k]:+.0f} % at "
                     f"{cv['frequencies'][k]:.0f} Hz ({100 * coarse[k]:.2f} % against {100 * fine[k]:.2f} %)")
    return (f"(against the converged model, {cv['frequencies'].size} frequencies) where n = {n} is off",
                     "; ".join(parts))
