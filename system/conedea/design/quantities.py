r"""The quantities a designer asks about, evaluated for one parameter set.

| quantity | value | unit |
|---|---|---|
| ``spl``    | the small-signal SPL at each frequency (Eqs. 15-18, the bias ``V0``, amplitude ``Va``) | dB re 20 uPa |
| ``thd``    | THD of the periodic steady state at each frequency (Eq. 20, sine drive Eq. 21) | ratio (0.05 = 5 %) |
| ``modes``  | the lowest ``count`` undamped eigenfrequencies at the bias (Eq. 19) | Hz |
| ``z_disc`` | the disc position of the static equilibrium at the bias (Eqs. 1-10) | m |

:class:`QuantitySpec` names one of them with its settings; :func:`evaluate` returns its values as
a 1-D array. A warm start (the nominal equilibrium) makes nearby evaluations, as in finite
differences, fits and studies, cheaper than a solve from the flat state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from conedea_plant import ConeDEA, ConedeaError, Parameters
from conedea_plant.drives.base import AMPLITUDE, BIAS
from conedea_plant.linear import linearize, modes
from conedea_plant.statics import Equilibrium, equilibrium

#: quantity -> (unit, what it is)
QUANTITIES = {"spl": ("dB", "SPL re 20 uPa at each frequency"),
              "thd": ("ratio", "THD (sine drive) at each frequency, as a ratio"),
              "modes": ("Hz", "the lowest undamped eigenfrequencies"),
              "z_disc": ("m", "disc position at the bias")}


class DesignError(ConedeaError, ValueError):
    """A bad request to a designer tool (names the quantity and its bound)."""


@dataclass(frozen=True)
class QuantitySpec:
    """One quantity and its settings: bias ``V0`` [V], amplitude ``Va`` [V], frequencies [Hz]
    (``spl``, ``thd``), the number of modes (``modes``), disc radiation, harmonics (``thd``)."""

    name: str
    bias: float = 1500.0
    amplitude: float = 200.0
    frequencies: tuple[float, ...] = field(default_factory=tuple)
    count: int = 9
    disc: bool = False
    harmonics: int = 16

    def __post_init__(self) -> None:
        if self.name not in QUANTITIES:
            raise DesignError(f"unknown quantity '{self.name}' (choose {', '.join(QUANTITIES)})")
        if not (np.isfinite(self.bias) and self.bias >= 0.0):
            raise DesignError(f"the bias V0 = {self.bias} V must be finite and >= 0")
        if not (np.isfinite(self.amplitude) and self.amplitude > 0.0):
            raise DesignError(f"the amplitude Va = {self.amplitude} V must be finite and > 0")
        for setting, value in ((BIAS, self.bias), (AMPLITUDE, self.amplitude)):  # the drives' bound on a voltage
            if setting.problem(value):
                raise DesignError(setting.problem(value))
        if self.name in ("spl", "thd"):
            if not self.frequencies:
                raise DesignError(f"the quantity '{self.name}' needs at least one frequency")
            f = np.asarray(self.frequencies, dtype=float)
            if not (np.all(np.isfinite(f)) and np.all(f > 0.0)):
                raise DesignError("every frequency must be finite and > 0 Hz")
        if self.count < 1:
            raise DesignError(f"the number of modes {self.count} must be >= 1")

    @property
    def unit(self) -> str:
        return QUANTITIES[self.name][0]

    def as_dict(self) -> dict:
        return {"quantity": self.name, "unit": self.unit, "bias_V": self.bias, "amplitude_V": self.amplitude,
                "frequencies_hz": list(self.frequencies), "modes": self.count, "disc_radiation": self.disc}


def bias_equilibrium(params: Parameters, bias: float, start: Equilibrium | None = None) -> Equilibrium:
    """The equilibrium at ``bias`` for ``params``, continued from ``start`` (of any set with the same n)."""
    model = ConeDEA(params)
    if start is not None and start.model.N == model.N and start.force == 0.0:
        return equilibrium(model, bias, 0.0, Equilibrium(model, start.q, start.voltage, 0.0, 0.0, 0))
    return equilibrium(model, bias)


def evaluate(params: Parameters, spec: QuantitySpec, start: Equilibrium | None = None, warn: bool = False) -> np.ndarray:
    """The values of ``spec`` for ``params`` (see the table in the module docstring); ``warn``: warn
    where an SPL frequency is beyond what the elements resolve."""
    if spec.name == "thd":
        from conedea.analysis.distortion import thd_periodic

        return np.array([thd_periodic(params, spec.bias, spec.amplitude, f, "sine", spec.harmonics, spec.disc).thd
                         for f in spec.frequencies])
    eq = bias_equilibrium(params, spec.bias, start)
    if spec.name == "z_disc":
        return np.array([eq.z_disc])
    lin = linearize(eq.model, spec.bias, 0.0, start=eq)
    if spec.name == "modes":
        md = modes(lin, count=min(spec.count, eq.model.N))
        return np.asarray(md.frequencies_hz[:spec.count], dtype=float)
    from conedea.analysis.linear import LinearPlant
    from conedea_plant.radiator import spl

    plant = LinearPlant(lin)
    f = np.asarray(spec.frequencies, dtype=float)
    if warn:
        plant.warn_if_unresolved(f)
    return spl(np.abs(plant.pressure_per_volt(2 * np.pi * f, spec.disc)) * spec.amplitude)
