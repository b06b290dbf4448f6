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

A drive of the registry (``predistorted``) like the others, with the frequency ``f`` and the bias and
amplitude settings; it needs ``Va <= V0`` (the range of V^2 of Eq. 22) and the plant model (the table
of static equilibria), hence no driver FMU.
"""

from __future__ import annotations

import numpy as np

from .base import FREQUENCY, Drive, DriveError, PeriodicForm, square_root_problem


def swept_volume(model, q: np.ndarray) -> float:
    """Volume [m^3] between the baffle plane and the membrane with the disc (z > 0 away from the listener)."""
    r, z = model.nodes(q)
    ra, rb, za, zb = r[:-1], r[1:], z[:-1], z[1:]
    membrane = np.pi / 3 * (ra - rb) * (za * (2 * ra + rb) + zb * (ra + 2 * rb))
    return float(np.sum(membrane) + np.pi * model.params.r_i**2 * z[-1])


def inverse_table(model, bias: float, amplitude: float, table_points: int = 33):
    """The monotone interpolation swept volume [m^3] -> V^2 [V^2] over the drive's range of V^2,
    and that range of volumes."""
    from scipy.interpolate import PchipInterpolator

    from ..statics import equilibrium

    v2 = np.linspace((bias - amplitude) ** 2, (bias + amplitude) ** 2, table_points)
    volumes = np.empty_like(v2)
    eq = None
    for i, x in enumerate(v2):
        eq = equilibrium(model, np.sqrt(x), start=eq)
        volumes[i] = swept_volume(model, eq.q)
    if amplitude == 0 or not np.all(np.diff(volumes) > 0):
        if amplitude > 0:
            raise DriveError("the swept volume does not grow monotonically with V^2 over the drive range")
        return PchipInterpolator([volumes[0] - 1, volumes[0] + 1], [bias**2, bias**2]), (volumes[0], volumes[0])
    return PchipInterpolator(volumes, v2), (float(volumes[0]), float(volumes[-1]))


class PredistortedDrive(Drive):
    """``V(t)`` [V] of the quasi-static inverse drive (from ``t_start``; ``V0`` before)."""

    name = "predistorted"
    title = "pre-distorted sine: V^2 shaped so that the static swept volume is a pure tone"
    settings = (FREQUENCY,)
    tone = True
    needs_model = True
    table_points = 33

    f: float

    @classmethod
    def relation_problems(cls, values):
        problem = square_root_problem(values["V0"], values["Va"])
        return [problem] if problem else []

    def prepare(self, model) -> None:
        self.inverse, self.volume_range = inverse_table(model, self.V0, self.Va, self.table_points)

    @property
    def bias(self) -> float:
        return self.V0

    @property
    def amplitude(self) -> float:
        return self.Va

    @property
    def frequency(self) -> float:
        return self.f

    def _periodic(self, t: np.ndarray) -> np.ndarray:
        lo, hi = self.volume_range
        target = 0.5 * (hi + lo) + 0.5 * (hi - lo) * np.sin(2 * np.pi * self.f * np.asarray(t, dtype=float))
        return np.sqrt(np.maximum(self.inverse(target), 0.0))

    def voltages(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.where(t < self.t_start, self.V0, self._periodic(t - self.t_start))

    def voltage(self, t: float) -> float:
        return float(self.voltages(np.array([t]))[0])

    def periodic_form(self) -> PeriodicForm:
        return PeriodicForm(self.f, self._periodic, (self.f,))


def predistorted_drive(model, bias: float, amplitude: float, frequency: float,
                       table_points: int = 33) -> PredistortedDrive:
    """The pre-distorted drive for bias ``V0``, amplitude ``Va`` [V] and ``frequency`` [Hz]."""
    drive = PredistortedDrive.__new__(PredistortedDrive)
    drive.table_points = table_points
    drive.__init__(model=model, V0=bias, Va=amplitude, f=frequency)
    return drive
