"""Parameter sets of the cone DEA loudspeaker: one spec table, TOML data in SI, one frozen object.

A parameter set is a TOML file whose entries are either bare numbers in the SI unit of the spec, or
tables ``{value = ..., unit = "..."}`` whose unit must be that SI unit (we convert nothing: a file in
millimetres is refused with the unit it should use). Sections (``[geometry]``, ``[material]``, ...)
are for the reader only; names are unique across them.

The default set is Table 1 of the paper with the corrections of docs/model.md (``rho_e`` =
1230 kg/m^3, ``l_e`` is Table 1's ``h_e``), plus the air and receptor of the case study.

Validation collects every problem before raising one :class:`~conedea_plant.errors.ParameterError`:
unknown names (with the closest valid names), missing names, non-finite values, wrong units and
violated bounds, each naming the quantity, its value and the bound.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import ParameterError


@dataclass(frozen=True)
class Spec:
    """One entry of the spec table: the name, its SI unit, what it is, and its bound."""

    name: str
    unit: str
    description: str
    bound: str  # human-readable bound, used in messages
    check: Callable[[float], bool]
    integer: bool = False
    #: a fidelity parameter beyond the paper: its value when a parameter set leaves it out (older
    #: files stay valid), and the value that leaves the paper's model unchanged
    default: float | None = None
    #: declared by every plant FMU (the fidelity parameters only by the FMU that implements them)
    fmu: bool = True


def _positive(x: float) -> bool:
    return x > 0.0


def _non_negative(x: float) -> bool:
    return x >= 0.0


def _any(x: float) -> bool:
    return True


SPECS: tuple[Spec, ...] = (
    # geometry
    Spec("r_i", "m", "radius of the rigid central disc (inner membrane edge)", "0 < r_i < r_o", _positive),
    Spec("r_o", "m", "radius of the fixed outer frame (outer membrane edge)", "r_o > r_i", _positive),
    Spec("t0", "m", "membrane thickness in the undeformed (unstretched) state", "t0 > 0", _positive),
    Spec("lambda_p", "1", "equibiaxial pre-stretch of the flat membrane", "lambda_p >= 1", lambda x: x >= 1.0),
    Spec("n", "1", "number of concentric membrane elements", "integer n >= 1", lambda x: x >= 1, integer=True),
    # material (Yeoh hyperelasticity, Eq. 16; Kelvin-Voigt viscosity, Eq. 8; dielectric)
    Spec("C10", "Pa", "Yeoh constant C10 (initial shear modulus 2*C10)", "2*C10 > 0", _positive),
    Spec("C20", "Pa", "Yeoh constant C20", "finite", _any),
    Spec("C30", "Pa", "Yeoh constant C30", "finite", _any),
    Spec("eta", "Pa*s", "viscous coefficient of the Kelvin-Voigt model", "eta >= 0", _non_negative),
    Spec("epsilon", "F/m", "permittivity of the elastomer", "epsilon > 0", _positive),
    Spec("rho_e", "kg/m^3", "equivalent density of membrane and electrodes", "rho_e > 0", _positive),
    # dynamics of the disc and the biasing spring
    Spec("M_e", "kg", "mass of the rigid central disc", "M_e > 0", _positive),
    Spec("k_e", "N/m", "stiffness of the biasing spring", "k_e >= 0", _non_negative),
    Spec("l_e", "m", "free position of the biasing spring (Table 1: h_e)", "finite", _any),
    Spec("B_zn", "kg/s", "viscous damping on the disc coordinate z_n", "B_zn >= 0", _non_negative),
    # air and receptor (Sect. 3.2)
    Spec("h_r", "m", "distance of the on-axis receptor from the baffle plane", "h_r > 0", _positive),
    Spec("rho0", "kg/m^3", "density of air", "rho0 > 0", _positive),
    Spec("c0", "m/s", "speed of sound in air", "c0 > 0", _positive),
    # fidelity beyond the paper (Sect. 5; issue 15), each off at its default
    Spec("E_b", "V/m", "dielectric strength: breakdown where V lambda1 lambda2 / t0 reaches it (0: no check)",
         "E_b >= 0", _non_negative, default=0.0, fmu=False),
    Spec("R_sq", "ohm", "sheet resistance of each electrode, per square: the membrane becomes an RC line (0: none)",
         "R_sq >= 0", _non_negative, default=0.0, fmu=False),
    Spec("R_s", "ohm", "source resistance of the amplifier (0: an ideal voltage source)",
         "R_s >= 0", _non_negative, default=0.0, fmu=False),
    Spec("I_e", "kg*m^2", "moment of inertia of the disc about a diameter (0: a uniform disc, M_e r_i^2 / 4)",
         "I_e >= 0", _non_negative, default=0.0, fmu=False),
)

#: the most elements a parameter set may ask for (memory and time are O(n); far beyond any need)
MAX_ELEMENTS = 100_000

SPEC_BY_NAME: dict[str, Spec] = {s.name: s for s in SPECS}
NAMES: tuple[str, ...] = tuple(s.name for s in SPECS)


@dataclass(frozen=True)
class Parameters:
    """A validated parameter set of the cone DEA loudspeaker, all values in SI units.

    Build one with :func:`default_parameters`, :func:`load_parameters` or :meth:`replace`; the
    constructor validates, so an instance is always within bounds.
    """

    r_i: float
    r_o: float
    t0: float
    lambda_p: float
    n: int
    C10: float
    C20: float
    C30: float
    eta: float
    epsilon: float
    rho_e: float
    M_e: float
    k_e: float
    l_e: float
    B_zn: float
    h_r: float
    rho0: float
    c0: float
    E_b: float = 0.0
    R_sq: float = 0.0
    R_s: float = 0.0
    I_e: float = 0.0

    def __post_init__(self) -> None:
        problems = _check_values({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        if problems:
            raise ParameterError(problems)
        object.__setattr__(self, "n", int(self.n))

    def replace(self, **changes: Any) -> "Parameters":
        """A new, validated set with some values changed (names checked, with suggestions)."""
        _check_names(changes)
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    @property
    def breakdown_field(self) -> float:
        """The dielectric strength [V/m]; infinite when ``E_b = 0`` (no breakdown check)."""
        return self.E_b if self.E_b > 0.0 else math.inf

    @property
    def disc_inertia(self) -> float:
        """The disc's moment of inertia about a diameter [kg m^2]: ``I_e``, or ``M_e r_i^2 / 4``
        (a uniform disc) when ``I_e = 0``."""
        return self.I_e if self.I_e > 0.0 else self.M_e * self.r_i**2 / 4.0

    @property
    def membrane_mass(self) -> float:
        """Mass of the membrane [kg]: rho_e * (t0/lambda_p^2) * pi (r_o^2 - r_i^2)."""
        return self.rho_e * self.t0 / self.lambda_p**2 * math.pi * (self.r_o**2 - self.r_i**2)


def _suggest(name: str) -> str:
    close = difflib.get_close_matches(name, NAMES, n=3, cutoff=0.5)
    return f" (did you mean {', '.join(close)}?)" if close else f" (valid names: {', '.join(NAMES)})"


def _check_names(values: Mapping[str, Any]) -> None:
    problems = [f"unknown parameter '{k}'{_suggest(k)}" for k in values if k not in SPEC_BY_NAME]
    if problems:
        raise ParameterError(problems)


def _check_values(values: Mapping[str, Any]) -> list[str]:
    """Every problem with a complete mapping of names to numbers, as messages."""
    problems: list[str] = []
    for spec in SPECS:
        x = values[spec.name]
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            problems.append(f"{spec.name} = {x!r} is not a number ({spec.description}, in {spec.unit})")
            continue
        try:
            finite = math.isfinite(x)
        except OverflowError:  # an integer beyond the range of a float
            problems.append(f"{spec.name} = {str(x)[:8]}... ({len(str(abs(x)))} digits) is beyond the range of a "
                            f"float ({spec.description})")
            continue
        if not finite:
            problems.append(f"{spec.name} = {x} is not finite ({spec.description})")
            continue
        if spec.integer and x != int(x):
            problems.append(f"{spec.name} = {x} must be an integer ({spec.bound})")
            continue
        if not spec.check(x):
            unit = f" {spec.unit}" if spec.unit != "1" else ""  # a pure number has none
            problems.append(f"{spec.name} = {x:g}{unit} violates {spec.bound}")
        elif spec.name == "n" and x > MAX_ELEMENTS:
            problems.append(f"n = {x} elements exceeds the budget of {MAX_ELEMENTS} (memory and time grow "
                            "with n)")
    r_i, r_o = values.get("r_i"), values.get("r_o")
    if all(isinstance(v, (int, float)) and math.isfinite(v) for v in (r_i, r_o)) and not r_i < r_o:
        problems.append(f"r_i = {r_i:g} m must be smaller than r_o = {r_o:g} m (0 < r_i < r_o)")
    return problems


def _flatten(table: Mapping[str, Any], source: str, top: bool = True) -> tuple[dict[str, Any], list[str]]:
    """Flatten reader-only sections and strip units; return values and unit problems."""
    flat: dict[str, Any] = {}
    problems: list[str] = []
    for key, item in table.items():
        if isinstance(item, dict) and "value" not in item and key in SPEC_BY_NAME:
            spec = SPEC_BY_NAME[key]
            problems.append(f"parameter '{key}' has no value in {source} (a table [{key}] or {{ ... }} without "
                            f"'value'): write {key} = NUMBER or {key} = {{ value = NUMBER, unit = \"{spec.unit}\" }}")
            continue
        if isinstance(item, dict) and "value" not in item:
            if not top:
                problems.append(f"section [{key}] in {source} is inside another section: sections (e.g. "
                                "[geometry]) hold parameters, not further sections")
                continue
            sub, sub_problems = _flatten(item, source, top=False)
            for k in sub:
                if k in flat:
                    problems.append(f"parameter '{k}' is given twice in {source}")
            flat.update(sub)
            problems += sub_problems
            continue
        if isinstance(item, dict):
            extra = set(item) - {"value", "unit", "description"}
            if extra:
                problems.append(f"parameter '{key}' has unknown fields {sorted(extra)} in {source}")
            unit = item.get("unit")
            spec = SPEC_BY_NAME.get(key)
            if spec is not None and unit is not None and unit != spec.unit:
                problems.append(
                    f"parameter '{key}' is given in '{unit}'; give it in the SI unit '{spec.unit}'"
                )
            item = item.get("value")
        if key in flat:
            problems.append(f"parameter '{key}' is given twice in {source}")
        flat[key] = item
    return flat, problems


def parameters_from_mapping(values: Mapping[str, Any], source: str = "the parameter set") -> Parameters:
    """Validate a (possibly sectioned) mapping and build :class:`Parameters`; all problems at once."""
    flat, problems = _flatten(values, source)
    problems += [f"unknown parameter '{k}'{_suggest(k)} in {source}" for k in flat if k not in SPEC_BY_NAME]
    for spec in SPECS:
        if spec.default is not None and spec.name not in flat:
            flat[spec.name] = spec.default
    missing = [s.name for s in SPECS if s.name not in flat]
    problems += [f"missing parameter '{m}' ({SPEC_BY_NAME[m].description}, in {SPEC_BY_NAME[m].unit}) in {source}" for m in missing]
    if not missing:
        problems += _check_values(flat)
    if problems:
        raise ParameterError(problems)
    return Parameters(**{k: flat[k] for k in NAMES})


#: the named parameter sets a file may start from (``base = "table1"``)
BASE_SETS = ("table1",)


#: the largest TOML file read (a parameter set or a scene is a few kB): a larger one, or a device
#: such as /dev/zero that never ends, is refused instead of read into memory
MAX_TOML_BYTES = 1 << 20


def read_toml(path: Path, what: str, error: Callable[[str], Exception] = ParameterError) -> dict[str, Any]:
    """The TOML file ``path`` (``what``: "parameter file", "scene file") as a table; a file that
    cannot be read, is not UTF-8 (a byte-order mark is allowed), exceeds :data:`MAX_TOML_BYTES` or
    is not TOML raises ``error(message)`` with one line naming it."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_TOML_BYTES + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_TOML_BYTES:
        raise error(f"{what} {path} is larger than {MAX_TOML_BYTES / 2**20:g} MB: not a {what} "
                    "(a few kB of TOML)") from None
    try:
        text = data.decode("utf-8-sig")  # an editor's byte-order mark is no error
    except UnicodeDecodeError as exc:
        raise error(f"{what} {path} is not UTF-8 text (byte {exc.start}: "
                    f"{exc.object[exc.start:exc.start + 1]!r})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} {path} is not valid TOML: {exc}") from None


