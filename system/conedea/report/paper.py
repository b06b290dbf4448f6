"""``conedea paper``: every result of the paper's Sect. 4 for one speaker, as figures, data and a report.

Each figure is a function of a :class:`Context` returning a :class:`Figure` (its files, the paper's
statements beside the numbers we get, the settings used). A figure that fails is reported in the
report with its error; the others are kept. Each figure takes the cheapest path for its result:
statics and the linear analysis for Figs. 2-4, the periodic steady-state solver (in parallel
processes) for the distortion of Figs. 5-7, and the FMU co-simulation where a time signal is the
result (the sound examples).
"""

from __future__ import annotations

import csv
import math
import signal
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from conedea_plant import ConeDEA, Parameters, drives
from conedea_plant.elements import spl_of_rms
from conedea_plant.linear import linearize, modes
from conedea_plant.options import Options
from conedea_plant.statics import equilibrium, force_displacement

from conedea.io import atomic_open, atomic_path, dumps, ensure_folder, locked, write_text
from conedea.report import plots
from conedea.report import plots_linear
from conedea.report import converged as conv
from conedea.report import plots_thd
from conedea.report.progress import Heartbeat, Progress
from conedea.report.render import html as _html, markdown as _markdown

BIAS = conv.BIAS  # V0 of Sect. 4.2-4.3 [V]
PANEL = {400.0: "a", 2000.0: "c"}  # the paper's panels of the waveforms at 400 Hz and 2 kHz (Figs. 5-6)


@dataclass
class Statement:
    claim: str  # what the paper says
    ours: str  # what we get
    holds: bool | None  # None: shown, not judged

    def __post_init__(self) -> None:  # a NumPy bool from a comparison becomes a Python one
        if self.holds is not None:
            self.holds = bool(self.holds)


@dataclass
class Figure:
    key: str
    title: str
    files: list[str] = field(default_factory=list)
    statements: list[Statement] = field(default_factory=list)
    settings: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)  # what we show where the paper says nothing


@dataclass
class Context:
    params: Parameters
    out: Path
    quick: bool
    workers: int | None
    progress: bool
    cache: dict[str, Any] = field(default_factory=dict)  # results shared between figures

    @property
    def model(self) -> ConeDEA:
        return ConeDEA(self.params)

    def bar(self, label: str, total: float) -> Progress:
        return Progress(label, total, enabled=None if self.progress else False)


def _write_csv(path: Path, header: list[str], columns: list) -> None:
    with atomic_open(path, "w") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in zip(*columns):
            w.writerow([f"{x:.10g}" if isinstance(x, float) else x for x in row])


def _save(draw: Callable[..., Any], path: Path, *args, **kwargs) -> Path:
    """Draw a figure with ``draw(*args, **kwargs)`` and write it to ``path`` (atomically)."""
    return plots.save(draw(*args, **kwargs), path)


def _write_json(path: Path, data: Any) -> None:
    write_text(path, dumps(data, indent=1, default=str))


#: how close a range of ours must come to a range the paper states, end by end (relative)
RANGE_TOLERANCE = 0.2


# --------------------------------------------------------------------------------- Fig. 2
def fig2(ctx: Context) -> Figure:
    fig = Figure("fig2", "Fig. 2: equilibrium profiles and force-displacement at 0 and 2.5 kV")
    model = ctx.model
    p = ctx.params
    eq0 = equilibrium(model, 0.0)
    eq25 = equilibrium(model, 2500.0, start=eq0)
    z = np.linspace(0.005, 0.02, 16 if ctx.quick else 31)
    with ctx.bar("Fig. 2", 2) as bar:
        f0 = force_displacement(model, 0.0, z, start=eq0)
        bar.update(1)
        f25 = force_displacement(model, 2500.0, z, start=eq25)
        bar.update(2)
    _save(plots.profiles, ctx.out / "fig2a_profiles.png", {"0 V": eq0.nodes, "2.5 kV": eq25.nodes}, p.r_i, p.r_o)
    _write_json(ctx.out / "fig2a_profiles.json", {
        "0V": {"r_m": eq0.nodes[0], "z_m": eq0.nodes[1]}, "2500V": {"r_m": eq25.nodes[0], "z_m": eq25.nodes[1]}})
    _save(plots.force_displacement, ctx.out / "fig2b_force_displacement.png", {"0 V": (z, f0), "2.5 kV": (z, f25)})
    _write_csv(ctx.out / "fig2b_force_displacement.csv", ["z_disc_m", "force_0V_N", "force_2500V_N"], [z, f0, f25])
    fig.files = ["fig2a_profiles.png", "fig2a_profiles.json", "fig2b_force_displacement.png",
                 "fig2b_force_displacement.csv"]
    lam1, lam2 = eq25.stretches
    e_max = 2500.0 * np.max(lam1 * lam2) / p.t0  # E = V / t with t = t0 / (lambda_1 lambda_2)
    fig.statements = [
        Statement("A voltage makes the membrane deform further out of plane: the disc moves away from the frame.",
                  f"z_disc = {eq0.z_disc * 1e3:.3f} mm at 0 V and {eq25.z_disc * 1e3:.3f} mm at 2.5 kV",
                  eq25.z_disc > eq0.z_disc),
        Statement("2.5 kV is roughly 80 kV/mm maximum electric field.", f"{e_max / 1e6:.1f} kV/mm",
                  60e6 < e_max < 100e6),
        Statement("At 2.5 kV the force-displacement curve lies below the one at 0 V (the DEA is softer "
                  "and pushes less against the spring).",
                  f"F(2.5 kV) - F(0 V) from {np.min(f25 - f0):.3f} N to {np.max(f25 - f0):.3f} N",
                  bool(np.all(f25 < f0))),
    ]
    fig.settings = {"elements": p.n,
                    "Newton relative residual": f"{max(eq0.relative_residual, eq25.relative_residual):.1e}"}
    return fig


