"""Figures of the linear analysis: SPL curves (Fig. 4a-b) and Bode plots, as PNG files.

Each function takes computed data (from :mod:`conedea.analysis.linear`) and a path; nothing here
computes physics. Frequencies are drawn in Hz on a log axis.
"""

from __future__ import annotations

import numpy as np

from conedea.report.plots import plt, save


def _mode_markers(ax, modes_hz, kinds, fmax):
    for i, (f, kind) in enumerate(zip(modes_hz, kinds)):
        if f <= fmax:
            ax.axvline(f, color="0.75", lw=0.8, ls=":", zorder=0)
            ax.annotate(f"{i + 1}", (f, 1.0), xycoords=("data", "axes fraction"), ha="center",
                        va="bottom", fontsize=8, color="0.3" if kind == "transverse" else "0.6")


def spl(path, frequency_hz, spl_db, spl_pumping_db, title, modes_hz=(), kinds=(), converged=None):
    """SPL against frequency with the pumping-mode part dashed and the modes marked (Fig. 4a);
    ``converged``: ``(label, spl_db)`` of a finer model on the same frequencies, drawn over it."""
    fig, ax = plt.subplots(figsize=(7, 4))
    f = np.asarray(frequency_hz)
    ax.semilogx(f, spl_db, color="C0", label="total")
    if converged is not None:
        ax.semilogx(f, converged[1], color="k", lw=0.9, label=converged[0])
    ax.semilogx(f, spl_pumping_db, "--", color="C3", label="pumping mode (mode 1)")
    _mode_markers(ax, modes_hz, kinds, f.max())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("SPL [dB re 20 uPa]")
    ax.set_title(title, pad=14)
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="lower right")
    return save(fig, path)


def spl_family(path, frequency_hz, curves: dict[str, np.ndarray], title):
    """Several SPL curves, e.g. against bias and amplitude (Fig. 4b)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, s in curves.items():
        ax.semilogx(frequency_hz, s, label=label)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("SPL [dB re 20 uPa]")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return save(fig, path)


def bode(path, frequency_hz, magnitude, phase_deg, magnitude_label, title, modes_hz=(), kinds=()):
    """Magnitude (log) and phase [deg] against frequency [Hz]."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    f = np.asarray(frequency_hz)
    ax1.loglog(f, magnitude)
    ax2.semilogx(f, phase_deg)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3, which="both")
    _mode_markers(ax1, modes_hz, kinds, f.max())
    ax1.set_ylabel(magnitude_label)
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    ax1.set_title(title, pad=14)
    fig.tight_layout()
    return save(fig, path)
