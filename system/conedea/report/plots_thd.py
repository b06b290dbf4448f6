"""Figures of distortion: waveform and harmonics of one point (Figs. 5a/6a), SPL and THD against
frequency (Fig. 7) or amplitude (Figs. 5b/6b), and the spectrum of a two-tone (IMD) point. Each
function returns the figure (:func:`conedea.report.plots.save` writes it); nothing here computes
physics.

Harmonic amplitudes below :data:`NOISE_FLOOR` times the fundamental are numerical noise of the
solver (the square-rooted drive's odd harmonics come out at 1e-12 mPa), not data: their bars are not
drawn, and the figure says so. A THD above 100 % is explained where the numbers show why: when the
fundamental's SPL has a dip there, the fundamental sits in an anti-resonance while its harmonics do
not.
"""

from __future__ import annotations

import numpy as np

from conedea_plant.elements import spl_of_amplitude

from conedea.report.plots import legend_outside, plt
from conedea.report.plots_linear import SPL_LABEL

#: harmonics below this fraction of the fundamental are not drawn (numerical noise)
NOISE_FLOOR = 1e-6


def _percent_axis(ax):
    """A log THD axis with plain percent ticks (1, 2, 5, 10, 20, 50 ..., never "4x10^1")."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def thd_point(points: list[dict], title: str):
    """Pressure over two periods and the harmonic amplitudes of each point (one per drive)."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.8))
    width = 0.8 / max(1, len(points))
    for i, pt in enumerate(points):
        t = np.asarray(pt["waveform"]["time_s"])
        p = np.asarray(pt["waveform"]["pressure_pa"])
        T = 1.0 / pt["frequency_hz"]
        ax1.plot(np.concatenate([t, t + T]) * 1e3, np.concatenate([p, p]) * 1e3,
                 label=f"{pt.get('label', pt['drive'])}: THD {100 * pt['thd']:.2f} %")
        amps = np.asarray(pt["harmonics_pa"], dtype=float)
        shown = np.where(amps >= NOISE_FLOOR * amps[0], amps, np.nan)
        k = np.arange(1, amps.size + 1)
        ax2.bar(k + (i - (len(points) - 1) / 2) * width, shown * 1e3, width, label=pt.get("label", pt["drive"]))
    ax1.set_xlabel("t [ms]")
    ax1.set_ylabel("p [mPa]")
    ax1.grid(alpha=0.3)
    legend_outside(ax1)
    ax2.set_yscale("log")
    ax2.set_xlabel("harmonic k")
    ax2.set_ylabel("P_k [mPa]")
    ax2.set_xticks(np.arange(1, 11))
    ax2.grid(alpha=0.3, which="both")
    ax2.text(0.0, -0.22, f"harmonics below {NOISE_FLOOR:g} of the fundamental (numerical noise) are not drawn",
             transform=ax2.transAxes, fontsize=7, color="0.35")
    legend_outside(ax2)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _why_large(x, spl_db, i: int, modes_hz) -> str:
    """Why the THD at ``x[i]`` exceeds 100 %, from the numbers: the fundamental's SPL has a local
    minimum there (within one point: an anti-resonance of the fundamental), or a low harmonic k f
    lies within 5 % of an eigenfrequency (that harmonic is resonant), or neither."""
    lo, hi = max(i - 1, 0), min(i + 2, len(spl_db))
    j = lo + int(np.argmin(spl_db[lo:hi]))
    if 0 < j < len(spl_db) - 1 and spl_db[j] < spl_db[j - 1] and spl_db[j] < spl_db[j + 1]:
        return "the fundamental sits in an anti-resonance (SPL dip)"
    for k in (2, 3, 4):
        for m, f_mode in enumerate(modes_hz):
            if abs(k * x[i] / f_mode - 1.0) < 0.05:
                return f"{k} f = {k * x[i]:.0f} Hz lies on mode {m + 1} ({f_mode:.0f} Hz): that harmonic is resonant"
    return "the harmonics exceed the fundamental"