# --------------------------------------------------------------------------------- Fig. 3
def fig3(ctx: Context) -> Figure:
    fig = Figure("fig3", f"Fig. 3: mode shapes below 3 kHz at V0 = {BIAS / 1e3:g} kV")
    model = ctx.model
    lin = linearize(model, BIAS)
    md = modes(lin)
    below = np.flatnonzero(md.frequencies_hz < 3000.0)
    r0, z0 = lin.equilibrium.nodes
    fine_model, fine_lin, fine = conv.converged_modes(ctx.params, BIAS, 3000.0)
    rc, zc = fine_lin.equilibrium.nodes
    overlay = None
    if MODES_OVERLAY(ctx.params.n):
        overlay = [(rc, zc, *conv.aligned_shape(model, md.shapes[:, i], fine_model, fine.shapes[:, i]), fine.frequencies_hz[i])
                   for i in below if i < fine.frequencies_hz.size]
    _save(plots.mode_shapes, ctx.out / "fig3_modes.png", r0, z0, [model.edge_displacements(md.shapes[:, i]) for i in below],
          md.frequencies_hz[below], [md.kinds[i] for i in below], ctx.params.r_i,
          title=f"Mode shapes below 3 kHz, V0 = {BIAS:g} V, n = {ctx.params.n} "
          f"(Fig. 3; thin: n = {conv.MODES_ELEMENTS})", converged=overlay)
    _write_json(ctx.out / "fig3_modes.json", {"frequencies_hz": md.frequencies_hz, "kinds": md.kinds,
                                               "shapes": md.shapes.T, "coordinates": model.state_names(),
                                               "converged_frequencies_hz": fine.frequencies_hz,
                                               "converged_kinds": fine.kinds, "converged_elements": conv.MODES_ELEMENTS})
    fig.files = ["fig3_modes.png", "fig3_modes.json"]
    kinds = list(md.kinds)
    want = {1: "pumping", 2: "transverse", 3: "radial", 4: "transverse", 5: "radial", 6: "transverse",
            7: "transverse", 8: "radial"}
    got = {i: kinds[i - 1] for i in want if i <= len(kinds)}
    f = md.frequencies_hz
    gaps = np.diff(f[1 : below.size])
    fig.statements = [
        Statement(f"{2 * ctx.params.n - 1} modes; 8 of them below 3 kHz (n = 5).",
                  f"{below.size} of {f.size} below 3 kHz: " + ", ".join(f"{x:.0f}" for x in f[below]) + " Hz",
                  below.size == 8 if ctx.params.n == 5 else None),
        Statement("Mode 1 is the pumping mode; modes 2, 4, 6, 7 are transverse; modes 3, 5, 8 are radial.",
                  ", ".join(f"{i}: {k}" for i, k in got.items()), got == want),
        Statement("The gap between the pumping mode and mode 2 is larger than the gap between consecutive "
                  "structural modes.",
                  f"{f[1] - f[0]:.0f} Hz against {np.mean(gaps):.0f} Hz on average between modes 2-8 "
                  f"(from {np.min(gaps):.0f} to {np.max(gaps):.0f} Hz)" if gaps.size else "too few modes",
                  bool(gaps.size and f[1] - f[0] > np.mean(gaps))),
        Statement(*conv.modes_offset(ctx.params.n, ctx.quick, md, fine), None),
        Statement("In all other modes the central disc does not move.",
                  f"disc share of the kinetic energy: {md.disc_energy_fraction[0]:.3f} in mode 1, at most "
                  f"{np.max(md.disc_energy_fraction[1:]):.4f} in the others",
                  bool(np.max(md.disc_energy_fraction[1:]) < 0.01)),
    ]
    fig.settings = {"elements": ctx.params.n, "bias_V": BIAS, "converged": f"n = {conv.MODES_ELEMENTS}"}
    return fig


