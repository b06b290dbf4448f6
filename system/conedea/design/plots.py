"""Figures of the designer tools; each returns the matplotlib figure (nothing is saved here)."""

from __future__ import annotations

import numpy as np

LABELS = {"spl": "SPL [dB re 20 µPa]", "thd": "THD [%]", "modes": "eigenfrequency [Hz]", "z_disc": "disc position z_disc [mm]"}
TITLES = {"spl": "SPL", "thd": "THD", "modes": "the eigenfrequencies", "z_disc": "z_disc"}
SCALE = {"spl": 1.0, "thd": 100.0, "modes": 1.0, "z_disc": 1e3}
SENS_LABELS = {"spl": "dSPL / d ln p [dB]", "thd": "dTHD / d ln p [% points]", "modes": "df / d ln p [Hz]",
               "z_disc": "dz_disc / d ln p [mm]"}


def _axes(ax, figsize=(7.5, 4.5)):
    from conedea.io import matplotlib_config_place

    matplotlib_config_place()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax.figure, ax


AUDIO_TICKS = (10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000)


def _log_frequency(ax):
    """Log frequency axis with the audio engineer's ticks (20, 50, 100, 200, 500 Hz, 1, 2, 5 kHz...)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    ax.set_xscale("log")
    ax.set_xlabel("frequency [Hz]")
    ax.xaxis.set_major_locator(FixedLocator(AUDIO_TICKS))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k" if x >= 1000 else f"{x:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.grid(True, which="both", alpha=0.3)


def sensitivity_figure(sens, ax=None):
    fig, ax = _axes(ax)
    q = sens.spec.name
    names = list(sens.derivatives)
    scale = SCALE[q]
    if q in ("spl", "thd"):
        f = np.asarray(sens.spec.frequencies)
        for name in names:
            ax.plot(f, scale * sens.derivatives[name], label=name)
        _log_frequency(ax)
        ax.axhline(0.0, color="k", lw=0.6)
    else:
        d = np.array([sens.derivatives[n] for n in names]) * scale  # (parameters, points)
        width = 0.8 / d.shape[1]
        x = np.arange(len(names))
        for j in range(d.shape[1]):
            ax.bar(x + (j - (d.shape[1] - 1) / 2) * width, d[:, j], width,
                   label=f"mode {j + 1}" if q == "modes" else None)
        ax.set_xticks(x, names)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("parameter p")
        ax.grid(True, axis="y", alpha=0.3)
    ax.set_ylabel(SENS_LABELS[q])
    ax.set_title(f"Sensitivity of {TITLES[q]} to the parameters, V0 = {sens.spec.bias:g} V ({sens.method} method)")
    if q != "z_disc":
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    return fig


def fit_figure(res, ax=None):
    fig, ax = _axes(ax)
    f = res.measurement.frequency_hz
    measured = res.measurement.value if res.kind == "spl" else 20 * np.log10(res.measurement.value)
    ax.plot(f, measured, "o", ms=3, color="0.35", label="measurement")
    ax.plot(f, res.nominal_level_db, "--", color="C1", label="model, starting parameters")
    ax.plot(f, res.fitted_level_db, "-", color="C0", label="model, fitted parameters")
    _log_frequency(ax)
    ax.set_ylabel("SPL [dB re 20 µPa]" if res.kind == "spl" else "|Y| [dB re 1 S]")
    fitted = ", ".join(f"{k} = {getattr(res.fitted, k):.4g} ± {res.standard_errors[k]:.2g}" for k in res.names)
    ax.set_title(f"Fit to {res.measurement.source.split('/')[-1]}: {fitted}\nrms residual {res.rms_residual_db:.2f} dB",
                 fontsize="medium")
    ax.legend(loc="best", fontsize="small")
    return fig


def design_figure(res, ax=None):
    fig, ax = _axes(ax)
    q = res.spec.name
    f = np.asarray(res.spec.frequencies)
    s = SCALE[q]
    ax.plot(f, s * res.curve_before, "--", color="C1", label="before")
    ax.plot(f, s * res.curve_after, "-", color="C0", label="after")
    _log_frequency(ax)
    ax.set_ylabel(LABELS[q])
    changed = ", ".join(f"{k}: {getattr(res.before, k):.4g} → {getattr(res.after, k):.4g}" for k in res.names)
    ax.set_title(f"Design for {res.objective}: {changed}", fontsize="medium")
    ax.legend(loc="best", fontsize="small")
    return fig


def study_figure(res, ax=None):
    fig, ax = _axes(ax)
    q = res.spec.name
    s = SCALE[q]
    if res.values.shape[0] == 0:
        ax.text(0.5, 0.5, "every sample failed", ha="center", transform=ax.transAxes)
        return fig
    if q in ("spl", "thd"):
        f = np.asarray(res.spec.frequencies)
        p5, p50, p95 = np.percentile(res.values, [5, 50, 95], axis=0) * s
        ax.fill_between(f, p5, p95, color="C0", alpha=0.25, label="5-95 % of the samples")
        ax.plot(f, p50, color="C0", lw=1, label="median")
        ax.plot(f, s * res.nominal, "k--", lw=1, label="nominal")
        _log_frequency(ax)
        ax.set_ylabel(LABELS[q])
    else:
        col = res.values[:, 0] * s
        ax.hist(col, bins=max(10, min(50, col.size // 10)), color="C0", alpha=0.7)
        ax.axvline(s * res.nominal[0], color="k", ls="--", label="nominal")
        ax.set_xlabel(LABELS[q] + (" (mode 1)" if q == "modes" else ""))
        ax.set_ylabel("samples")
    ax.set_title(f"{res.values.shape[0]} samples ({res.failed} failed), seed {res.seed}: "
                 + "; ".join(t.describe() for t in res.tolerances), fontsize="small")
    ax.legend(loc="best", fontsize="small")
    return fig
