"""conedea_plant: the physics core of the cone DEA loudspeaker (pure numerics, no I/O)."""

from .errors import ConedeaError, ConedeaWarning, EquilibriumError, GeometryError, ParameterError
from .model import ConeDEA, FirstOrderJacobian
from .parameters import Parameters, default_parameters, load_parameters

__version__ = "0.1.0"

__all__ = [
    "ConeDEA", "ConedeaError", "ConedeaWarning", "EquilibriumError", "FirstOrderJacobian", "GeometryError",
    "ParameterError", "Parameters", "default_parameters", "load_parameters", "__version__",
]
