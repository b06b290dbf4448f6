r"""Model-based pre-distortion of the drive voltage, beyond the square root of Eq. 22.

The square-rooted drive makes ``V^2`` (hence the electrostatic load of Eq. 10) a pure tone, but the
membrane turns a pure-tone load into a distorted motion: its static response to ``V^2`` is curved
(Yeoh stiffening, the changing geometry of the cone). Far from the membrane modes the on-axis
pressure follows the acceleration of the volume swept by membrane and disc (the baffled source,
``p ~ rho0 Vol'' / (2 pi h_r)``), so a pressure tone asks for a tone in the swept volume.

Quasi-static inversion: along the static equilibria ``q_eq(V^2)`` the swept volume in front of the
rest plane,

    Vol(q) = sum_k  2 pi int_{r_k}^{r_{k-1}} z(r) r dr + pi r_i^2 z_n      (z linear on each element:
           = sum_k  pi/3 (r_{k-1} - r_k) [z_{k-1} (2 r_{k-1} + r_k) + z_k (r_{k-1} + 2 r_k)] + pi r_i^2 z_n),

grows monotonically with ``V^2``. The pre-distorted drive keeps the sine and square-rooted drives'
range of ``V^2``, ``[(V0 - Va)^2, (V0 + Va)^2]`` (the same peak voltage), and shapes ``V^2(t)`` so that
``Vol(q_eq(V^2(t)))`` is the pure tone between ``Vol_min`` and ``Vol_max``:

    V^2(t) = Vol^-1( (Vol_max + Vol_min)/2 + (Vol_max - Vol_min)/2 sin(2 pi f t) ),

with ``Vol^-1`` from a monotone cubic (PCHIP) interpolation of a table of static equilibria. It
compensates the quadratic voltage term and the static nonlinearity of the membrane; the dynamic
part (modes, viscosity) remains, so it helps most below the first membrane mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from .drives import DriveError
from .model import ConeDEA
from .statics import equilibrium



def swept_volume(model: ConeDEA, q: np.ndarray) -> float:
    """Volume [m^3] between the baffle plane and the membrane with the disc (z > 0 away from the listener)."""
    r, z = model.nodes(q)
    ra, rb, za, zb = r[:-1], r[1:], z[:-1], z[1:]
    membrane = np.pi / 3 * (ra - rb) * (za * (2 * ra + rb) + zb * (ra + 2 * rb))
    return float(np.sum(membrane) + np.pi * model.params.r_i**2 * z[-1])


@dataclass(frozen=True)
class PredistortedDrive:
    """``V(t)`` [V] of the quasi-static inverse drive; a callable like the other drives."""

    bias: float  # V0 [V]
    amplitude: float  # Va [V]
    frequency: float  # [Hz]
    inverse: PchipInterpolator  # swept volume [m^3] -> V^2 [V^2]
    volume_range: tuple[float, float]

    def __call__(self, t: np.ndarray) -> np.ndarray:
        lo, hi = self.volume_range
        target = 0.5 * (hi + lo) + 0.5 * (hi - lo) * np.sin(2 * np.pi * self.frequency * np.asarray(t, dtype=float))
        return np.sqrt(np.maximum(self.inverse(target), 0.0))


def predistorted_drive(model: ConeDEA, bias: float, amplitude: float, frequency: float,
                       table_points: int = 33) -> PredistortedDrive:
    """Build the pre-distorted drive for bias ``V0``, amplitude ``Va`` [V] and ``frequency`` [Hz]."""
    if not (np.isfinite(bias) and np.isfinite(amplitude) and bias > 0 and 0 <= amplitude <= bias):
        raise DriveError(f"the pre-distorted drive needs 0 <= Va <= V0 with V0 > 0 (got V0 = {bias} V, Va = {amplitude} V)")
    if not (np.isfinite(frequency) and frequency > 0):
        raise DriveError(f"frequency = {frequency} Hz must be positive")
    v2 = np.linspace((bias - amplitude) ** 2, (bias + amplitude) ** 2, table_points)
    volumes = np.empty_like(v2)
    eq = None
    for i, x in enumerate(v2):
        eq = equilibrium(model, np.sqrt(x), start=eq)
        volumes[i] = swept_volume(model, eq.q)
    if amplitude == 0 or not np.all(np.diff(volumes) > 0):
        if amplitude > 0:
            raise DriveError("the swept volume does not grow monotonically with V^2 over the drive range")
        return PredistortedDrive(bias, amplitude, frequency, PchipInterpolator([volumes[0] - 1, volumes[0] + 1], [bias**2, bias**2]),
                                 (volumes[0], volumes[0]))
    return PredistortedDrive(bias, amplitude, frequency, PchipInterpolator(volumes, v2),
                             (float(volumes[0]), float(volumes[-1])))
