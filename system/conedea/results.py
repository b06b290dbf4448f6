"""Results of the commands as objects, after python-control's response/plot pairs: each is a
dataclass whose :meth:`Result.to_dict` is the ``--json`` record (strict JSON through
:func:`conedea.io.dumps`: NaN and +-inf become ``null``) and whose :meth:`Result.plot` draws it and
returns the matplotlib figure (``plot(ax=None)``: onto given axes where the figure has one).
Writing a figure happens in one place, :func:`conedea.report.plots.save` (atomic: a temporary file
and a rename), called by :meth:`Result.save_plot`.

Fields marked :func:`figure_only` serve the figure and stay out of the record. A result with nothing
to draw raises :class:`NothingToDraw`; a command whose result cannot draw does not offer ``--plot``.
matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

from conedea_plant.errors import ConedeaError

if TYPE_CHECKING:  # annotations only: the command line imports this module before NumPy
    import numpy as np


class NothingToDraw(ConedeaError, ValueError):
    """A result without a figure was asked for one."""


def figure_only(default: Any = None):
    """A field the figure needs that is not part of the JSON record."""
    return field(default=default, repr=False, compare=False, metadata={"figure": True})


@dataclass
class Result:
    """Base of the command results: a record (:meth:`to_dict`) and a figure (:meth:`plot`)."""

    #: entries a caller adds to the record (e.g. the accuracy estimate of ``--accuracy``)
    extra: dict[str, Any] = field(default_factory=dict, kw_only=True, repr=False)

    def to_dict(self) -> dict[str, Any]:
        record = {f.name: getattr(self, f.name) for f in fields(self)
                  if f.name != "extra" and not f.metadata.get("figure")}
        return {**record, **self.extra}

    def __getitem__(self, key: str) -> Any:  # a result reads like its record
        return self.to_dict()[key]

    def __setitem__(self, key: str, value: Any) -> None:
        self.extra[key] = value

    def plot(self, ax=None):
        raise NothingToDraw(f"{type(self).__name__} has nothing to draw")

    def save_plot(self, path):
        """Draw and write the figure (PNG, atomically); returns the path."""
        from conedea.report.plots import save

        return save(self.plot(), path)


# ------------------------------------------------------------------------------------- plant
@dataclass
class StaticResult(Result):
    """The static equilibrium at a voltage and disc force (Fig. 2a)."""

    z_disc_m: float
    r_m: np.ndarray
    z_m: np.ndarray
    lambda1: np.ndarray
    lambda2: np.ndarray
    capacitance_F: float
    profiles: dict = figure_only()  # label -> (r, z) [m] of the profiles drawn
    radii: tuple = figure_only()  # (r_i, r_o) [m]
    title: str = figure_only("")

    def plot(self, ax=None):
        from conedea.report import plots

        return plots.profiles(self.profiles, *self.radii, title=self.title, ax=ax)


@dataclass
class ForceDisplacementResult(Result):
    """Force on the disc against its position at fixed voltages (Fig. 2b)."""

    curves: list[dict[str, Any]]  # voltage_V, z_disc_m, force_N, z_equilibrium_m

    def to_dict(self) -> dict[str, Any]:
        if len(self.curves) == 1:
            c = self.curves[0]
            return {"z_disc_m": c["z_disc_m"], "force_N": c["force_N"], "voltage_V": c["voltage_V"], **self.extra}
        return {"curves": self.curves, **self.extra}

    def plot(self, ax=None):
        from conedea.report import plots

        return plots.force_displacement({f"{c['voltage_V']:g} V": (c["z_disc_m"], c["force_N"]) for c in self.curves},
                                        ax=ax)


@dataclass
class ModesResult(Result):
    """Eigenfrequencies and mass-normalised mode shapes at a bias (Eq. 19, Fig. 3)."""

    frequencies_hz: np.ndarray
    kinds: list[str]
    shapes: np.ndarray  # one row per mode
    coordinates: list[str]
    air_loading: bool = False
    nodes: tuple = figure_only()  # (r0, z0) of the equilibrium [m]
    edge_shapes: list = figure_only()  # (dr, dz) per mode [m]
    disc_radius: float = figure_only(0.0)
    title: str = figure_only("")

    def plot(self, ax=None):
        from conedea.report import plots

        return plots.mode_shapes(*self.nodes, self.edge_shapes, self.frequencies_hz, list(self.kinds),
                                 self.disc_radius, title=self.title)


@dataclass
class LimitsResult(Result):
    """The end of the stable branch of static equilibria in the voltage, and why (Sect. 4.1)."""

    limit_voltage_V: float
    tolerance_V: float
    reason: str
    z_disc_m: float
    max_field_V_per_m: float
    force_N: float
    breakdown_field_V_per_m: float | None  # E_b, None when breakdown is not modelled
    breakdown_voltage_V: float | None  # the lowest voltage whose largest field reaches E_b, if below the limit
    first: str  # "limit" or "breakdown": what ends the usable range first
    branch_voltage_V: np.ndarray | None = figure_only()  # the branch from 0 V up to the limit
    branch_z_disc_m: np.ndarray | None = figure_only()
    title: str = figure_only("")

    def plot(self, ax=None):
        from conedea.report import plots

        if self.branch_voltage_V is None:
            raise NothingToDraw("the branch of equilibria was not computed (run with --plot)")
        return plots.limit_branch(self.branch_voltage_V, self.branch_z_disc_m, self.limit_voltage_V, self.reason,
                                  self.title, ax=ax, breakdown_voltage=self.breakdown_voltage_V)


# ------------------------------------------------------------------------------------ linear
@dataclass
class SplResult(Result):
    """SPL curves of the linear analysis (Fig. 4a for one, Fig. 4b for several)."""

    frequency_hz: np.ndarray
    curves: list[dict[str, Any]]  # bias_V, amplitude_V, spl_db, spl_pumping_db, pumping_mode_hz
    meta: dict[str, Any]  # disc_radiation, air_loading, receptor_distance_m, elements, radiator
    modes: tuple = figure_only(((), ()))  # (frequencies [Hz], kinds) marked on a single curve
    title: str = figure_only("")

    def to_dict(self) -> dict[str, Any]:
        if len(self.curves) == 1:
            return {"frequency_hz": self.frequency_hz, **self.curves[0], **self.meta, **self.extra}
        return {"frequency_hz": self.frequency_hz, "curves": self.curves, **self.meta, **self.extra}

    def plot(self, ax=None):
        from conedea.report import plots_linear

        if len(self.curves) == 1:
            c = self.curves[0]
            return plots_linear.spl(self.frequency_hz, c["spl_db"], c["spl_pumping_db"], self.title, *self.modes, ax=ax)
        return plots_linear.spl_family(self.frequency_hz, {f"V0 = {c['bias_V']:g} V, Va = {c['amplitude_V']:g} V":
                                                           c["spl_db"] for c in self.curves}, self.title, ax=ax)


@dataclass
class BodeResult(Result):
    """A frequency response from dV: magnitude and phase (Sect. 4.2)."""

    output: str
    signal: str
    unit: str
    bias_V: float
    frequency_hz: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    phase_delay_removed_s: float
    disc_radiation: bool
    air_loading: bool
    elements: int
    modes: tuple = figure_only(((), ()))
    title: str = figure_only("")

    def plot(self, ax=None):
        from conedea.report import plots_linear

        return plots_linear.bode(self.frequency_hz, self.magnitude, self.phase_deg, self.signal, self.unit,
                                 self.title, *self.modes, ax=ax)


# --------------------------------------------------------------------------------- distortion
@dataclass
class ThdResult(Result):
    """One THD point (Eq. 20), optionally split by cause."""

    point: dict[str, Any]  # ThdPoint.as_dict() without the waveform
    causes: dict[str, float] | None = None
    waveform: dict[str, list[float]] | None = figure_only()
    title: str = figure_only("")

    def to_dict(self) -> dict[str, Any]:
        causes = {"causes": self.causes} if self.causes is not None else {}
        return {**self.point, **causes, **self.extra}

    def plot(self, ax=None):
        from conedea.report import plots_thd

        return plots_thd.thd_point([{**self.point, "waveform": self.waveform}], self.title)


@dataclass
class ThdSweepResult(Result):
    """SPL and THD against frequency for several drives (Fig. 7)."""

    frequency_hz: np.ndarray
    curves: dict[str, dict[str, list[float]]]  # drive -> thd, spl_db
    bias_V: float
    amplitude_V: float
    elements: int
    out: str
    modes_hz: np.ndarray | None = figure_only()  # eigenfrequencies at the bias, for the notes on THD > 100 %
    title: str = figure_only("")

    def plot(self, ax=None):
        from conedea.report import plots_thd

        return plots_thd.spl_thd(self.frequency_hz, self.curves, "f [Hz]", self.title, modes_hz=self.modes_hz)


# ------------------------------------------------------------------------------------- system
@dataclass
class TimeSeriesResult(Result):
    """A command whose record is a summary and whose figure is the recorded time series
    (``simulate``, ``play``): panels with units, node positions without the fixed edge."""

    summary: dict[str, Any]
    series: dict[str, tuple[np.ndarray, np.ndarray]] | None = figure_only()  # name -> (t [s], SI values)
    title: str = figure_only("")

    def to_dict(self) -> dict[str, Any]:
        return {**self.summary, **self.extra}

    def plot(self, ax=None):
        from conedea.report import plots

        if not self.series:
            raise NothingToDraw("no time series was recorded (the scene names no time-domain result)")
        return plots.timeseries(self.series, self.title)
