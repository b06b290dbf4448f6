r"""What every drive shares: its settings with their bounds (one check, one message format), the two
signal-to-voltage mappings of Sect. 4.2, and the interface a drive class fills in.

A drive is one class (one module of this package) that carries

- ``settings``: :class:`Setting` rows (name in scenes and on the command line, FMU variable, unit,
  default, bound); every check of a drive's values, wherever they come from (a scene, the command
  line, a driver FMU, an analysis), is :meth:`Drive.problems` with messages of one format::

      <name> = <value> <unit> violates <name> <bound>        e.g.  "frequency = 0.0 Hz violates frequency > 0"

  where ``<name>`` is the name the values were given under (scene keys like ``bias`` or FMU
  variables like ``V0``); relations between settings (``Va <= V0`` of Eq. 22) add their own line;
- ``voltage(t)`` (scalar, pure ``math``: a driver FMU computes one value per communication step) and
  ``voltages(t)`` (vectorised NumPy; also ``drive(t)``);
- ``periodic_form()``: the common period and the waveform the harmonic-balance solver needs
  (:class:`PeriodicForm`), or a :class:`DriveError` for drives without a periodic steady state;
- ``fmu_model``: the model name of its driver FMU (the generic slave ``conedea_driver_fmu`` declares
  the settings as its parameters), or ``None`` for drives that need the plant model to exist.

Signal to voltage, for a normalised signal ``s(t)`` in [-1, 1], bias ``V0`` and amplitude ``Va`` [V]:

    SINE (Eq. 21):          V = V0 + Va s
    SQUARE_ROOTED (Eq. 22): V = sqrt(V0^2 + Va^2 + 2 V0 Va s)      (V^2 is then affine in s)

Before ``t_start`` (and after the end of a sweep or of an audio file) a drive holds the bias ``V0``
alone, so that a speaker started at its bias equilibrium is at rest until the drive starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

import numpy as np

from ..errors import ConedeaError

SINE, SQUARE_ROOTED = 1, 2
MAPPINGS = {SINE: "sine (Eq. 21)", SQUARE_ROOTED: "square-rooted sine (Eq. 22)"}
#: the mapping's name in scenes and on the command line -> the FMU's Integer parameter
MAPPING_NAMES = {"sine": SINE, "sqrt": SQUARE_ROOTED}

#: the square-rooted drive stands in for the sine drive of the same V0 and Va: it keeps its range
#: of V^2, [(V0 - Va)^2, (V0 + Va)^2], only for Va <= V0 (beyond, V no longer reaches V0 - Va < 0)
SQUARE_ROOT_RANGE = ("Va = {Va:g} V exceeds V0 = {V0:g} V: the square-rooted drive (Eq. 22) needs Va <= V0 "
                     "(only then does it span the sine drive's range of V^2, from (V0 - Va)^2 to (V0 + Va)^2)")

VoltageFunction = Callable[[np.ndarray], np.ndarray]


class DriveError(ConedeaError, ValueError):
    """A drive that cannot produce a voltage: bad setting, missing or unreadable audio file."""


def is_number(x: Any) -> bool:
    """A finite real number (a boolean is not one)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_)) \
        and math.isfinite(x)


