r"""Driving voltages (Sect. 4.2, Eqs. 21-22): the registry of drives, one class per module.

:data:`DRIVES` maps a drive's name (a scene's ``kind``, the command line's ``--drive``) to its class
(:class:`~conedea_plant.drives.base.Drive`): its settings and their checks, ``voltage(t)``, its
periodic form for the harmonic-balance solver, and the model name of its driver FMU. Adding a drive
is one module here with one class, and its line below (docs/architecture.md, "Adding a drive").
"""

from __future__ import annotations

from .base import (MAPPING_NAMES, MAPPINGS, SINE, SQUARE_ROOT_RANGE, SQUARE_ROOTED, Drive, DriveError,
                   PeriodicForm, Setting, VoltageFunction, is_number, map_signal, map_signals)
from .predistorted import PredistortedDrive
from .sine import Sine, sine
from .sqrt import SquareRootedSine, square_rooted_sine
from .sweep import Sweep, log_sweep, sweep_phase
from .twotone import TwoTone
from .wav import AudioSignal, Wav, audio, read_wav

#: name -> drive class, in the order they are offered
DRIVES: dict[str, type[Drive]] = {cls.name: cls for cls in (
    Sine,
    SquareRootedSine,
    Sweep,
    Wav,
    PredistortedDrive,
    TwoTone,
)}
#: the drives that have a driver FMU
FMU_DRIVES: dict[str, type[Drive]] = {k: v for k, v in DRIVES.items() if v.fmu_model}


def drive_class(name: str, wanted: str = "") -> type[Drive]:
    """The class of drive ``name``; ``wanted`` narrows the choice: "tone" (single-tone periodic
    drives, the THD's), "periodic" (a periodic form), "fmu" (a driver FMU)."""
    choices = {k: v for k, v in DRIVES.items() if _offers(v, wanted)}
    if name not in choices:
        what = {"tone": "single-tone ", "periodic": "periodic ", "fmu": "driver-FMU "}.get(wanted, "")
        raise DriveError(f"unknown {what}drive '{name}' (choose {', '.join(choices)})")
    return choices[name]


def _offers(cls: type[Drive], wanted: str) -> bool:
    if wanted == "tone":
        return cls.tone
    if wanted == "periodic":
        return cls.periodic_form is not Drive.periodic_form
    if wanted == "fmu":
        return cls.fmu_model is not None
    return True


def names(wanted: str = "") -> list[str]:
    """Drive names offering ``wanted`` (see :func:`drive_class`)."""
    return [k for k, v in DRIVES.items() if _offers(v, wanted)]


__all__ = ["DRIVES", "FMU_DRIVES", "MAPPINGS", "MAPPING_NAMES", "SINE", "SQUARE_ROOTED", "SQUARE_ROOT_RANGE",
           "AudioSignal", "Drive", "DriveError", "PeriodicForm", "PredistortedDrive", "Setting", "Sine",
           "SquareRootedSine", "Sweep", "TwoTone", "VoltageFunction", "Wav", "audio", "drive_class", "is_number",
           "log_sweep", "map_signal", "map_signals", "names", "read_wav", "sine", "square_rooted_sine",
           "sweep_phase"]
