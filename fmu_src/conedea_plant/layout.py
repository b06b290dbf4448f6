r"""The layout of the DEA's outputs: one table from which the offsets, ``output_size`` and the FMU
variable declarations are generated.

:data:`OUTPUTS` lists the fields of the DEA's flat output array ``y`` in array order, each with its
length as a function of the number of elements ``n`` (``per``: an element field has ``n`` entries,
named ``name[1]`` .. ``name[n]``; an edge field ``n + 1``, named ``name[0]`` .. ``name[n]``; a scalar
one), its unit and its description. The fields marked ``plant`` are those of
:func:`conedea_plant.integrator.plant_outputs` (the state's kinematics, Eqs. 6, 11-14, and the
capacitance, Eq. 6); the charge ``Q = C V`` and the mean current follow them in the FMU's array
(:data:`CHARGE_FIELDS`). :data:`ALIASES` are FMU outputs that repeat one entry of a field (the disc's
position and velocity are the last edge's).

Compiled code reads the offsets from :func:`y_offset` with the field constants below (``A_N``, ``S``,
...), checked against the table at import; Python code uses :func:`offsets`.

The FMU declares, in this order (value references follow it and stay as published): the aliases,
the edge fields interleaved by edge (``r[0], z[0], vr[0], vz[0], r[1], ...``), the element fields
interleaved by element, then the scalars (:func:`fmu_outputs`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Field:
    """One field of a flat array: ``per`` is ``"element"`` (n), ``"edge"`` (n + 1) or ``"scalar"`` (1);
    ``description`` may name the entry as ``{i}``."""

    name: str
    per: str
    unit: str
    description: str
    plant: bool = True

    def length(self, n: int) -> int:
        return _PER[self.per][0] * n + _PER[self.per][1]

    def entry_name(self, i: int) -> str:
        return self.name if self.per == "scalar" else f"{self.name}[{i}]"

    def entries(self, n: int) -> range:
        """The entry numbers of the names (1-based for elements, 0-based for edges)."""
        return range(1, n + 1) if self.per == "element" else range(self.length(n))


#: per -> (a, b) of the length a n + b; first entry number
_PER = {"element": (1, 0), "edge": (1, 1), "scalar": (0, 1)}

OUTPUTS = (
    Field("a_n", "element", "m/s2", "normal acceleration of element {i}, towards the listener"),
    Field("S", "element", "m2", "lateral area of element {i}"),
    Field("r_mid", "element", "m", "mid-point radius of element {i}"),
    Field("z_mid", "element", "m", "mid-point axial position of element {i}"),
    Field("r", "edge", "m", "radius of edge {i}"),
    Field("z", "edge", "m", "axial position of edge {i}"),
    Field("vr", "edge", "m/s", "radial velocity of edge {i}"),
    Field("vz", "edge", "m/s", "axial velocity of edge {i}"),
    Field("C", "scalar", "F", "capacitance"),
    Field("Q", "scalar", "C", "charge C V", plant=False),
    Field("i", "scalar", "A", "current d(CV)/dt drawn from the driver, mean over the last communication step",
          plant=False),
)

#: field constants of compiled code (indices into OUTPUTS)
A_N, S, R_MID, Z_MID, R, Z, VR, VZ, C, Q, I = range(11)
if tuple(f.name for f in OUTPUTS) != ("a_n", "S", "r_mid", "z_mid", "r", "z", "vr", "vz", "C", "Q", "i"):
    raise ImportError("layout.OUTPUTS and its field constants disagree")

#: the fields after the plant's, filled by the charge and the current
CHARGE_FIELDS = tuple(f.name for f in OUTPUTS if not f.plant)

#: FMU outputs repeating one entry: name -> (field, entry as a function of n, unit, description)
ALIASES = {
    "z_disc": ("z", lambda n: n, "m", "disc position z_n, > 0 away from the listener"),
    "v_disc": ("vz", lambda n: n, "m/s", "disc velocity dz_n/dt"),
}

#: what the radiator needs from the DEA (its inputs, in the order of its input array)
RADIATOR_INPUTS = ("a_n", "S", "r_mid", "z_mid", "z_disc", "v_disc")

_COEF = np.array([_PER[f.per] for f in OUTPUTS], dtype=np.int64)


@njit(inline="always")
def y_offset(field, n):
    """Offset of ``field`` (a constant of this module) in the output array of ``n`` elements."""
    o = 0
    for k in range(field):
        o += _COEF[k, 0] * n + _COEF[k, 1]
    return o


def offsets(n: int) -> dict[str, slice]:
    """name -> slice of every field of the output array."""
    out, o = {}, 0
    for f in OUTPUTS:
        out[f.name] = slice(o, o + f.length(n))
        o += f.length(n)
    return out


def output_size(n: int, charge: bool = False) -> int:
    """Length of the array of :func:`conedea_plant.integrator.plant_outputs` (with ``charge``: of
    the FMU's array, which adds ``Q`` and ``i``)."""
    return sum(f.length(n) for f in OUTPUTS if f.plant or charge)


def _described(text: str, unit: str) -> str:
    return f"{text} [{unit}]"


def fmu_outputs(n: int) -> list[tuple[str, int, str]]:
    """``(name, index into the FMU's output array, description with unit)`` of every DEA output, in
    declaration order (see the module docstring)."""
    off = offsets(n)
    rows = []
    for alias, (field, entry, unit, text) in ALIASES.items():
        rows.append((alias, off[field].start + entry(n), _described(text, unit)))
    for per in ("edge", "element", "scalar"):
        fields = [f for f in OUTPUTS if f.per == per]
        for pos, i in enumerate(fields[0].entries(n) if fields else ()):
            for f in fields:
                rows.append((f.entry_name(i), off[f.name].start + pos,
                             _described(f.description.format(i=i), f.unit)))
    return rows


def radiator_inputs(n: int) -> list[tuple[str, str]]:
    """``(name, description with unit)`` of the radiator's inputs in the order of its input array
    (the element fields of :data:`RADIATOR_INPUTS` entry by entry, then the aliases)."""
    by_name = {f.name: f for f in OUTPUTS}
    rows = []
    for name in RADIATOR_INPUTS:
        if name in ALIASES:
            _, _, unit, text = ALIASES[name]
            rows.append((name, _described(text, unit)))
            continue
        f = by_name[name]
        rows += [(f.entry_name(i), _described(f.description.format(i=i), f.unit)) for i in f.entries(n)]
    return rows