def MODES_OVERLAY(n: int) -> bool:
    """The converged shapes are drawn over the n-element ones where the meshes nest."""
    return conv.MODES_ELEMENTS % n == 0


# --------------------------------------------------------------------------------- Fig. 4
def fig4(ctx: Context) -> Figure:
    from conedea.analysis.linear import LinearPlant

    fig = Figure("fig4", "Fig. 4: SPL at 1 m with the pumping-mode part; SPL against bias and amplitude")
    model = ctx.model
    f = np.geomspace(20.0, 3000.0, 300 if ctx.quick else 1000)
    plant = LinearPlant.at_bias(model, BIAS)
    curve = plant.spl_curve(f, 200.0)
    md = plant.undamped_modes
    fine_spl = conv.converged_spl(ctx.params, BIAS, f, 200.0)
    _save(plots_linear.spl, ctx.out / "fig4a_spl.png", f, curve.spl_db, curve.spl_pumping_db,
          f"SPL at 1 m, V0 = {BIAS:g} V, Va = 200 V, n = {ctx.params.n} (Fig. 4a)",
          md.frequencies_hz, md.kinds, converged=(f"converged (n = {conv.SPL_ELEMENTS})", fine_spl))
    _write_csv(ctx.out / "fig4a_spl.csv", ["frequency_hz", "spl_db", "spl_pumping_db", "spl_converged_db"],
               [f, curve.spl_db, curve.spl_pumping_db, fine_spl])
    family = {}
    for V0 in (1000.0, 1500.0, 2000.0):
        family[f"V0 = {V0:g} V, Va = 200 V"] = LinearPlant.at_bias(model, V0).spl_curve(f, 200.0).spl_db
    for Va in (100.0, 400.0):
        family[f"V0 = {BIAS:g} V, Va = {Va:g} V"] = plant.spl_curve(f, Va).spl_db
    _save(plots_linear.spl_family, ctx.out / "fig4b_spl_bias_amplitude.png", f, family,
          f"SPL against bias and amplitude, n = {ctx.params.n} (Fig. 4b)")
    _write_csv(ctx.out / "fig4b_spl_bias_amplitude.csv", ["frequency_hz", *family], [f, *family.values()])
    fig.files = ["fig4a_spl.png", "fig4a_spl.csv", "fig4b_spl_bias_amplitude.png", "fig4b_spl_bias_amplitude.csv"]
    # peaks of the SPL curve and the modes they sit at
    s = curve.spl_db
    peaks = [i for i in range(1, s.size - 1) if s[i] > s[i - 1] and s[i] >= s[i + 1] and f[i] > 100.0]
    top = sorted(peaks, key=lambda i: -s[i])[:2]
    nearest = [int(np.argmin(np.abs(md.frequencies_hz - f[i]))) + 1 for i in top]
    radial_peaks = [i for i in peaks if md.kinds[int(np.argmin(np.abs(md.frequencies_hz - f[i])))] == "radial"
                    and abs(md.frequencies_hz[int(np.argmin(np.abs(md.frequencies_hz - f[i])))] - f[i]) < 0.03 * f[i]]
    band = (f >= 300.0) & (f <= 3000.0)
    minor = float(np.mean(curve.spl_pumping_db[band] < curve.spl_db[band] - 6.0))
    low, high = np.mean(s[f < 200.0]), np.mean(s[f > 500.0])
    mean_by_bias = [np.mean(family[f"V0 = {V0:g} V, Va = 200 V"]) for V0 in (1000.0, 1500.0, 2000.0)]
    f2_by_bias = [modes(linearize(model, V0), count=2).frequencies_hz[1] for V0 in (1000.0, 1500.0, 2000.0)]
    doubling = float(np.mean(family[f"V0 = {BIAS:g} V, Va = 400 V"] - s))
    fig.statements = [
        Statement("The highest SPL is generated by modes 2 and 6 (transverse).",
                  f"the two highest peaks at {', '.join(f'{f[i]:.0f} Hz' for i in top)}, nearest modes {nearest}",
                  sorted(nearest) == [2, 6]),
        Statement("Modes 3, 5 and 8 (radial) induce no peak in the SPL.",
                  f"{len(radial_peaks)} peak(s) within 3 % of a radial mode", len(radial_peaks) == 0),
        Statement("Only a minor part of the SPL comes from the pumping mode, over most of the range.",
                  f"the pumping part is more than 6 dB below the total on {100 * minor:.0f} % of 300 Hz - 3 kHz",
                  minor > 0.8),
        Statement("The SPL at low frequency is significantly lower than at higher frequencies.",
                  f"mean {low:.1f} dB below 200 Hz against {high:.1f} dB above 500 Hz", high - low > 20.0),
        Statement("A higher bias increases the SPL and lowers the natural frequencies.",
                  f"mean SPL {', '.join(f'{m:.1f}' for m in mean_by_bias)} dB and f2 "
                  f"{', '.join(f'{x:.0f}' for x in f2_by_bias)} Hz at 1, 1.5, 2 kV",
                  bool(np.all(np.diff(mean_by_bias) > 0) and np.all(np.diff(f2_by_bias) < 0))),
        Statement(*conv.spl_offset(ctx.params.n, ctx.quick, f, s, fine_spl), None),
        Statement("Under linear dynamics the pressure is proportional to Va.",
                  f"doubling Va from 200 V to 400 V adds {doubling:.3f} dB", abs(doubling - 20 * math.log10(2)) < 1e-6),
    ]
    fig.settings = {"elements": ctx.params.n, "bias_V": BIAS, "amplitude_V": 200.0, "frequencies": f.size,
                    "disc radiation": False, "receptor": f"{ctx.params.h_r:g} m on the axis",
                    "converged": f"n = {conv.SPL_ELEMENTS}"}
    return fig


