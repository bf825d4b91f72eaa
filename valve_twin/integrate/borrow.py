"""Borrowed array views: arrays that compiled code passes without reference counting.

Pure module (numba's extension API, no compilation at import). numba reference-counts
every array it passes to a function it does not inline: the callee increments the
count of each array argument on entry and decrements it on exit, each an atomic
instruction (~20 cycles). The valve's integration loop calls its stepper, the
stepper's right-hand side (seven times per explicit step) and the error norm with the
parameter vector, the flow spec, the state and the work arrays: about 60 atomic
operations per attempt, each pair leaving the count as it was. Under `perf`, about half
the compiled code's samples in the full-stroke chatter cell landed in them.

`borrowed(value)` returns a view of an array that shares its data, shape and strides
but has no memory-info pointer, like the arrays `numba.carray` makes over foreign
memory: numba's increments and decrements of it test that pointer and do nothing. A
tuple is borrowed element by element; numbers, booleans and functions pass through.

The view does not keep its array alive. Borrow only what outlives every use of the
view, in practice a compiled function's own arguments (its caller holds them for the
call), and never store a view in a container or return it to Python.
"""

from __future__ import annotations

from numba import types
from numba.core.errors import TypingError
from numba.core.registry import cpu_target
from numba.extending import intrinsic, overload


def _check_borrowable(ty):
    """Raise TypingError for a type that `borrowed` cannot make reference-free."""
    if isinstance(ty, types.Array):
        return
    if isinstance(ty, types.BaseTuple):
        for member in ty.types:
            _check_borrowable(member)
        return
    if cpu_target.target_context.data_model_manager[ty].contains_nrt_meminfo():
        raise TypingError(f'borrowed() takes arrays, tuples of them and unmanaged values, '
                          f'not {ty}')


def _borrow_value(context, builder, ty, value):
    """The borrowed counterpart of one value of numba type ty (see `borrowed`)."""
    if isinstance(ty, types.Array):
        src = context.make_array(ty)(context, builder, value=value)
        view = context.make_array(ty)(context, builder)
        context.populate_array(view, data=src.data, shape=src.shape, strides=src.strides,
                               itemsize=src.itemsize, meminfo=None, parent=None)
        return view._getvalue()
    if isinstance(ty, types.BaseTuple):
        members = [_borrow_value(context, builder, member, builder.extract_value(value, i))
                   for i, member in enumerate(ty.types)]
        return context.make_tuple(builder, ty, members)
    return value


def borrowed(value):
    """A view of array `value` (or of each array in a tuple) that numba does not
    reference-count; same type, data, shape and strides (module docstring). Called from
    Python (a driver run on Python callables), the value itself."""
    return value


@intrinsic
def _borrowed_view(typingctx, value):
    _check_borrowable(value)

    def codegen(context, builder, signature, args):
        return _borrow_value(context, builder, value, args[0])

    return value(value), codegen


@overload(borrowed)
def _borrowed_compiled(value):
    _check_borrowable(value)
    return lambda value: _borrowed_view(value)
