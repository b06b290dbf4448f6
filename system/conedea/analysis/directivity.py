r"""Directivity of the linearised speaker at a bias: SPL against angle and frequency, and the
directivity index (issue 15, item 3).

With the coordinate response ``dq_hat(w)`` of the linear analysis (:class:`LinearPlant`, in vacuo or
with the air load) and the off-axis kernel ``P(w, theta)`` of :mod:`conedea_plant.directivity`,

    p_hat(w, theta) = P(w, theta) dq_hat(w) Va,   SPL = 20 log10(|p_hat| / sqrt 2 / 20 uPa)   (Eq. 15)

at the distance ``h_r`` from the centre of the baffle; ``theta = 0`` is the radiator's on-axis
receptor (equal to ``spl`` to round-off). The directivity index ``DI(w)`` integrates ``|p|^2`` over
the front half space by Gauss-Legendre in ``theta`` (48 angles, independent of the angles asked for).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conedea_plant.drives.base import AMPLITUDE
from conedea_plant.directivity import DirectivityError, check_angles, directivity_index, pressure_kernel_at
from conedea_plant.radiator import spl

from conedea.analysis.linear import AnalysisInputError, LinearPlant, _omega


@dataclass(frozen=True)
class Directivity:
    """SPL [dB] (one row per frequency, one column per angle) and the directivity index [dB]."""

    frequencies_hz: np.ndarray
    angles_deg: np.ndarray
    spl_db: np.ndarray  # (F, A)
    directivity_index_db: np.ndarray  # (F,)
    index_frequency_hz: np.ndarray  # a log grid for the DI curve
    index_curve_db: np.ndarray
    bias_voltage: float
    amplitude: float
    distance_m: float
    disc_radiation: bool
    air_loading: bool

    def to_dict(self) -> dict:
        return {"frequencies_hz": self.frequencies_hz, "angles_deg": self.angles_deg, "spl_db": self.spl_db,
                "directivity_index_db": self.directivity_index_db,
                "directivity_index_curve": {"frequency_hz": self.index_frequency_hz, "di_db": self.index_curve_db},
                "bias_V": self.bias_voltage,
                "amplitude_V": self.amplitude, "distance_m": self.distance_m,
                "disc_radiation": self.disc_radiation, "air_loading": self.air_loading}


def parse_angles(text: str) -> np.ndarray:
    """Angles [deg] from ``"0,15,...,90"`` (each 0..90)."""
    try:
        values = np.array([float(s) for s in text.split(",")])
    except ValueError:
        raise AnalysisInputError(f"the angle list '{text}' must be comma-separated numbers in degrees, e.g. 0,30,60,90") from None
    if values.size == 0 or not np.all(np.isfinite(values)) or np.any(values < 0) or np.any(values > 90):
        raise AnalysisInputError(f"the angles '{text}' must lie within 0 <= theta <= 90 deg (in front of the baffle)")
    return values


def directivity(plant: LinearPlant, frequency_hz, angles_deg, amplitude: float, disc: bool = False,
                index_points: int = 121) -> Directivity:
    """SPL at ``angles_deg`` for every frequency, the directivity index there and on ``index_points``
    log-spaced frequencies from 20 Hz (or lower) to the highest frequency asked for."""
    if not (np.isfinite(amplitude) and amplitude > 0.0):
        raise AnalysisInputError(f"the voltage amplitude Va = {amplitude} V must be finite and > 0")
    if AMPLITUDE.problem(amplitude):  # the drives' bound on a voltage
        raise AnalysisInputError(AMPLITUDE.problem(amplitude))
    f = np.atleast_1d(np.asarray(frequency_hz, dtype=float))
    omega = _omega(f)
    angles = np.atleast_1d(np.asarray(angles_deg, dtype=float))
    try:
        check_angles(np.radians(angles))
    except DirectivityError as exc:
        raise AnalysisInputError(str(exc)) from None
    plant.warn_if_unresolved(f)
    grid = np.geomspace(min(20.0, f.min()), f.max(), index_points) if index_points > 1 else f[:0]
    both = np.concatenate([omega, 2 * np.pi * grid])
    dq = plant.node_response(both)[:, :, 0]

    def pressure(theta):
        P = pressure_kernel_at(plant.model, plant.q0, both, float(theta), disc=disc)
        return np.einsum("fi,fi->f", P, dq) * amplitude

    table = np.column_stack([spl(np.abs(pressure(np.radians(a))[: f.size])) for a in angles])
    di = directivity_index(pressure)
    return Directivity(f, angles, table, di[: f.size], grid, di[f.size:], plant.bias_voltage, float(amplitude),
                       float(plant.model.params.h_r), bool(disc), plant.air is not None)