@dataclass(frozen=True)
class Setting:
    """One setting of a drive: ``key`` in scenes and on the command line, ``symbol`` as FMU variable."""

    key: str
    symbol: str
    unit: str
    default: Any  # the driver FMU's start value; a scene must give the setting if ``required``
    description: str
    bound: str = "> 0"  # "> 0", ">= 0", "finite", "mapping" or "file"
    required: bool = False
    limit: float | None = None  # the largest magnitude of a number (None: any finite one)
    limit_reason: str = ""

    def bound_text(self, name: str, by: str = "symbol") -> str:
        if self.bound == "mapping":
            return f"{name} in ({', '.join(MAPPING_NAMES)})" if by == "key" else \
                f"{name} in ({', '.join(f'{k} = {v}' for k, v in MAPPINGS.items())})"
        if self.bound == "file":
            return f"{name}: the path of a WAV file"
        return f"{name} {self.bound}"

    def problem(self, value: Any, by: str = "symbol") -> str | None:
        """The message for a bad ``value`` given by ``by`` ("symbol" or "key"), or None."""
        name = getattr(self, by)
        if self.bound == "mapping":
            choices = MAPPING_NAMES if by == "key" else MAPPINGS
            if isinstance(value, (int, str)) and not isinstance(value, bool) and value in choices:
                return None
        elif self.bound == "file":
            if isinstance(value, str) and value.strip():
                return None
        elif is_number(value):
            x = float(value)
            if self.bound == "finite" or (x > 0 if self.bound == "> 0" else x >= 0):
                if self.limit is None or abs(x) <= self.limit:
                    return None
                unit = f" {self.unit}" if self.unit not in ("", "1") else ""
                return f"{name} = {x!r}{unit} violates {self.limit_text(name)}"
            value = x
        shown = f"{value!r} {self.unit}" if isinstance(value, float) and self.unit not in ("", "1") else repr(value)
        return f"{name} = {shown} violates {self.bound_text(name, by)}"

    def limit_text(self, name: str) -> str:
        unit = f" {self.unit}" if self.unit not in ("", "1") else ""
        return (f"|{name}| <= {self.limit:g}{unit}" if self.bound == "finite" else f"{name} <= {self.limit:g}{unit}") \
            + (f" ({self.limit_reason})" if self.limit_reason else "")

    def missing(self, by: str = "key") -> str:
        name = getattr(self, by)
        return f"{name} is missing ({self.bound_text(name, by)}" + (f", in {self.unit})" if self.unit else ")")

    def default_for(self, by: str = "symbol") -> Any:
        """The default as given by ``by`` (a mapping's name in scenes, its FMU integer otherwise)."""
        if self.bound == "mapping" and by == "key":
            return next(k for k, v in MAPPING_NAMES.items() if v == self.default)
        return self.default

    def fmu_description(self) -> str:
        bound = {"> 0": " (> 0)", ">= 0": " (>= 0)"}.get(self.bound, "")
        if self.bound == "mapping":
            return "signal to voltage: 1 = V0 + Va s (Eq. 21), 2 = sqrt(V0^2 + Va^2 + 2 V0 Va s) (Eq. 22)"
        return self.description + bound


#: the largest bias or amplitude [V]: far beyond any membrane's breakdown and its static limit (a few
#: kV), and small enough that V^2 and the sums of the drives stay finite (1e308 V made them inf)
MAX_VOLTAGE = 1e6
#: the largest |t_start| [s] (about 32 years): beyond, the drive's phase 2 pi f (t - t_start) overflows
MAX_START_TIME = 1e9
_VOLTAGE_REASON = "beyond any membrane's breakdown"
BIAS = Setting("bias", "V0", "V", 1500.0, "bias voltage", ">= 0", required=True, limit=MAX_VOLTAGE,
               limit_reason=_VOLTAGE_REASON)
AMPLITUDE = Setting("amplitude", "Va", "V", 600.0, "amplitude", ">= 0", required=True, limit=MAX_VOLTAGE,
                    limit_reason=_VOLTAGE_REASON)
T_START = Setting("t_start", "t_start", "s", 0.0, "start time of the waveform; the bias V0 alone before it", "finite",
                  limit=MAX_START_TIME)
MAPPING = Setting("mapping", "mapping", "", SINE, "signal to voltage", "mapping")
FREQUENCY = Setting("frequency", "f", "Hz", 400.0, "frequency", "> 0", required=True)


def map_signal(s: float, V0: float, Va: float, mapping: int) -> float:
    """The voltage [V] of the normalised signal ``s`` (Eq. 21 or Eq. 22)."""
    if mapping == SINE:
        return V0 + Va * s
    return math.sqrt(max(V0 * V0 + Va * Va + 2.0 * V0 * Va * s, 0.0))


def map_signals(s: np.ndarray, V0: float, Va: float, mapping: int) -> np.ndarray:
    """:func:`map_signal` of an array of signal values."""
    if mapping == SINE:
        return V0 + Va * s
    return np.sqrt(np.maximum(V0 * V0 + Va * Va + 2.0 * V0 * Va * s, 0.0))


def square_root_problem(V0: Any, Va: Any) -> str | None:
    """Eq. 22's range condition ``Va <= V0`` (checked once both are valid numbers)."""
    if is_number(V0) and is_number(Va) and Va > V0:
        return SQUARE_ROOT_RANGE.format(Va=Va, V0=V0)
    return None


@dataclass(frozen=True)
class PeriodicForm:
    """What the periodic (harmonic-balance) solver needs of a drive: the fundamental ``frequency``
    [Hz] of the common period ``T = 1/frequency``, the T-periodic ``voltage(t)`` [V] (vectorised,
    ``t = 0`` at the start of the waveform) and the ``tones`` [Hz] it is made of (multiples of
    ``frequency``), from which an analysis sizes the Fourier series."""

    frequency: float
    voltage: VoltageFunction
    tones: tuple[float, ...]


