"""Compilation options shared by every kernel, and unique cache names for factory kernels.

Every kernel module imports this one, so it also installs the hook that raises LLVM's
alias-check limits (:data:`ALIAS_CHECKS`) when numba first compiles a hepsmooth kernel.
"""

from __future__ import annotations

from numba.core import event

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


#: Run-time pointer-overlap checks LLVM may emit to vectorize one loop: both
#: ``--runtime-memory-check-threshold`` (LLVM's default 8) and
#: ``--vectorize-memory-check-threshold`` (default 128). A GETMe tet pass of the block
#: layout (``kernels.blocks``) reads 12 rows and updates 12: 288 checks, and with the
#: defaults its loops stay scalar (``benchmarks/simd.py``: the decomposition GETMe kernels
#: and the mesh GETMe pass lose 111 of their packed instructions).
ALIAS_CHECKS = 1024

_alias_checks_set = False


def raise_alias_checks() -> None:
    """Set LLVM's alias-check limits to :data:`ALIAS_CHECKS` for this process, once.

    LLVM's options are process-wide and cannot be read back, so this is done lazily: by
    the compile hook below, before numba compiles the first hepsmooth kernel of the
    process (a cache miss). A process that loads every kernel from numba's cache, or
    imports the kernels without running them, leaves LLVM's options alone.
    """
    global _alias_checks_set
    if _alias_checks_set:
        return
    import llvmlite.binding as llvm

    llvm.set_option("hepsmooth", f"--runtime-memory-check-threshold={ALIAS_CHECKS}")
    llvm.set_option("hepsmooth", f"--vectorize-memory-check-threshold={ALIAS_CHECKS}")
    _alias_checks_set = True


class _CompileHook(event.Listener):
    """numba's ``numba:compile`` event starts before a dispatcher compiles (never when it
    loads from its cache): a hepsmooth kernel's first compile raises the limits first."""

    def on_start(self, ev) -> None:
        if _alias_checks_set:
            return
        fn = getattr(ev.data.get("dispatcher"), "py_func", None)
        if getattr(fn, "__module__", "").startswith("hepsmooth."):
            raise_alias_checks()

    def on_end(self, ev) -> None:
        pass


event.register("numba:compile", _CompileHook())
