"""Figures as PNG files (matplotlib, no screen needed).

Each function takes computed data and a path; nothing here computes physics.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from conedea.io import OutputError, atomic_path  # noqa: E402,F401  (OutputError: re-exported)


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


def profiles(path, profiles_by_label: dict[str, tuple[np.ndarray, np.ndarray]], r_i: float, r_o: float,
             title: str = "Equilibrium profiles (Fig. 2a)"):
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (label, (r, z)) in enumerate(profiles_by_label.items()):
        _draw_profile(ax, r, z, r_i, color=f"C{i}", label=label)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlim(0, r_o * 1e3 * 1.05)
    ax.invert_yaxis()
    ax.set_xlabel("r [mm]")
    ax.set_ylabel("z [mm] (listener above)")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, path)


def force_displacement(path, curves: dict[str, tuple[np.ndarray, np.ndarray]],
                       title: str = "Force-displacement of the disc (Fig. 2b)"):
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, (z, f) in curves.items():
        ax.plot(np.asarray(z) * 1e3, f, marker=".", label=label)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("disc position z_n [mm]")
    ax.set_ylabel("external force F [N]")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    return save(fig, path)


def mode_shapes(path, r0, z0, shapes_rz, frequencies_hz, kinds, r_i, title="Mode shapes (Fig. 3)", converged=None):
    """``shapes_rz``: list of (dr, dz) edge displacements [m] per mode, drawn over (r0, z0).
    ``converged``: per mode ``(r0, z0, dr, dz, f)`` of a finer model (its shape scaled like the mode's),
    drawn as a thin line."""
    count = len(frequencies_hz)
    cols = min(3, count)
    rows = int(np.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    span = np.ptp(np.asarray(r0)) + 1e-12
    for ax, (dr, dz), f, kind, i in zip(axes.flat, shapes_rz, frequencies_hz, kinds, range(count)):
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
    for ax in list(axes.flat)[count:]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def timeseries(path, curves: dict[str, tuple[np.ndarray, np.ndarray]], title: str, max_panels: int = 6):
    """One panel per recorded signal (at most ``max_panels``; node signals are summarised)."""
    names = list(curves)[:max_panels]
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.8 * len(names) + 0.6), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        t, y = curves[name]
        ax.plot(np.asarray(t) * 1e3, y, lw=0.8)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [ms]")
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)
