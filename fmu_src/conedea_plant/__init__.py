"""conedea_plant: the physics core of the cone DEA loudspeaker (pure numerics, no I/O).

The names below are imported on first use (PEP 562), so that importing a light submodule
(``conedea_plant.errors``, ``conedea_plant.parameters``) does not load NumPy, SciPy and numba: the
command line answers ``--help`` and a bad argument at once.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# numba's cached kernels compiled from other sources than these are deleted before any is loaded
# (compiled_cache: numba keys a cache on one file, our kernels compile several into one)
from .compiled_cache import check as _check_compiled_cache  # noqa: E402

_check_compiled_cache()

#: public name -> the submodule that defines it
_LAZY = {
    "ConedeaError": "errors", "ConedeaWarning": "errors", "EquilibriumError": "errors",
    "GeometryError": "errors", "ParameterError": "errors",
    "ConeDEA": "model", "FirstOrderJacobian": "model",
    "Parameters": "parameters", "default_parameters": "parameters", "load_parameters": "parameters",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'conedea_plant' has no attribute '{name}'")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