class Drive:
    """A drive with checked settings; subclasses fill in the class attributes and the waveform.

    Construct with the settings by FMU symbol (``Sine(V0=1500, Va=600, f=400)``) or from a scene's
    keys (:meth:`from_keys`); both check every setting and raise one :class:`DriveError` listing
    every problem. Each setting is then an attribute named by its symbol.
    """

    name: ClassVar[str]  # the registry key (scenes' kind, the command line's --drive)
    title: ClassVar[str]  # one line, with the paper's equation
    settings: ClassVar[tuple[Setting, ...]] = ()  # the drive's own, after BIAS, AMPLITUDE, T_START
    fmu_model: ClassVar[str | None] = None
    tone: ClassVar[bool] = False  # a single periodic tone (its THD is defined, Eq. 20)
    needs_model: ClassVar[bool] = False  # built from the plant model (no driver FMU)

    V0: float
    Va: float
    t_start: float

    @classmethod
    def all_settings(cls) -> tuple[Setting, ...]:
        return (BIAS, AMPLITUDE, T_START, *cls.settings)

    @classmethod
    def keys(cls) -> set[str]:
        """The keys of a scene's [driver] table for this drive (besides ``kind``)."""
        return {s.key for s in cls.all_settings()}

    @classmethod
    def problems(cls, values: Mapping[str, Any], by: str = "symbol") -> list[str]:
        """Every problem of ``values`` (keyed by ``by`` = "symbol" or "key"; a setting left out takes
        its default unless ``required``); each message names the setting as it was given."""
        found = []
        for s in cls.all_settings():
            name = getattr(s, by)
            if name not in values:
                if s.required and by == "key":
                    found.append(s.missing(by))
                continue
            problem = s.problem(values[name], by)
            if problem:
                found.append(problem)
        if not found:
            found += cls.relation_problems(cls._symbols(values, by))
        return found

    @classmethod
    def relation_problems(cls, values: dict[str, Any]) -> list[str]:
        """Problems between settings (all valid on their own), keyed by symbol."""
        return []

    @classmethod
    def _symbols(cls, values: Mapping[str, Any], by: str) -> dict[str, Any]:
        out = {}
        for s in cls.all_settings():
            name = getattr(s, by)
            value = values.get(name, s.default)
            if s.bound == "mapping" and by == "key" and isinstance(value, str):
                value = MAPPING_NAMES[value]
            out[s.symbol] = value
        return out

    @classmethod
    def values_from_keys(cls, values: Mapping[str, Any]) -> dict[str, Any]:
        """Checked settings by key -> every setting by FMU symbol (defaults filled in), without
        building the drive (no file read, no table): a driver FMU's start values."""
        out = cls._symbols(values, "key")
        return {s.symbol: out[s.symbol] if s.bound in ("mapping", "file") else float(out[s.symbol])
                for s in cls.all_settings()}

    @classmethod
    def from_keys(cls, values: Mapping[str, Any], model=None) -> "Drive":
        """The drive of a scene's [driver] table (or the command line's named values)."""
        unknown = set(values) - cls.keys()
        if unknown:
            raise DriveError(f"unknown setting(s) {', '.join(sorted(unknown))} of the {cls.name} drive "
                             f"(valid: {', '.join(sorted(cls.keys()))})")
        problems = cls.problems(values, "key")
        if problems:
            raise DriveError("; ".join(problems))
        return cls(model=model, **cls._symbols(values, "key"))

    def __init__(self, model=None, **values: Any):
        unknown = set(values) - {s.symbol for s in self.all_settings()}
        if unknown:
            raise DriveError(f"unknown setting(s) {', '.join(sorted(unknown))} of the {self.name} drive")
        problems = self.problems(values, "symbol")
        if problems:
            raise DriveError("; ".join(problems))
        for s in self.all_settings():
            value = values.get(s.symbol, s.default)
            setattr(self, s.symbol, float(value) if s.bound not in ("mapping", "file") else value)
        if self.needs_model and model is None:
            raise DriveError(f"the {self.name} drive is built from the plant model; none was given")
        self.prepare(model)

    def prepare(self, model) -> None:
        """Anything to do once the settings are checked (read a file, build a table)."""

    def values(self) -> dict[str, Any]:
        """The settings by FMU symbol (the driver FMU's start values)."""
        return {s.symbol: getattr(self, s.symbol) for s in self.all_settings()}

    def voltage(self, t: float) -> float:
        """``V(t)`` [V] at one time (pure ``math``)."""
        raise NotImplementedError

    def voltages(self, t: np.ndarray) -> np.ndarray:
        """``V(t)`` [V] at an array of times."""
        return np.vectorize(self.voltage, otypes=[float])(np.asarray(t, dtype=float))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return self.voltages(t)

    def periodic_form(self) -> PeriodicForm:
        raise DriveError(f"the {self.name} drive is not periodic: it has no periodic steady state")

    def __repr__(self) -> str:
        inside = ", ".join(f"{k}={v!r}" for k, v in self.values().items())
        return f"{type(self).__name__}({inside})"