def load_parameters(path: str | Path, _seen: tuple[Path, ...] = ()) -> Parameters:
    """Read and validate a TOML parameter file: an overlay on a base set.

    The file's values replace those of its base, ``base = "table1"`` (the default: Table 1, as
    :func:`default_parameters`) or ``base = "other.toml"`` (another parameter file, relative to this
    one, itself an overlay); ``base = "none"`` asks for a complete set. A file with only
    ``k_e = 80`` is Table 1 with a stiffer spring.
    """
    if not str(path).strip():
        raise ParameterError("the parameter file's name is empty")
    path = Path(path)
    data = read_toml(path, "parameter file")
    base = data.pop("base", "table1")
    if not isinstance(base, str) or not base.strip():
        raise ParameterError(f"base = {base!r} in {path} must be \"table1\", \"none\" or the path of a parameter file")
    flat, problems = _flatten(data, str(path))
    if problems:
        raise ParameterError(problems)
    if base == "none":
        return parameters_from_mapping(data, source=str(path))
    if base in BASE_SETS:
        values = default_parameters().as_dict()
    else:
        base_path = (path.parent / base).resolve()
        if base_path in _seen or len(_seen) > 8:
            raise ParameterError(f"base = {base!r} in {path} makes a cycle of parameter files")
        values = load_parameters(base_path, _seen + (path.resolve(),)).as_dict()
    unknown = [f"unknown parameter '{k}'{_suggest(k)} in {path}" for k in flat if k not in SPEC_BY_NAME]
    values.update((k, v) for k, v in flat.items() if k in SPEC_BY_NAME)
    problems = unknown + [f"{p} (in {path})" for p in _check_values(values)]
    if problems:
        raise ParameterError(problems)
    return Parameters(**values)


