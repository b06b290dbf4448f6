"""The min-max envelope of a streamed time series (the figures of long runs, issue 13): the same
bins as a direct min/max over the whole array, whatever the blocks, in memory that does not grow
with the run's length, and drawn as bands."""

import numpy as np
import pytest

from conedea.report.envelope import Envelope


def _rows(total, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(1, total + 1) * 1e-4
    return np.column_stack([t, np.sin(2 * np.pi * 400 * t) + 0.1 * rng.standard_normal(total), rng.standard_normal(total)])


@pytest.mark.parametrize("total,bins", [(10_007, 100), (999, 1000), (5, 3), (20_000, 2000)])
def test_envelope_is_the_min_and_max_of_each_bin_whatever_the_blocks(total, bins):
    rows = _rows(total)
    env = Envelope(["time", "a", "b"], total, bins)
    rng = np.random.default_rng(1)
    start = 0
    while start < total:  # blocks of random sizes, some across bin edges
        size = int(rng.integers(1, 700))
        env.add(rows[start:start + size])
        start += size
    per = -(-total // bins)
    assert env.per_bin == per and env.rows == total
    series = env.series()
    for j, name in ((1, "a"), (2, "b")):
        if per == 1:  # every row kept: drawn as it is
            t, y = series[name]
            assert np.array_equal(t, rows[:, 0]) and np.array_equal(y, rows[:, j])
            continue
        t, low, high = series[name]
        edges = np.arange(0, total, per)
        assert np.array_equal(low[::2], np.minimum.reduceat(rows[:, j], edges))
        assert np.array_equal(high[1::2], np.maximum.reduceat(rows[:, j], edges))
        assert np.array_equal(t[::2], rows[edges, 0]) and np.array_equal(t[1::2], rows[np.r_[edges[1:], total] - 1, 0])
        assert len(t) <= 2 * bins


def test_envelope_memory_does_not_grow_with_the_run():
    short, long = Envelope(["time", "x"], 10_000), Envelope(["time", "x"], 10_000_000)
    assert short.low.nbytes == pytest.approx(long.low.nbytes, rel=0.01)


def test_envelope_keeps_a_nan_row_out_and_rows_past_the_total():
    env = Envelope(["time", "x"], 10, bins=2)
    block = np.column_stack([np.arange(12.0), np.r_[np.arange(5.0), np.nan, np.arange(6.0, 12.0)]])
    env.add(block)  # two rows more than announced (a run one step longer): kept in a last bin
    t, low, high = env.series()["x"]
    assert list(low[::2]) == [0.0, 6.0, 10.0] and list(high[1::2]) == [4.0, 9.0, 11.0]


def test_an_enveloped_series_is_drawn_as_bands_with_units():
    from conedea.report import plots

    rows = _rows(50_000)
    env = Envelope(["time", "radiator.p", "driver.V"], len(rows), bins=500)
    env.add(rows)
    fig = plots.timeseries(env.series(), "test")
    assert len(fig.axes) == 2 and all(ax.collections and not ax.lines for ax in fig.axes)
    assert "[Pa]" in fig.axes[1].get_ylabel() and "[V]" in fig.axes[0].get_ylabel()
    assert "smallest to the largest" in fig.axes[-1].get_xlabel()
    # the band covers every sample: its top over the first bin is the largest value there
    path = fig.axes[1].collections[0].get_paths()[0].vertices
    assert path[:, 1].max() == pytest.approx(rows[:, 1].max()) and path[:, 1].min() == pytest.approx(rows[:, 1].min())
