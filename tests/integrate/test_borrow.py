"""Borrowed views (`integrate/borrow.py`): the same memory, no memory-info pointer."""

import numba
import numpy as np
import pytest
from numba import types
from numba.core import cgutils
from numba.core.errors import TypingError
from numba.extending import intrinsic, register_jitable

from valve_twin.integrate.borrow import borrowed


@intrinsic
def _has_meminfo(typingctx, arr):
    """Whether numba reference-counts this array (its memory-info pointer is not null)."""
    def codegen(context, builder, signature, args):
        ary = context.make_array(arr)(context, builder, value=args[0])
        return cgutils.is_not_null(builder, ary.meminfo)
    return types.boolean(arr), codegen


@register_jitable
def _fill(a, value):
    """A call numba does not inline: its array argument is passed with reference counting."""
    for i in range(a.size):
        a.flat[i] = value


@numba.njit
def _managed_and_borrowed(a):
    return _has_meminfo(a), _has_meminfo(borrowed(a))


@numba.njit
def _write_through_views(vector, matrix, counters):
    v, (m, c, scale) = borrowed((vector, (matrix, counters, 2.5)))
    _fill(v, scale)
    _fill(m, -1.0)
    c[1] = 7
    return v.shape == vector.shape and m.strides == matrix.strides


def test_a_borrowed_view_has_no_memory_info_pointer_where_its_array_has_one():
    assert _managed_and_borrowed(np.zeros(3)) == (True, False)


def test_borrowed_views_write_into_their_arrays_through_calls_and_nested_tuples():
    vector, matrix, counters = np.zeros(4), np.zeros((2, 3)), np.zeros(3, dtype=np.int64)
    assert _write_through_views(vector, matrix, counters)
    np.testing.assert_array_equal(vector, 2.5)
    np.testing.assert_array_equal(matrix, -1.0)
    np.testing.assert_array_equal(counters, [0, 7, 0])


def test_a_reference_counted_value_that_is_not_an_array_is_refused():
    @numba.njit
    def borrow_a_list():
        return len(borrowed([1.0, 2.0]))

    with pytest.raises(TypingError, match=r'borrowed\(\) takes arrays'):
        borrow_a_list()


def test_called_from_python_it_returns_the_value_itself():
    value = (np.zeros(2), 3.0)
    assert borrowed(value) is value
