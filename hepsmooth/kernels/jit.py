"""Compilation options shared by every kernel, and unique cache names for factory kernels."""

from __future__ import annotations

#: No fastmath: the restricted set {nsz, arcp, contract, afn} was measured not to
#: speed these kernels up (within noise), and exact IEEE arithmetic keeps results
#: reproducible across machines.
JIT = {"cache": True, "nogil": True, "error_model": "numpy"}
PJIT = dict(JIT, parallel=True)
#: Small per-lane formulas: always inlined by LLVM. Its cost model leaves a call to a
#: function as large as ``tet_mean_ratio`` in the loop, and a loop with a call stays
#: scalar (``kernels.blocks``); inlined, it vectorizes.
IJIT = dict(JIT, forceinline=True)


def named(fn, name: str):
    """Give a factory-made kernel a unique name before jitting it.

    Numba's cache keys kernels by name: factory closures that share a name can
    load each other's compiled code, and closures that capture a jitted
    function are recompiled in every process. So factories capture only
    numbers and call module-level functions, and each kernel gets its own name.
    """
    fn.__name__ = name
    fn.__qualname__ = name
    return fn
