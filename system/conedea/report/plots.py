"""Figures (matplotlib, no screen needed), and the one place they are written: :func:`save`.

Each drawing function takes computed data and optionally the axes to draw on (``ax``), and returns
the figure; nothing here computes physics and nothing but :func:`save` writes a file. Conventions:
units on every axis, dB where expected, log frequency, legends outside the axes (never over a
curve).
"""

from __future__ import annotations

from pathlib import Path

from conedea.io import matplotlib_config_place

matplotlib_config_place()  # before matplotlib is imported: a HOME it cannot write is no warning
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from conedea.io import OutputError, atomic_path  # noqa: E402,F401  (OutputError: re-exported)


def check_format(path: str | Path) -> None:
    """Refuse, before any work, a figure path whose suffix no matplotlib writer knows (no suffix: PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    suffix = Path(path).suffix[1:].lower()
    known = FigureCanvasAgg.get_supported_filetypes()
    if suffix and suffix not in known:
        raise OutputError(f"cannot write the figure {path}: the format '{suffix}' is not one of {', '.join(sorted(known))}")


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` (atomically) and close it; a clear error if the path is not
    writable."""
    path = Path(path)
    try:
        with atomic_path(path, "the figure") as tmp:
            fig.savefig(tmp, dpi=130, bbox_inches="tight", format=path.suffix[1:] or "png")
    finally:
        plt.close(fig)
    return path


def _draw_profile(ax, r_m, z_m, r_i, style="-", color="C0", label=None):
    """One meridian of the membrane and the disc, in mm; z grows downwards (away from the listener)."""
    r, z = np.asarray(r_m) * 1e3, np.asarray(z_m) * 1e3
    ax.plot(r, z, style, color=color, marker="o", ms=3, label=label)
    ax.plot([0, r_i * 1e3], [z[-1], z[-1]], style, color=color, lw=3)


def axes(ax=None, figsize=(6, 4)):
    """``(figure, ax)``: the given axes and their figure, or a new figure with one axes."""
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
        return fig, ax
    return ax.figure, ax


