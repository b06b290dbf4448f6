"""Fidelity options: the knobs that trade speed for accuracy, as one frozen object checked against one
table (after PyBaMM's ``BatteryModelOptions``).

Every option is one entry of :data:`OPTIONS` (name, default, allowed values or bounds, help). An
:class:`Options` object holds the values a user gave; any other option reads as its table default::

    >>> opts = Options(radiator="far-field", rtol=1e-6)
    >>> opts.radiator, opts.integrator, opts.given()
    ('far-field', 'esdirk3', {'radiator': 'far-field', 'rtol': 1e-06})

A misspelt name or value is refused with one line naming the option and its allowed values, with
the closest match (``difflib``)::

    >>> Options(radiator="retard")
    Traceback (most recent call last):
    ...
    conedea_plant.options.OptionError: radiator = 'retard' is not allowed (did you mean 'retarded'?); radiator is one of 'retarded', 'far-field', 'none'

Some defaults belong to the path that uses them (the co-simulated THD wants a tighter integrator
tolerance than a scene's time series): such a path fills in its own with :meth:`Options.with_defaults`,
which never overrides a value the user gave. A path that cannot honour a value says so with
:meth:`Options.require` (e.g. the radiator FMU has per-element retarded times only).

Adding an option is one :class:`Option` entry in :data:`OPTIONS`; the command line's fidelity flags,
the scenes' ``[options]`` table and the checks all come from it (``docs/architecture.md``).

Pure data: no numerics are imported here (the command line reads this table for ``--help``).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Iterator, Mapping

from .errors import ConedeaError


class OptionError(ConedeaError, ValueError):
    """An unknown option, a value it does not allow, or a value the chosen path cannot honour."""


def _close(word: str, candidates) -> str:
    near = difflib.get_close_matches(str(word), [str(c) for c in candidates], n=1, cutoff=0.5)
    return f" (did you mean {near[0]!r}?)" if near else ""


@dataclass(frozen=True)
class Option:
    """One fidelity option: a choice among ``values``, a flag (``kind`` bool) or a number in
    ``[low, high]`` (``kind`` int or float; ``default`` None means the path's own default)."""

    name: str
    default: Any
    help: str
    values: tuple[Any, ...] | None = None
    kind: type = str
    low: float | None = None
    high: float | None = None
    unit: str = ""

    def allowed(self, label: str | None = None) -> str:
        """The allowed values, as the end of an error line or a help text."""
        label = label or self.name
        if self.values is not None:
            return f"{label} is one of " + ", ".join(repr(v) for v in self.values)
        if self.kind is bool:
            return f"{label} is true or false"
        return f"{label} is {'an integer' if self.kind is int else 'a number'} {self._bounds(label)}"

    def _bounds(self, label: str) -> str:
        bounds = " ".join(x for x in (f"{self.low:g} <=" if self.low is not None else "", label,
                                       f"<= {self.high:g}" if self.high is not None else "") if x)
        return bounds + (f" [{self.unit}]" if self.unit else "")

    def check(self, value: Any, label: str | None = None) -> Any:
        """``value`` normalised to the option's type, or :class:`OptionError` (one line naming the
        option, or ``label``: the key a scene spells it with)."""
        label = label or self.name
        if value is None and self.default is None:
            return None
        if self.values is not None:
            if isinstance(value, str) and value in self.values:
                return value
            hint = _close(value, self.values) if isinstance(value, str) else ""
            raise OptionError(f"{label} = {value!r} is not allowed{hint}; {self.allowed(label)}")
        if self.kind is bool:
            if isinstance(value, bool):
                return value
            raise OptionError(f"{label} = {value!r} is not allowed; {self.allowed(label)}")
        ok_type = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if self.kind is int:
            ok_type = ok_type and float(value).is_integer()
        if not ok_type:
            raise OptionError(f"{label} = {value!r} is not allowed; {self.allowed(label)}")
        if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
            raise OptionError(f"{label} = {value!r} violates {self._bounds(label)}")
        return self.kind(value)

    def parse(self, text: str) -> Any:
        """The option's value from a command line or ``NAME=VALUE`` string, checked."""
        text = text.strip()
        if self.kind is bool:
            lowered = text.lower()
            if lowered in ("true", "yes", "on", "1"):
                return True
            if lowered in ("false", "no", "off", "0"):
                return False
            raise OptionError(f"{self.name} = {text!r} is not allowed; {self.allowed()}")
        if self.kind in (int, float) and self.values is None:
            if self.kind is int:
                try:
                    return self.check(int(text))  # every digit, as given
                except ValueError:
                    pass
            try:
                number = float(text)
            except ValueError:
                raise OptionError(f"{self.name} = {text!r} is not a number; {self.allowed()}") from None
            if self.kind is int and number.is_integer() and abs(number) > 2**53:
                # beyond the exact integers of a double: the value as given, not its 300 digits
                raise OptionError(f"{self.name} = {text} violates {self._bounds(self.name)}")
            return self.check(int(number) if self.kind is int and number.is_integer() else number)
        return self.check(text)


def _table(*options: Option) -> Mapping[str, Option]:
    return MappingProxyType({o.name: o for o in options})


#: every fidelity option, in the order shown by ``--help`` and ``Options.to_dict``
OPTIONS: Mapping[str, Option] = _table(
    Option("elements", None, "number of membrane elements n (default: the parameter set's n)",
           kind=int, low=1, high=100000),
    Option("radiator", "retarded", "the radiator: per-element retarded times (Eqs. 11-14), one common "
           "far-field delay h_r/c0 for every source, or none (no pressure)",
           values=("retarded", "far-field", "none")),
    Option("disc_radiation", False, "include the rigid disc's own radiation (Eq. 11 sums over the membrane only)",
           kind=bool),
    Option("theta", 0.0, "receptor angle from the axis at the distance h_r, for the co-simulation's pressure (the "
           "radiator and speaker FMUs; the linear analysis at angles is conedea directivity)",
           kind=float, low=0.0, high=90.0, unit="deg"),
    Option("air_loading", False, "couple the air's radiation impedance into the motion (the Rayleigh kernel on the "
           "membrane and disc): Z(w) in the frequency domain, its added mass in the time domain (the paper: off)",
           kind=bool),
    Option("dynamics", "nonlinear", "the mechanics: nonlinear (Eqs. 1-10), or linear about the equilibrium at "
           "the drive's rms voltage under the exact load (V^2/2) dC/dq (Eq. 18)",
           values=("nonlinear", "linear")),
    Option("integrator", "esdirk3", "the DEA integrator (a stiffly accurate singly diagonally implicit "
           "Runge-Kutta method with an embedded error estimate)", values=("esdirk3", "trbdf2")),
    Option("rtol", None, "relative tolerance of the DEA integrator (default: the path's)",
           kind=float, low=1e-14, high=0.1),
    Option("h_max", None, "largest internal step of the DEA integrator (default: the path's)",
           kind=float, low=1e-9, high=1.0, unit="s"),
    Option("step", None, "communication step of the co-simulation (default: the path's)",
           kind=float, low=1e-9, high=1.0, unit="s"),
    Option("scheme", "gauss-seidel", "co-simulation master algorithm", values=("gauss-seidel", "jacobi")),
    Option("fmus", "separate", "the speaker's FMUs: separate DEA and radiator, or the fused speaker FMU "
           "(the same pressure, bit for bit, in one block)", values=("separate", "fused")),
    Option("harmonics", 16, "harmonics of the periodic solver's Fourier series (the THD uses the first 10)",
           kind=int, low=1, high=4096),
    Option("steady_state", "periodic", "how a THD point's periodic steady state is found: harmonic "
           "balance (periodic) or the FMU co-simulation run until the harmonics settle (cosim)",
           values=("periodic", "cosim")),
    Option("solver", "auto", "frequency-response solver of the linear analysis (auto: modal for small n, "
           "banded above)", values=("auto", "modal", "banded", "dense")),
)


def option(name: str) -> Option:
    """The table entry ``name``, or :class:`OptionError` with the closest name."""
    try:
        return OPTIONS[name]
    except (KeyError, TypeError):
        raise OptionError(f"unknown option {name!r}{_close(name, OPTIONS)}; the options are "
                          + ", ".join(OPTIONS)) from None


class Options(Mapping):
    """The fidelity options a user gave (frozen, checked); every other option reads as its default.

    Mapping over every option name (``dict(opts)`` has them all); attribute access
    (``opts.radiator``) is the same. Equal when the given values are equal.
    """

    __slots__ = ("_given",)

    def __init__(self, values: Mapping[str, Any] | None = None, /, **more: Any):
        given = {}
        for name, value in {**(values or {}), **more}.items():
            spec = option(name)
            checked = spec.check(value)
            if checked is not None:
                given[name] = checked
        object.__setattr__(self, "_given", MappingProxyType(given))

    @classmethod
    def parse(cls, items: list[str] | tuple[str, ...]) -> "Options":
        """From ``NAME=VALUE`` strings (a command line's ``--option``)."""
        values = {}
        for item in items:
            name, sep, text = item.partition("=")
            if not sep:
                raise OptionError(f"option {item!r} must be NAME=VALUE, e.g. radiator=far-field")
            values[name.strip()] = option(name.strip()).parse(text)
        return cls(values)

    # ------------------------------------------------------------------ frozen mapping
    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        spec = option(name)
        return self._given.get(name, spec.default)

    def __setattr__(self, name, value):
        raise OptionError(f"options are frozen: use replace({name}=...) for a changed copy")

    __delattr__ = __setattr__

    def __getitem__(self, name: str) -> Any:
        return self.__getattr__(name)

    def __iter__(self) -> Iterator[str]:
        return iter(OPTIONS)

    def __len__(self) -> int:
        return len(OPTIONS)

    def __eq__(self, other) -> bool:
        return isinstance(other, Options) and dict(self._given) == dict(other._given)

    def __hash__(self) -> int:
        return hash(tuple(sorted(self._given.items())))

    def __repr__(self) -> str:
        return "Options(" + ", ".join(f"{k}={v!r}" for k, v in self._given.items()) + ")"

    def __reduce__(self):  # picklable (worker processes)
        return (Options, (dict(self._given),))

    # ------------------------------------------------------------------ derived copies
    def given(self) -> dict[str, Any]:
        """The values set explicitly (the others are defaults)."""
        return dict(self._given)

    def replace(self, **values: Any) -> "Options":
        """A copy with ``values`` set (checked); ``None`` resets an option to its default."""
        merged = dict(self._given)
        for name, value in values.items():
            option(name)
            if value is None:
                merged.pop(name, None)
            else:
                merged[name] = value
        return Options(merged)

    def with_defaults(self, **defaults: Any) -> "Options":
        """A copy where the options not given take ``defaults`` (a path's own defaults)."""
        return Options({**defaults, **self._given})

    def to_dict(self) -> dict[str, Any]:
        """Every option with its value (defaults included), for JSON."""
        return {name: self[name] for name in OPTIONS}

    def require(self, name: str, allowed: tuple[Any, ...], where: str) -> Any:
        """The value of ``name`` if ``where`` supports it, else one line naming what it supports."""
        value = self[name]
        if value not in allowed:
            raise OptionError(f"{name} = {value!r} is not available for {where} (there: "
                              + ", ".join(repr(a) for a in allowed) + ")")
        return value

    def apply(self, params):
        """``params`` with ``elements`` applied (a :class:`~conedea_plant.parameters.Parameters`)."""
        n = self._given.get("elements")
        return params if n is None or n == params.n else params.replace(n=n)


DEFAULT = Options()