def _explain_large_thd(ax, x, curves: dict[str, tuple[np.ndarray, np.ndarray]], modes_hz) -> None:
    """Annotate the largest THD of every run of frequencies with THD above 100 % (one note per place,
    the curve with the largest THD there), with :func:`_why_large`."""
    notes: list[tuple[float, float, int, np.ndarray]] = []
    for spl, thd in curves.values():
        above = np.flatnonzero(thd > 100.0)
        for run in np.split(above, np.flatnonzero(np.diff(above) > 1) + 1) if above.size else []:
            i = int(run[np.argmax(thd[run])])
            notes.append((thd[i], x[i], i, spl))
    done: list[float] = []
    for value, xi, i, spl in sorted(notes, key=lambda n: -n[0]):
        if any(abs(np.log(xi / d)) < np.log(1.3) for d in done):
            continue
        done.append(xi)
        ax.annotate(f"THD {value:.0f} % at {xi:.0f} Hz:\n{_why_large(x, spl, i, modes_hz)}", (xi, value),
                    textcoords="offset points", xytext=(14, -2), fontsize=7, va="top",
                    arrowprops={"arrowstyle": "->", "lw": 0.6})


def spl_thd(x, curves: dict[str, dict[str, list[float]]], xlabel: str, title: str, logx: bool = True,
            modes_hz=None):
    """SPL of the fundamental and THD [%] against ``x`` for each drive (Fig. 7 style). A curve may
    carry its own abscissae (``"x"``, e.g. a converged subset, drawn dashed in colour ``"color"``).
    With ``modes_hz`` (``x`` is then the frequency [Hz]), every THD above 100 % of the curves on
    ``x`` gets a note saying why."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    x = np.asarray(x, dtype=float)
    drawn = {}
    for i, (name, c) in enumerate(curves.items()):
        xs = c.get("x", x)
        style = dict(marker="x", ls="--", color=f"C{c['color']}") if "color" in c else dict(marker=".", color=f"C{i}")
        spl, thd = np.asarray(c["spl_db"], dtype=float), 100 * np.asarray(c["thd"], dtype=float)
        ax1.plot(xs, spl, label=name, **style)
        ax2.plot(xs, thd, label=name, **style)
        if "x" not in c:
            drawn[name] = (spl, thd)
    if modes_hz is not None:
        _explain_large_thd(ax2, x, drawn, np.asarray(modes_hz, dtype=float))
    ax1.set_ylabel(f"fundamental {SPL_LABEL}")
    ax2.set_ylabel("THD [%]")
    _percent_axis(ax2)
    ax2.set_xlabel(xlabel)
    for ax in (ax1, ax2):
        if logx:
            ax.set_xscale("log")
        ax.grid(alpha=0.3, which="both")
        legend_outside(ax)
    ax1.set_title(title)
    fig.tight_layout()
    return fig


def imd_spectrum(point: dict, title: str):
    """The tones and the side-bands of an IMD point (``conedea imd``) as sound pressure levels [dB re
    20 µPa, rms] against frequency (log axis)."""
    f1, f2 = point["f1_hz"], point["f2_hz"]
    lines = {"f1": f1, "f2": f2, "f2-2f1": f2 - 2 * f1, "f2-f1": f2 - f1, "f2+f1": f2 + f1, "f2+2f1": f2 + 2 * f1}
    amplitudes = {**point["tones_pa"], **point["sidebands_pa"]}
    fig, ax = plt.subplots(figsize=(7, 4))
    floor = None
    for name, f in lines.items():
        level = float(spl_of_amplitude(max(amplitudes[name], 1e-12)))
        floor = level if floor is None else min(floor, level)
        ax.plot([f, f], [-200, level], color="C0" if name in ("f1", "f2") else "C1", lw=2)
        ax.annotate(name, (f, level), textcoords="offset points", xytext=(0, 4), ha="center", fontsize=8)
    ax.set_ylim(floor - 10, None)
    ax.set_xscale("log")
    ticks = sorted(lines.values())
    ax.set_xticks(ticks, [f"{f:g}" for f in ticks])
    ax.minorticks_off()
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel(f"component {SPL_LABEL}")
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{title}\nIMD = d2 + d3 = {100 * point['imd']:.3g} % (d2 {100 * point['d2']:.3g} %, "
                 f"d3 {100 * point['d3']:.3g} %)", fontsize=9)
    fig.tight_layout()
    return fig
