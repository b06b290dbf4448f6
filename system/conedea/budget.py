"""The work a single command may ask for, checked before any of it is done.

A request beyond a budget is refused up front with one line naming the quantity, its value and the
bound, instead of running for hours or failing deep inside with a memory error. The bounds are
generous for any study of the speaker (the paper's figures use at most a few hundred points and
about 10^5 steps) and small enough that a run within them ends in reasonable time on a laptop;
memory does not grow with the number of steps (the co-simulation streams its rows to files).
"""

from __future__ import annotations

import os

from conedea_plant import ConedeaError

#: frequency points of one curve (spl, bode, thd-sweep) or points of a force-displacement curve
MAX_POINTS = 100_000
#: communication steps of one co-simulation (35 min of sound at 48 kHz)
MAX_STEPS = 100_000_000
#: recorded values of one co-simulation (steps x recorded variables): about 5 GB of CSV
MAX_VALUES = 250_000_000


#: the band of drive and analysis frequencies [Hz]: beyond it the periods, the harmonics' time
#: steps or the sampled times leave floating point (a period of 1e308 s, 1e-308 s); the model's
#: resolved band (a few kHz at n = 5, docs/accuracy.md) lies well inside and is warned about apart
MIN_FREQUENCY_HZ = 1e-3
MAX_FREQUENCY_HZ = 1e8


#: worker processes per core of this machine (--workers): each is a Python with NumPy, SciPy and
#: numba loaded (about 100 MB) and more than a few per core only wait for each other
WORKERS_PER_CORE = 4


def max_workers() -> int:
    """The most worker processes a command starts on this machine."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


class BudgetError(ConedeaError, ValueError):
    """A request for more work than a command does in one run."""


def check_budget(what: str, value: float, bound: float, hint: str = "") -> None:
    """Refuse ``value`` > ``bound`` with one line (``what`` names the quantity)."""
    if not value <= bound:
        raise BudgetError(f"{what} = {value:.6g} exceeds the budget of {bound:.6g}" + (f" ({hint})" if hint else ""))
