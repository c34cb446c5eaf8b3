"""A kernel's compiled entry point for fixed argument types: calls without Numba's type dispatch.

On every call Numba's dispatcher types each argument to pick the compiled version; for a
tuple of arrays (a robot's or a model's tables) that costs 1 to 3 us, a tenth of a distance
query or of an identification.  A caller that always passes arguments of the same types (the
tables it built, arrays it allocates itself) resolves the entry point once and calls it
directly.  The entry point does not check the types it is given: such a caller must make sure
of them (writable or read-only, layout, dimensions) before each call.
"""

from __future__ import annotations

from typing import Any, Callable


def entry_point(kernel, *args) -> Callable[..., Any]:
    """The compiled entry point of Numba `kernel` for the types of `args`, as its dispatcher would
    pick it for them (loaded from the cache or compiled now if need be; not called)."""
    return kernel.compile(tuple(kernel.typeof_pyval(a) for a in args))
