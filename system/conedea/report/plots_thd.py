"""Figures of distortion: waveform and harmonics of one point (Figs. 5a/6a), SPL and THD against
frequency (Fig. 7) or amplitude (Figs. 5b/6b), and the spectrum of a two-tone (IMD) point."""

from __future__ import annotations

import numpy as np

from conedea_plant.elements import spl_of_amplitude

from conedea.report.plots import plt, save


def thd_point(path, points: list[dict], title: str):
    """Pressure over two periods and the harmonic amplitudes of each point (one per drive)."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    width = 0.8 / max(1, len(points))
    for i, pt in enumerate(points):
        t = np.asarray(pt["waveform"]["time_s"])
        p = np.asarray(pt["waveform"]["pressure_pa"])
        T = 1.0 / pt["frequency_hz"]
        ax1.plot(np.concatenate([t, t + T]) * 1e3, np.concatenate([p, p]) * 1e3,
                 label=f"{pt.get('label', pt['drive'])}: THD {100 * pt['thd']:.2f} %")
        k = np.arange(1, len(pt["harmonics_pa"]) + 1)
        ax2.bar(k + (i - (len(points) - 1) / 2) * width, np.asarray(pt["harmonics_pa"]) * 1e3, width,
                label=pt.get("label", pt["drive"]))
    ax1.set_xlabel("t [ms]")
    ax1.set_ylabel("p [mPa]")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.set_yscale("log")
    ax2.set_xlabel("harmonic k")
    ax2.set_ylabel("P_k [mPa]")
    ax2.set_xticks(np.arange(1, 11))
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3, which="both")
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def spl_thd(path, x, curves: dict[str, dict[str, list[float]]], xlabel: str, title: str, logx: bool = True):
    """SPL of the fundamental and THD against ``x`` for each drive (Fig. 7 style)."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, (name, c) in enumerate(curves.items()):
        xs = c.get("x", x)  # a curve may carry its own abscissae (e.g. a converged subset), drawn dashed
        style = dict(marker="x", ls="--", color=f"C{c['color']}") if "color" in c else dict(marker=".", color=f"C{i}")
        ax1.plot(xs, c["spl_db"], label=name, **style)
        ax2.plot(xs, 100 * np.asarray(c["thd"]), label=name, **style)
    ax1.set_ylabel("SPL of the fundamental [dB]")
    ax2.set_ylabel("THD [%]")
    ax2.set_yscale("log")
    ax2.set_xlabel(xlabel)
    for ax in (ax1, ax2):
        if logx:
            ax.set_xscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    ax1.set_title(title)
    fig.tight_layout()
    return save(fig, path)


def imd_spectrum(path, point: dict, title: str):
    """The tones and the side-bands of an IMD point (``conedea imd``) as sound pressure levels [dB re
    20 uPa, rms] against frequency (log axis)."""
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
    ax.set_ylabel("SPL of the component [dB re 20 uPa]")
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{title}\nIMD = d2 + d3 = {100 * point['imd']:.3g} % (d2 {100 * point['d2']:.3g} %, "
                 f"d3 {100 * point['d3']:.3g} %)", fontsize=9)
    fig.tight_layout()
    return save(fig, path)