# --------------------------------------------------------------------------------- Figs. 5-6
def _amplitude_points(ctx: Context, label: str, drives: list[str]) -> dict:
    from conedea.analysis.distortion import thd_points

    amps = np.array([200.0, 400.0, 600.0, 800.0, 1000.0]) if ctx.quick else np.linspace(200.0, 1000.0, 9)
    specs = [(BIAS, a, f, d) for d in drives for f in (400.0, 2000.0) for a in amps]
    with ctx.bar(label, len(specs)) as bar:
        points = thd_points(ctx.params, specs, harmonics_count=12 if ctx.quick else 16, workers=ctx.workers,
                            waveform=True, progress=lambda done, total: bar.update(done))
    failed = [pt for pt in points if "error" in pt]
    if failed:
        raise RuntimeError(f"{len(failed)} point(s) failed, e.g. {failed[0]['error']}")
    table = {}
    for pt in points:
        table[(pt["drive"], pt["frequency_hz"], pt["amplitude_V"])] = pt
    return {"amplitudes": amps, "points": table}


def _ranges(ctx, data, drive):
    out = {}
    for f in (400.0, 2000.0):
        thd = np.array([data["points"][(drive, f, a)]["thd"] for a in data["amplitudes"]])
        spl = np.array([data["points"][(drive, f, a)]["spl_db"] for a in data["amplitudes"]])
        out[f] = (thd, spl)
    return out


def _converged_points(ctx: Context) -> dict:
    """The converged model's THD points for Figs. 5-7 (computed once): the amplitudes of Figs. 5-6
    (quick: the largest) and every third frequency of Fig. 7 (quick: every fifth), both
    drives."""
    if "converged" in ctx.cache:
        return ctx.cache["converged"]
    amps = np.array([1000.0]) if ctx.quick else np.linspace(200.0, 1000.0, 9)
    step = 5 if ctx.quick else 3
    freqs = _fig7_frequencies(ctx)[::step]
    specs = [(BIAS, a, f, d) for d in ("sine", "sqrt") for f in (400.0, 2000.0) for a in amps]
    specs += [(BIAS, 600.0, f, d) for d in ("sine", "sqrt") for f in freqs]
    with ctx.bar("converged model", 2 * len(specs)) as bar:
        points = conv.converged_thd(ctx.params, specs, ctx.quick, ctx.workers, progress=lambda d, t: bar.update(d))
    ctx.cache["converged"] = {"amplitudes": amps, "frequencies": freqs, "step": step, "points": points}
    return ctx.cache["converged"]


def _fig7_frequencies(ctx: Context) -> np.ndarray:
    return np.geomspace(100.0, 3000.0, 16 if ctx.quick else 60)


