"""The error hierarchy of the plant model.

Every error names the quantity at fault, its value and the bound it broke, so that a command line,
an FMU log or a scene report can pass the message on unchanged.
"""

from __future__ import annotations


class ConedeaError(Exception):
    """Base class of every error raised on purpose by conedea."""


class ParameterError(ConedeaError, ValueError):
    """One or more parameters are unknown, missing, non-finite or out of range.

    ``problems`` holds one message per offending entry; ``str()`` joins them.
    """

    def __init__(self, problems: list[str] | str):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


class GeometryError(ConedeaError, ValueError):
    """A configuration outside the model's domain: an element folded over, a node on the axis."""


class EquilibriumError(ConedeaError, RuntimeError):
    """No stable static equilibrium could be reached (limit point, loss of tension, fold).

    ``voltage_reached`` is the last voltage [V] at which a stable equilibrium was found.
    """

    def __init__(self, message: str, voltage_reached: float | None = None):
        self.voltage_reached = voltage_reached
        super().__init__(message)


class ConedeaWarning(UserWarning):
    """Base class of the warnings conedea issues on purpose (a result computed, but to be read with
    care); the command line prints each as one line on stderr."""