def default_parameters() -> Parameters:
    """Table 1 of the paper (corrected as in docs/model.md), with air at 1.2 kg/m^3, 343 m/s, h_r = 1 m."""
    text = resources.files("conedea_plant").joinpath("data/table1.toml").read_text(encoding="utf-8")
    return parameters_from_mapping(tomllib.loads(text), source="the default parameter set (Table 1)")


def parse_override(text: str) -> tuple[str, float]:
    """Parse one ``NAME=VALUE`` override (value in SI units)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"override '{text}' is not of the form NAME=VALUE")
    if name not in SPEC_BY_NAME:
        raise ParameterError(f"unknown parameter '{name}'{_suggest(name)}")
    spec = SPEC_BY_NAME[name]
    if spec.integer:
        with contextlib.suppress(ValueError):
            return name, int(value)  # every digit of a large integer, not a float's approximation
    try:
        number = float(value)
    except ValueError:
        raise ParameterError(f"override '{text}': '{value.strip()}' is not a number (SI unit {spec.unit})") from None
    if spec.integer and math.isfinite(number) and number == int(number):
        return name, int(number)
    return name, number


def apply_overrides(params: Parameters, overrides: list[str]) -> Parameters:
    """Apply ``NAME=VALUE`` overrides; every problem (parse and bounds) is reported at once."""
    values = params.as_dict()
    problems: list[str] = []
    given: dict[str, str] = {}
    for text in overrides:
        try:
            name, number = parse_override(text)
        except ParameterError as exc:
            problems += exc.problems
            continue
        if name in given:
            problems.append(f"parameter '{name}' is set twice ({given[name]} and {text.strip()}): give it once")
            continue
        given[name] = text.strip()
        values[name] = number
    problems += _check_values(values)
    if problems:
        raise ParameterError(problems)
    return Parameters(**values)
