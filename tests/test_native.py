"""The pointer tables of compiled steps (conedea_plant.native): a cfunc called through its C address
finds the arrays of the table, reads and writes them in place, and a bad array is refused."""

import ctypes

import numpy as np
import pytest
from numba import cfunc

from conedea_plant.native import STEP_SIGNATURE, TAKEN, PointerTable, entry, table_of


@cfunc(STEP_SIGNATURE)
def _accumulate(t, h, ctx):
    tab = table_of(ctx)
    f, i = entry(tab, 0, np.float64), entry(tab, 1, np.int64)
    if h <= 0.0:
        return 1  # not done: nothing written
    for j in range(f.shape[0]):
        f[j] += t * h * (j + 1)
    i[i.shape[0] - 1] += 1
    return TAKEN


CALL = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_void_p)(_accumulate.address)


def test_compiled_step_reads_and_writes_the_tables_arrays():
    f, i = np.zeros(3), np.zeros(4, np.int64)
    table = PointerTable([f, i])
    assert table.table.tolist() == [2, f.ctypes.data, 3, i.ctypes.data, 4]
    assert CALL(2.0, 0.5, table.address) == TAKEN
    assert CALL(1.0, 0.25, table.address) == TAKEN
    np.testing.assert_array_equal(f, [1.25, 2.5, 3.75])
    assert i.tolist() == [0, 0, 0, 2]
    assert CALL(1.0, -1.0, table.address) == 1  # refused: nothing changed
    np.testing.assert_array_equal(f, [1.25, 2.5, 3.75])


@pytest.mark.parametrize("bad", [np.zeros((2, 2)), np.zeros(4)[::2], np.zeros(3, np.float32), [1.0, 2.0]])
def test_only_flat_contiguous_float_or_integer_arrays(bad):
    with pytest.raises(TypeError, match="one-dimensional C-contiguous"):
        PointerTable([bad])


@cfunc(STEP_SIGNATURE)
def _raises(t, h, ctx):
    f = entry(table_of(ctx), 0, np.float64)
    f.reshape((2, 2))  # a size-3 array: numba raises ValueError
    f[0] = 1.0
    return TAKEN


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_compiled_step_that_raises_is_not_taken():
    """numba prints the exception of a cfunc and returns 0, so TAKEN (the FMI front's test for a step
    taken) must not be 0: the call then goes to the slave's Python, which refuses it with the message."""
    f = np.zeros(3)
    table = PointerTable([f])
    call = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_void_p)(_raises.address)
    assert TAKEN != 0
    assert call(0.0, 1.0, table.address) == 0
    assert f.tolist() == [0.0, 0.0, 0.0]
