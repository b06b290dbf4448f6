"""Figures of the linear analysis: SPL curves (Fig. 4a-b) and Bode plots.

Each function takes computed data (from :mod:`conedea.analysis.linear`) and returns the figure
(:func:`conedea.report.plots.save` writes it); nothing here computes physics. Frequencies are drawn
in Hz on a log axis, levels in dB.
"""

from __future__ import annotations

import numpy as np

from conedea.report.plots import axes, legend_outside, plt

#: the SPL axis label (Eq. 15)
SPL_LABEL = "SPL [dB re 20 µPa]"


def _mode_markers(ax, modes_hz, kinds, fmax):
    for i, (f, kind) in enumerate(zip(modes_hz, kinds)):
        if f <= fmax:
            ax.axvline(f, color="0.75", lw=0.8, ls=":", zorder=0)
            ax.annotate(f"{i + 1}", (f, 1.0), xycoords=("data", "axes fraction"), ha="center",
                        va="bottom", fontsize=8, color="0.3" if kind == "transverse" else "0.6")


def spl(frequency_hz, spl_db, spl_pumping_db, title, modes_hz=(), kinds=(), converged=None, ax=None):
    """SPL against frequency with the pumping-mode part dashed and the modes marked (Fig. 4a);
    ``converged``: ``(label, spl_db)`` of a finer model on the same frequencies, drawn over it."""
    fig, ax = axes(ax, figsize=(7, 4))
    f = np.asarray(frequency_hz)
    ax.semilogx(f, spl_db, color="C0", label="total")
    if converged is not None:
        ax.semilogx(f, converged[1], color="k", lw=0.9, label=converged[0])
    ax.semilogx(f, spl_pumping_db, "--", color="C3", label="pumping mode (mode 1)")
    _mode_markers(ax, modes_hz, kinds, f.max())
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(SPL_LABEL)
    ax.set_title(title, pad=14)
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    return fig


def spl_family(frequency_hz, curves: dict[str, np.ndarray], title, ax=None):
    """Several SPL curves, e.g. against bias and amplitude (Fig. 4b)."""
    fig, ax = axes(ax, figsize=(7, 4))
    for label, s in curves.items():
        ax.semilogx(frequency_hz, s, label=label)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(SPL_LABEL)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax)
    return fig


def bode(frequency_hz, magnitude, phase_deg, signal: str, unit: str, title, modes_hz=(), kinds=(), ax=None):
    """Magnitude in dB re 1 ``unit`` and phase [deg] against frequency [Hz] (log)."""
    if ax is None:
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    else:
        ax1, ax2 = ax
        fig = ax1.figure
    f = np.asarray(frequency_hz)
    with np.errstate(divide="ignore"):
        ax1.semilogx(f, 20.0 * np.log10(np.abs(magnitude)))
    ax2.semilogx(f, phase_deg)
    for a in (ax1, ax2):
        a.grid(alpha=0.3, which="both")
    _mode_markers(ax1, modes_hz, kinds, f.max())
    ax1.set_ylabel(f"|{signal}/dV| [dB re 1 {unit}]")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    ax1.set_title(title, pad=14)
    fig.tight_layout()
    return fig
