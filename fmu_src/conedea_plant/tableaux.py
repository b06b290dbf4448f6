"""The ESDIRK tableaux of the DEA integrator (:mod:`conedea_plant.integrator`, whose docstring gives
their sources and properties): TR-BDF2 and ESDIRK3(2)4L[2]SA, each as ``(A, b, bhat, order,
embedded order)`` with ``A[i, i] = g`` for ``i >= 1``, ``A[0, 0] = 0`` and ``b = A[-1]`` (stiffly
accurate). Their order conditions are checked in tests/test_plant_integrator.py.
"""

from __future__ import annotations

import math

import numpy as np


def _trbdf2():
    g = 1.0 - math.sqrt(2.0) / 2.0  # the trapezoidal stage ends at c2 = 2 g = 2 - sqrt 2
    w = math.sqrt(2.0) / 4.0
    A = np.array([[0.0, 0.0, 0.0], [g, g, 0.0], [w, w, g]])
    b = A[-1].copy()
    bhat = np.array([(1.0 - w) / 3.0, (3.0 * w + 1.0) / 3.0, g / 3.0])
    return A, b, bhat, 2, 3


def _esdirk3():
    g = 1767732205903.0 / 4055673282236.0
    A = np.zeros((4, 4))
    A[1, :2] = [g, g]
    A[2, :3] = [2746238789719.0 / 10658868560708.0, -640167445237.0 / 6845629431997.0, g]
    A[3, :4] = [1471266399579.0 / 7840856788654.0, -4482444167858.0 / 7529755066697.0,
                11266239266428.0 / 11593286722821.0, g]
    b = A[-1].copy()
    bhat = np.array([2756255671327.0 / 12835298489170.0, -10771552573575.0 / 22201958757719.0,
                     9247589265047.0 / 10645013368117.0, 2193209047091.0 / 5459859503100.0])
    return A, b, bhat, 3, 2


#: the integrators: (name, the FMU's Integer ``method`` code, tableau). A code is fixed once
#: published: a new method takes a new code, none is renumbered or reused.
_METHOD_TABLE = (("trbdf2", 1, _trbdf2()), ("esdirk3", 2, _esdirk3()))
#: name -> (A, b, bhat, order, embedded order); A[i, i] = g for i >= 1, A[0, 0] = 0, b = A[-1]
METHODS = {name: tableau for name, _, tableau in _METHOD_TABLE}
#: name -> the FMU's code
METHOD_CODES = {name: code for name, code, _ in _METHOD_TABLE}
METHOD_NAMES = tuple(METHODS)
