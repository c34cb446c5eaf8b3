"""Read-only arrays for the core's frozen dataclasses.

A frozen dataclass stops rebinding a field but not writing into an array it
holds; a model shared by the node's callbacks must not change under them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numba import types
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic


def read_only(value):
    """`value` with every writable array in it (also inside tuples and named tuples) replaced by a
    read-only copy, so that not even the code that built it can change it afterwards; arrays that
    are read-only already are kept as they are (no copy of the shared, cached tables), and so is a
    tuple that holds no writable array."""
    if isinstance(value, np.ndarray):
        if not value.flags.writeable:
            return value
        copy = value.copy(order="K")
        copy.setflags(write=False)
        return copy
    if isinstance(value, tuple):
        items = [read_only(v) for v in value]
        if all(new is old for new, old in zip(items, value)):
            return value
        return value._make(items) if hasattr(value, "_make") else tuple(items)
    return value


@intrinsic
def as_read_only(typingctx, array):
    """`array` itself, typed read-only in a kernel: returned to Python it arrives as a NumPy array that is
    not writeable (Numba boxes an array of a read-only type so), with no `setflags` call afterwards
    (0.2 us each, five of them at every identification)."""
    if not isinstance(array, types.Array):
        return None
    result = array.copy(readonly=True)

    def codegen(context, builder, signature, args):
        return impl_ret_borrowed(context, builder, result, args[0])

    return result(array), codegen


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _field_names(cls: type) -> tuple[str, ...]:
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
    return names


def freeze_fields(instance) -> None:
    """Make every array field of a frozen dataclass read-only; call from `__post_init__`.  A field
    that is read-only already stays as it is (it runs on every model an orientation change builds)."""
    fields = instance.__dict__  # what object.__setattr__ would write, without its cost per field
    for name in _field_names(type(instance)):
        value = fields[name]
        if isinstance(value, (np.ndarray, tuple)):
            frozen = read_only(value)
            if frozen is not value:
                fields[name] = frozen


def frozen_of_read_only(cls, **fields):
    """What `cls(**fields)` gives, for a frozen dataclass whose `__post_init__` only freezes, when the
    caller made every array in `fields` read-only itself: the instance without the dataclass' writes and
    checks per field (3 us, a sixth of an identification at every orientation).  Names are not checked
    (that costs a third of the call): each caller names every field, and a missing one fails on reading
    it (`test_frozen` reads every field of a built model)."""
    instance = object.__new__(cls)
    instance.__dict__.update(fields)
    return instance


def restore_frozen(self, state: dict) -> None:
    """`__setstate__` of the frozen dataclasses: pickle restores the fields without `__post_init__`, and
    arrays come back writable; a model built in a worker process must arrive as read-only (and so with the
    same kernel signatures, compiled by the warm-up) as one built here."""
    self.__dict__.update({key: read_only(value) for key, value in state.items()})  # cached properties too