def fig5(ctx: Context) -> Figure:
    fig = Figure("fig5", "Fig. 5: sine drive, pressure waveforms, SPL and THD against amplitude at 400 Hz and 2 kHz")
    data = ctx.cache["amplitude_points"] = _amplitude_points(ctx, "Figs. 5-6", ["sine", "sqrt"])
    amps = data["amplitudes"]
    rows = []
    for f in (400.0, 2000.0):
        pts = [data["points"][("sine", f, a)] for a in amps]
        shown = [dict(pts[i], label=f"Va = {amps[i]:g} V") for i in (-1, len(pts) // 2, 0)]
        _save(plots_thd.thd_point, ctx.out / f"fig5_waveforms_{int(f)}hz.png", shown,
              f"sine drive at f = {f:g} Hz, V0 = {BIAS:g} V: pressure and harmonics (Fig. 5{PANEL[f]})")
        rows += [(f, a, pt["thd"], pt["spl_db"]) for a, pt in zip(amps, pts)]
    r = _ranges(ctx, data, "sine")
    curves = {f"{int(f)} Hz": {"thd": r[f][0].tolist(), "spl_db": r[f][1].tolist()} for f in (400.0, 2000.0)}
    cv = _converged_points(ctx)
    for i, f in enumerate((400.0, 2000.0)):
        pts = [cv["points"][(BIAS, a, f, "sine")] for a in cv["amplitudes"]]
        curves[f"{int(f)} Hz converged"] = {"x": cv["amplitudes"], "color": i, "thd": [p["thd"] for p in pts],
                                            "spl_db": [p["spl_db"] for p in pts]}
    _save(plots_thd.spl_thd, ctx.out / "fig5_spl_thd_vs_amplitude.png", amps, curves, "Va [V]",
          f"sine drive, V0 = {BIAS:g} V, n = {ctx.params.n} (Fig. 5b, 5d)", logx=False)
    _write_csv(ctx.out / "fig5_spl_thd_vs_amplitude.csv", ["frequency_hz", "amplitude_V", "thd", "spl_db"],
               [list(c) for c in zip(*rows)])
    fig.files = ["fig5_waveforms_400hz.png", "fig5_waveforms_2000hz.png", "fig5_spl_thd_vs_amplitude.png",
                 "fig5_spl_thd_vs_amplitude.csv"]
    t400, s400 = r[400.0]
    t2k, s2k = r[2000.0]

    def within(values, lo, hi):
        """Our range matches the paper's ``lo`` to ``hi``: each end within RANGE_TOLERANCE of the paper's."""
        return bool(abs(np.min(values) / lo - 1.0) <= RANGE_TOLERANCE and abs(np.max(values) / hi - 1.0) <= RANGE_TOLERANCE)

    fig.statements = [
        Statement("Sine drive: the THD ranges from 10 to 40 % at low frequency (400 Hz).",
                  f"{100 * t400.min():.1f} - {100 * t400.max():.1f} % for Va = {amps[0]:g} - {amps[-1]:g} V "
                  f"(holds if each end is within {100 * RANGE_TOLERANCE:.0f} % of the paper's)",
                  within(t400, 0.10, 0.40)),
        Statement("Sine drive: the THD is 2 - 10 % at 2 kHz.",
                  f"{100 * t2k.min():.1f} - {100 * t2k.max():.1f} % for Va = {amps[0]:g} - {amps[-1]:g} V "
                  f"(holds if each end is within {100 * RANGE_TOLERANCE:.0f} % of the paper's)",
                  within(t2k, 0.02, 0.10)),
        Statement("A larger amplitude increases both the SPL and the THD.",
                  f"SPL +{s400[-1] - s400[0]:.1f} dB and THD x{t400[-1] / t400[0]:.1f} at 400 Hz from "
                  f"{amps[0]:g} to {amps[-1]:g} V",
                  bool(np.all(np.diff(s400) > 0) and np.all(np.diff(t400) > 0) and np.all(np.diff(s2k) > 0))),
        Statement("The THD is larger at low frequency than at high frequency.",
                  f"{100 * np.median(t400):.1f} % at 400 Hz against {100 * np.median(t2k):.1f} % at 2 kHz (medians)",
                  bool(np.median(t400) > np.median(t2k))),
        Statement(*conv.thd_offset(ctx.params.n, ctx.quick, [(f"{f:g} Hz, Va = {a:g} V", data["points"][("sine", f, a)]["thd"],
                                     cv["points"][(BIAS, a, f, "sine")]["thd"], cv["points"][(BIAS, a, f, "sine")]["estimate"])
                                    for f in (400.0, 2000.0) for a in sorted({cv["amplitudes"][0], 600.0, cv["amplitudes"][-1]})
                                    if (BIAS, a, f, "sine") in cv["points"]]), None),
    ]
    fig.settings = {"method": "periodic steady state (harmonic balance)", "harmonics": 12 if ctx.quick else 16,
                    "elements": ctx.params.n, "bias_V": BIAS}
    return fig


def fig6(ctx: Context) -> Figure:
    fig = Figure("fig6", "Fig. 6: sine against square-rooted drive at 400 Hz and 2 kHz")
    data = ctx.cache.get("amplitude_points") or _amplitude_points(ctx, "Fig. 6", ["sine", "sqrt"])
    amps = data["amplitudes"]
    for f in (400.0, 2000.0):
        pts = [data["points"][(d, f, amps[-1])] for d in ("sine", "sqrt")]
        _save(plots_thd.thd_point, ctx.out / f"fig6_waveforms_{int(f)}hz.png", pts,
              f"sine and square-rooted drive at f = {f:g} Hz, V0 = {BIAS:g} V, Va = {amps[-1]:g} V (Fig. 6{PANEL[f]})")
    rs, rq = _ranges(ctx, data, "sine"), _ranges(ctx, data, "sqrt")
    curves = {f"{d} {int(f)} Hz": {"thd": r[f][0].tolist(), "spl_db": r[f][1].tolist()}
              for d, r in (("sine", rs), ("sqrt", rq)) for f in (400.0, 2000.0)}
    cv = _converged_points(ctx)
    for i, (d, f) in enumerate((d, f) for d in ("sine", "sqrt") for f in (400.0, 2000.0)):
        pts = [cv["points"][(BIAS, a, f, d)] for a in cv["amplitudes"]]
        curves[f"{d} {int(f)} Hz converged"] = {"x": cv["amplitudes"], "color": i, "thd": [p["thd"] for p in pts],
                                                "spl_db": [p["spl_db"] for p in pts]}
    csv_curves = {k: c for k, c in curves.items() if "x" not in c}
    _save(plots_thd.spl_thd, ctx.out / "fig6_thd_vs_amplitude.png", amps, curves, "Va [V]",
          f"sine and square-rooted drive, V0 = {BIAS:g} V (Fig. 6b, 6d)", logx=False)
    _write_csv(ctx.out / "fig6_thd_vs_amplitude.csv", ["amplitude_V", *[f"thd {k}" for k in csv_curves]],
               [amps, *[c["thd"] for c in csv_curves.values()]])
    fig.files = ["fig6_waveforms_400hz.png", "fig6_waveforms_2000hz.png", "fig6_thd_vs_amplitude.png",
                 "fig6_thd_vs_amplitude.csv"]
    r400 = rs[400.0][0] / rq[400.0][0]
    r2k = rs[2000.0][0] / rq[2000.0][0]
    fig.statements = [
        Statement("The square-rooted drive roughly halves the THD at 400 Hz.",
                  f"sine/sqrt THD ratio {r400.min():.2f} - {r400.max():.2f} (median {np.median(r400):.2f})",
                  bool(1.5 <= np.median(r400) <= 3.0)),
        Statement("... and decreases it by a factor 4 at 2 kHz.",
                  f"ratio {r2k.min():.2f} - {r2k.max():.2f} (median {np.median(r2k):.2f})", bool(3.0 <= np.median(r2k) <= 6.0)),
        Statement("The pressure amplitude is similar at the two frequencies.",
                  f"SPL of the fundamental at Va = {amps[-1]:g} V: {rq[400.0][1][-1]:.1f} dB at 400 Hz, "
                  f"{rq[2000.0][1][-1]:.1f} dB at 2 kHz", abs(rq[400.0][1][-1] - rq[2000.0][1][-1]) < 3.0),
        Statement(*conv.ratio_offset(ctx.params.n, ctx.quick, data, cv), None),
    ]
    fig.settings = {"method": "periodic steady state (harmonic balance)", "elements": ctx.params.n}
    return fig


# --------------------------------------------------------------------------------- Fig. 7
def fig7(ctx: Context) -> Figure:
    from conedea.analysis.distortion import thd_points

    fig = Figure("fig7", "Fig. 7: SPL and THD against frequency, V0 = 1.5 kV, Va = 600 V, both drives")
    freqs = _fig7_frequencies(ctx)
    specs = [(BIAS, 600.0, f, d) for d in ("sine", "sqrt") for f in freqs]
    with ctx.bar("Fig. 7", len(specs)) as bar:
        points = thd_points(ctx.params, specs, harmonics_count=12 if ctx.quick else 16, workers=ctx.workers,
                            progress=lambda done, total: bar.update(done))
    failed = [pt for pt in points if "error" in pt]
    if failed:
        raise RuntimeError(f"{len(failed)} point(s) failed, e.g. {failed[0]['error']}")
    curves = {d: {"thd": [pt["thd"] for pt in points if pt["drive"] == d],
                  "spl_db": [pt["spl_db"] for pt in points if pt["drive"] == d]} for d in ("sine", "sqrt")}
    cv = _converged_points(ctx)
    shown = dict(curves)
    for i, d in enumerate(("sine", "sqrt")):
        pts = [cv["points"][(BIAS, 600.0, f, d)] for f in cv["frequencies"]]
        shown[f"{d} converged"] = {"x": cv["frequencies"], "color": i, "thd": [p["thd"] for p in pts],
                                   "spl_db": [p["spl_db"] for p in pts]}
    _save(plots_thd.spl_thd, ctx.out / "fig7_spl_thd_vs_frequency.png", freqs, shown, "f [Hz]",
          f"V0 = {BIAS:g} V, Va = 600 V, n = {ctx.params.n} (Fig. 7)",
          modes_hz=modes(linearize(ctx.model, BIAS)).frequencies_hz)
    _write_csv(ctx.out / "fig7_spl_thd_vs_frequency.csv",
               ["frequency_hz", "spl_sine_db", "thd_sine", "spl_sqrt_db", "thd_sqrt"],
               [freqs, curves["sine"]["spl_db"], curves["sine"]["thd"], curves["sqrt"]["spl_db"], curves["sqrt"]["thd"]])
    fig.files = ["fig7_spl_thd_vs_frequency.png", "fig7_spl_thd_vs_frequency.csv"]
    ts, tq = np.array(curves["sine"]["thd"]), np.array(curves["sqrt"]["thd"])
    ss, sq = np.array(curves["sine"]["spl_db"]), np.array(curves["sqrt"]["spl_db"])
    same = float(np.mean(np.abs(ss - sq) < 1.0))
    lower = float(np.mean(tq < ts))
    slope = float(np.polyfit(np.log(freqs), np.log(ts), 1)[0])
    fig.statements = [
        Statement("Both waveforms give nearly identical SPL over most of the range.",
                  f"within 1 dB at {100 * same:.0f} % of the frequencies", same > 0.8),
        Statement("The square-rooted waveform reduces the THD.", f"lower THD at {100 * lower:.0f} % of the frequencies",
                  lower > 0.7),
        Statement("The THD has an average decreasing trend with the frequency.",
                  f"log-log slope of the sine drive's THD {slope:.2f}", slope < 0),
        Statement(*conv.sweep_offset(ctx.params.n, ctx.quick, freqs, curves, cv), None),
    ]
    fig.settings = {"method": "periodic steady state (harmonic balance)", "frequencies": freqs.size,
                    "elements": ctx.params.n}
    return fig


# --------------------------------------------------------------------------------- sound
def _music_like(rate: int, duration: float) -> np.ndarray:
    """A short synthetic melody: notes with a few harmonics and smooth envelopes, peak 0.9."""
    t = np.arange(int(rate * duration)) / rate
    notes = [261.63, 329.63, 392.0, 523.25, 440.0, 349.23]
    seg = duration / len(notes)
    s = np.zeros_like(t)
    for i, f0 in enumerate(notes):
        tau = t - i * seg
        env = np.where((tau >= 0) & (tau < seg), np.sin(np.pi * np.clip(tau / seg, 0, 1)) ** 2, 0.0)
        s += env * sum(a * np.sin(2 * np.pi * k * f0 * t) for k, a in ((1, 1.0), (2, 0.4), (3, 0.2)))
    return 0.9 * s / np.max(np.abs(s))


def _tone_burst(rate: int, duration: float, f: float = 1000.0) -> np.ndarray:
    t = np.arange(int(rate * duration)) / rate
    window = np.where((t > 0.1 * duration) & (t < 0.6 * duration),
                      np.sin(np.pi * (t - 0.1 * duration) / (0.5 * duration)) ** 2, 0.0)
    return 0.9 * window * np.sin(2 * np.pi * f * t)


def sound(ctx: Context) -> Figure:
    from scipy.io import wavfile

    from conedea.report.audio import write_pressure_wav
    from conedea.cosim.master import CoSimulation
    from conedea.cosim.speaker import speaker_system

    fig = Figure("sound", "Predicted sound: a tone burst and a music-like signal, both drives (co-simulation)")
    rate = 48000
    signals = {"tone_burst": _tone_burst(rate, 0.04 if ctx.quick else 0.1),
               "music": _music_like(rate, 0.12 if ctx.quick else 0.6)}
    rows = []
    with ctx.bar("sound", len(signals) * 2) as bar:
        for name, s in signals.items():
            src = ctx.out / f"sound_{name}_input.wav"
            with atomic_path(src) as tmp:
                wavfile.write(tmp, rate, (s * 32767).astype(np.int16))
            fig.files.append(src.name)
            for drive, mapping in (("sine", drives.SINE), ("sqrt", drives.SQUARE_ROOTED)):
                system = speaker_system(ctx.params, "wav", {"V0": BIAS, "Va": 600.0, "t_start": 0.0,
                                                            "file": str(src.resolve()), "mapping": mapping},
                                        Options(rtol=1e-5, fmus="fused"))
                res = CoSimulation(system).run((s.size - 1) / rate, 1.0 / rate, record=[("speaker", "p")])
                p = res["speaker.p"][: s.size]
                out = write_pressure_wav(ctx.out / f"sound_{name}_{drive}.wav", p, rate)
                fig.files.append(out.path.name)
                rms = float(np.sqrt(np.mean(p**2)))
                rows.append(f"{name}, {drive}: peak {out.peak_pa:.3f} Pa, {spl_of_rms(max(rms, 1e-30)):.1f} dB")
                bar.update(len(fig.files) - len(signals))
    fig.notes = ["The paper makes no statement on the sound. The predicted pressure at 1 m, as float WAV "
                 "scaled to its peak (the pascal per full scale in each file's metadata): " + "; ".join(rows)]
    fig.settings = {"method": "co-simulation of the WAV driver and the fused speaker FMU (DEA and radiator)",
                    "sample rate": rate,
                    "bias_V": BIAS, "amplitude_V": 600.0, "integrator rtol": 1e-5}
    return fig


from conedea.report.paper_air import air_loading  # noqa: E402 (beyond the paper: issue 15)

FIGURES: list[Callable[[Context], Figure]] = [fig2, fig3, fig4, fig5, fig6, fig7, sound, air_loading]


def run_paper(params: Parameters, out: str | Path = "results", quick: bool = False, workers: int | None = None,
              progress: bool = True, only: list[str] | None = None) -> dict[str, Any]:
    """Every figure into ``out`` with the report. SIGINT stops after the figures done, whose report
    and summary (marked ``interrupted``) are written before it ends the command; a second paper
    into the same ``out`` while this one runs is refused (a lock)."""
    out = ensure_folder(out)
    with locked(out, ".paper.lock", wait=False, what="another paper"):
        ctx = Context(params, out, quick, workers, progress)
        _write_json(out / "parameters.json", params.as_dict())
        start = time.perf_counter()
        figures: list[Figure] = []
        try:
            for make in FIGURES:
                if not only or make.__name__ in only:
                    figures.append(_one_figure(make, ctx))
        except KeyboardInterrupt as exc:
            from conedea.interrupt import signal_number

            _report(figures, ctx, time.perf_counter() - start,
                    interrupted="SIGTERM" if signal_number(exc) == signal.SIGTERM else "SIGINT")
            raise
        return _report(figures, ctx, time.perf_counter() - start)


def _one_figure(make: Callable[[Context], Figure], ctx: Context) -> Figure:
    t = time.perf_counter()
    try:
        with Heartbeat(f"paper: {make.__name__}", enabled=ctx.progress):
            fig = make(ctx)
    except Exception as exc:  # a failed figure is reported, the others are kept
        fig = Figure(make.__name__, f"{make.__name__}: failed", error=f"{type(exc).__name__}: {exc}")
        write_text(ctx.out / f"{make.__name__}_error.txt", traceback.format_exc())
    fig.seconds = time.perf_counter() - t
    return fig


def _report(figures: list[Figure], ctx: Context, total: float, interrupted: str = "") -> dict[str, Any]:
    out = ctx.out
    md = _markdown(figures, ctx, total)
    if interrupted:
        md += f"\n\n**Interrupted** ({interrupted}): only the figures above were computed.\n"
    write_text(out / "report.md", md)
    write_text(out / "report.html", _html(md, out))
    summary = {"out": str(out), "seconds": total, "quick": ctx.quick, "figures": [
        {"key": f.key, "title": f.title, "files": f.files, "error": f.error, "seconds": f.seconds,
         "statements": [s.__dict__ for s in f.statements], "notes": f.notes} for f in figures]}
    if interrupted:
        summary["interrupted"] = True
    _write_json(out / "summary.json", summary)
    return summary
