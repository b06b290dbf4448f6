"""The pointer tables of compiled steps (conedea_plant.native): a cfunc called through its C address
finds the arrays of the table, reads and writes them in place, and a bad array is refused."""

import ctypes

import numpy as np
import pytest
from numba import cfunc

from conedea_plant.native import STEP_SIGNATURE, PointerTable, entry, table_of


@cfunc(STEP_SIGNATURE)
def _accumulate(t, h, ctx):
    tab = table_of(ctx)
    f, i = entry(tab, 0, np.float64), entry(tab, 1, np.int64)
    if h <= 0.0:
        return 1  # not done: nothing written
    for j in range(f.shape[0]):
        f[j] += t * h * (j + 1)
    i[i.shape[0] - 1] += 1
    return 0


CALL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_void_p)(_accumulate.address)


def test_compiled_step_reads_and_writes_the_tables_arrays():
    f, i = np.zeros(3), np.zeros(4, np.int64)
    table = PointerTable([f, i])
    assert table.table.tolist() == [2, f.ctypes.data, 3, i.ctypes.data, 4]
    assert CALL(2.0, 0.5, table.address) == 0
    assert CALL(1.0, 0.25, table.address) == 0
    np.testing.assert_array_equal(f, [1.25, 2.5, 3.75])
    assert i.tolist() == [0, 0, 0, 2]
    assert CALL(1.0, -1.0, table.address) == 1  # refused: nothing changed
    np.testing.assert_array_equal(f, [1.25, 2.5, 3.75])


@pytest.mark.parametrize("bad", [np.zeros((2, 2)), np.zeros(4)[::2], np.zeros(3, np.float32), [1.0, 2.0]])
def test_only_flat_contiguous_float_or_integer_arrays(bad):
    with pytest.raises(TypeError, match="one-dimensional C-contiguous"):
        PointerTable([bad])