def legend_outside(ax, **kwargs):
    """A legend right of the axes: it never covers a curve (``save`` keeps it in the picture)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **kwargs)


def profiles(profiles_by_label: dict[str, tuple[np.ndarray, np.ndarray]], r_i: float, r_o: float,
             title: str = "Equilibrium profiles (Fig. 2a)", ax=None):
    fig, ax = axes(ax)
    for i, (label, (r, z)) in enumerate(profiles_by_label.items()):
        _draw_profile(ax, r, z, r_i, color=f"C{i}", label=label)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlim(0, r_o * 1e3 * 1.05)
    ax.invert_yaxis()
    ax.set_xlabel("r [mm]")
    ax.set_ylabel("z [mm] (listener above)")
    ax.set_title(title)
    legend_outside(ax)
    ax.grid(alpha=0.3)
    return fig


def force_displacement(curves: dict[str, tuple[np.ndarray, np.ndarray]],
                       title: str = "Force-displacement of the disc (Fig. 2b)", ax=None):
    fig, ax = axes(ax)
    for label, (z, f) in curves.items():
        ax.plot(np.asarray(z) * 1e3, f, marker=".", label=label)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("disc position z_n [mm]")
    ax.set_ylabel("external force F [N]")
    ax.set_title(title)
    legend_outside(ax)
    ax.grid(alpha=0.3)
    return fig


def limit_branch(voltages, z_disc_m, limit_voltage, reason: str, title: str, ax=None, breakdown_voltage=None):
    """The disc position along the stable branch of static equilibria up to its end (Sect. 4.1),
    and the breakdown voltage if it comes first."""
    fig, ax = axes(ax, figsize=(7, 4))
    z = np.asarray(z_disc_m) * 1e3
    ax.plot(voltages, z, marker=".", label="stable equilibria")
    ax.axvline(limit_voltage, color="C3", ls="--", lw=1.0, label=f"limit {limit_voltage:.1f} V")
    if breakdown_voltage is not None:
        ax.axvline(breakdown_voltage, color="C1", ls=":", lw=1.2, label=f"breakdown {breakdown_voltage:.1f} V")
    ax.plot([voltages[-1]], [z[-1]], "o", color="C3")
    import textwrap

    ax.annotate("\n".join(textwrap.wrap(reason, 48)), (limit_voltage, z[-1]), textcoords="offset points",
                xytext=(-14, -10), ha="right", va="top", fontsize=7, color="C3")
    ax.set_xlabel("voltage V [V]")
    ax.set_ylabel("disc position z_n [mm]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    legend_outside(ax)
    return fig


def mode_shapes(r0, z0, shapes_rz, frequencies_hz, kinds, r_i, title="Mode shapes (Fig. 3)", converged=None):
    """``shapes_rz``: list of (dr, dz) edge displacements [m] per mode, drawn over (r0, z0).
    ``converged``: per mode ``(r0, z0, dr, dz, f)`` of a finer model (its shape scaled like the mode's),
    drawn as a thin line."""
    count = len(frequencies_hz)
    cols = max(1, min(3, count))
    rows = max(1, int(np.ceil(count / cols)))
    fig, grid = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    span = np.ptp(np.asarray(r0)) + 1e-12
    for ax, (dr, dz), f, kind, i in zip(grid.flat, shapes_rz, frequencies_hz, kinds, range(count)):
        amp = max(np.max(np.abs(dr)), np.max(np.abs(dz)), 1e-300)
        scale = 0.15 * span / amp
        _draw_profile(ax, r0, z0, r_i, style="-.", color="k")
        _draw_profile(ax, np.asarray(r0) + scale * dr, np.asarray(z0) + scale * dz, r_i, color="C3",
                      label=f"n = {len(r0) - 1}" if converged else None)
        heading = f"mode {i + 1}: {f:.0f} Hz ({kind})"
        if converged and i < len(converged):
            rc, zc, drc, dzc, fc = converged[i]
            ax.plot(1e3 * (np.asarray(rc) + scale * drc), 1e3 * (np.asarray(zc) + scale * dzc), color="C0", lw=1.0,
                    label=f"n = {len(rc) - 1}")
            heading = f"mode {i + 1}: {f:.0f} Hz, converged {fc:.0f} Hz ({kind})"
            if i == 0:
                ax.legend(fontsize=7)
        ax.invert_yaxis()
        ax.set_title(heading, fontsize=9)
        ax.set_xlabel("r [mm]")
        ax.set_ylabel("z [mm]")
        ax.grid(alpha=0.3)
    for ax in list(grid.flat)[count:]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


#: recorded signal -> (axis label, unit, factor from SI) of the time-series panels
SIGNALS = {
    "driver.V": ("V", "V", 1.0), "radiator.p": ("p", "Pa", 1.0), "speaker.p": ("p", "Pa", 1.0),
    "dea.z_disc": ("z_disc", "mm", 1e3), "dea.v_disc": ("v_disc", "m/s", 1.0), "dea.i": ("i", "mA", 1e3),
    "dea.C": ("C", "pF", 1e12), "dea.Q": ("Q", "µC", 1e6),
}
#: node signals drawn together, one panel each: prefix -> (label, unit, factor)
NODE_SIGNALS = {"dea.z[": ("z_j", "mm", 1e3), "dea.r[": ("r_j", "mm", 1e3)}


def _panels(curves: dict[str, tuple]):
    """``(label, unit, [(legend, t, values scaled)])`` per panel: one per signal, one per node
    quantity holding every moving node (j = 1..n; node 0 is the fixed frame edge and is left out).
    A curve is ``(t, y)`` or, for a long run, its min-max envelope ``(t, low, high)``
    (:mod:`conedea.report.envelope`); ``values`` is ``(y,)`` or ``(low, high)``."""
    def scaled(name: str, factor: float):
        t, *values = curves[name]
        return t, tuple(np.asarray(v) * factor for v in values)

    panels = [(label, unit, [(None, *scaled(name, factor))])
              for name, (label, unit, factor) in SIGNALS.items() if name in curves]
    for prefix, (label, unit, factor) in NODE_SIGNALS.items():
        nodes = sorted((int(n[len(prefix):-1]), n) for n in curves if n.startswith(prefix))
        lines = [(f"j = {j}", *scaled(n, factor)) for j, n in nodes if j > 0]
        if lines:
            panels.append((label, unit, lines))
    return panels


def timeseries(curves: dict[str, tuple], title: str):
    """One panel per recorded signal with its unit; node positions one panel per quantity, every
    moving node in it (the fixed edge j = 0 left out). A curve given as a min-max envelope
    ``(t, low, high)`` is drawn as the band between them (a long run: every excursion shown, in a
    figure whose size does not grow with the duration)."""
    panels = _panels(curves)
    if not panels:
        raise ValueError("no known signal to draw")
    fig, grid = plt.subplots(len(panels), 1, figsize=(8, 1.8 * len(panels) + 0.6), sharex=True, squeeze=False)
    enveloped = False
    for ax, (label, unit, lines) in zip(grid[:, 0], panels):
        for k, (legend, t, values) in enumerate(lines):
            if len(values) == 1:
                ax.plot(np.asarray(t) * 1e3, values[0], lw=0.8, label=legend)
            else:
                ax.fill_between(np.asarray(t) * 1e3, *values, color=f"C{k % 10}", lw=0.5, label=legend,
                                alpha=0.7 if len(lines) > 1 else 1.0)
                enveloped = True
        ax.set_ylabel(f"{label} [{unit}]", fontsize=8)
        ax.grid(alpha=0.3)
        if len(lines) > 1:
            legend_outside(ax, ncol=1 + len(lines) // 12)
    grid[-1, 0].set_xlabel("t [ms]" + ("  (bands: the smallest to the largest sample over each pixel's span)"
                                       if enveloped else ""))
    fig.suptitle(title)
    fig.tight_layout()
    return fig
