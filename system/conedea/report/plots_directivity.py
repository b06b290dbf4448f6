"""Figures of the directivity: a polar plot of SPL against angle per frequency, and the directivity
index against frequency (log axis). Nothing here computes physics."""

from __future__ import annotations

import numpy as np

from conedea.report.plots import plt, save


def polar(path, result):
    """SPL [dB] against the angle from the axis (0-90 deg, the front half space), one line per frequency,
    and the directivity index [dB] against frequency [Hz]."""
    fig = plt.figure(figsize=(10, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="polar")
    th = np.radians(result.angles_deg)
    for f, row in zip(result.frequencies_hz, result.spl_db):
        ax.plot(th, row, marker="o", ms=3, label=f"{f:g} Hz")
    top = float(np.max(result.spl_db))
    ax.set_rlim(top - 40.0, top + 2.0)
    ax.set_thetamin(0)
    ax.set_thetamax(90)
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    ax.set_ylabel("SPL [dB re 20 µPa]", labelpad=28)
    ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(1.1, -0.12))
    ax.set_title(f"SPL against the angle from the axis [deg]\nat {result.distance_m:g} m, V0 = "
                 f"{result.bias_voltage:g} V, Va = {result.amplitude:g} V", pad=22)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.semilogx(result.index_frequency_hz, result.index_curve_db, color="0.3")
    ax2.semilogx(result.frequencies_hz, result.directivity_index_db, "o", color="C3", ms=4,
                 label="frequencies of the polar plot")
    ax2.legend(fontsize=8)
    ax2.set_xlabel("frequency [Hz]")
    ax2.set_ylabel("directivity index [dB]")
    ax2.set_title("directivity index (front half space)")
    ax2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return save(fig, path)
