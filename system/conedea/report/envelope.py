"""The figure of a long time series in memory that does not depend on its length: a min-max envelope.

A co-simulation streams its rows (to the CSV, the WAV and the figure) in blocks. For the figure,
:class:`Envelope` splits the ``total`` rows of the run into ``bins`` consecutive bins of
``per_bin = ceil(total / bins)`` rows and keeps, per bin and column, the first and last time and the
smallest and largest value: ``O(bins x columns)`` numbers, whatever the duration. Drawn as a band
from the minimum to the maximum over each bin (two vertices per bin, at its first and last time),
this shows every excursion of the signal (a peak is never dropped, nothing aliases), unlike every
k-th row, which folds a tone above the row rate / (2 k) onto a false slow one. A run of at most
``bins`` rows keeps every row (``per_bin`` = 1) and is drawn as a line.
"""

from __future__ import annotations

import numpy as np

#: bins of a figure's envelope: about two per pixel column of a figure 8 in wide at 130 dpi
BINS = 2000


class Envelope:
    """Min-max envelope of a run of ``total`` rows of ``names`` (``time`` first), fed block by block."""

    def __init__(self, names: list[str], total: int, bins: int = BINS):
        self.names = list(names)
        self.per_bin = max(1, -(-int(total) // int(bins)))
        count = -(-max(int(total), 1) // self.per_bin) + 1  # + 1: rows past ``total`` still have a bin
        width = len(self.names)
        self.t_first = np.full(count, np.nan)
        self.t_last = np.full(count, np.nan)
        self.low = np.full((count, width), np.inf)
        self.high = np.full((count, width), -np.inf)
        self.rows = 0

    def add(self, block: np.ndarray) -> None:
        """Fold the rows of ``block`` (2-D, one row per time, ``time`` in column 0) in."""
        block = np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[0] == 0:
            return
        index = (self.rows + np.arange(block.shape[0])) // self.per_bin
        index = np.minimum(index, self.t_first.size - 1)
        self.rows += block.shape[0]
        starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])
        bins = index[starts]
        # NaN rows (a failed step) must not vanish from the figure: fmin/fmax skip them, and a bin of
        # NaN only stays at +-inf, drawn as a gap
        low = np.fmin.reduceat(block, starts, axis=0)
        high = np.fmax.reduceat(block, starts, axis=0)
        self.low[bins] = np.fmin(self.low[bins], low)
        self.high[bins] = np.fmax(self.high[bins], high)
        first = np.isnan(self.t_first[bins])
        self.t_first[bins[first]] = block[starts[first], 0]
        ends = np.r_[starts[1:], block.shape[0]] - 1
        self.t_last[bins] = block[ends, 0]

    def series(self, names: list[str] | None = None) -> dict[str, tuple]:
        """name -> ``(t, values)`` (every row kept: one row a bin) or ``(t, low, high)`` with two
        vertices a bin (its first and last time), for :func:`conedea.report.plots.timeseries`."""
        used = ~np.isnan(self.t_first)
        out: dict[str, tuple] = {}
        for j, name in enumerate(self.names):
            if j == 0 or (names is not None and name not in names):
                continue
            low, high = self.low[used, j], self.high[used, j]
            low = np.where(np.isfinite(low), low, np.nan)
            high = np.where(np.isfinite(high), high, np.nan)
            if self.per_bin == 1:
                out[name] = (self.t_first[used], low)
            else:
                t = np.column_stack([self.t_first[used], self.t_last[used]]).ravel()
                out[name] = (t, np.repeat(low, 2), np.repeat(high, 2))
        return out
