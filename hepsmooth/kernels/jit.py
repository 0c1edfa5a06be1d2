"""Compilation options shared by every kernel, and unique cache names for factory kernels.

Every kernel module imports this one before it defines a kernel, so it also chooses the
CPU target, keys numba's cache by all kernel sources and seeds it with the shipped kernels
(:mod:`.bundle`), installs the hook that raises LLVM's alias-check limits
(:data:`ALIAS_CHECKS`) when numba first compiles a hepsmooth kernel, and imports numba's
``numba.np.arraymath`` without its SciPy BLAS probe (:func:`defer_blas_probe`).
"""

from __future__ import annotations

import sys
import warnings

from . import bundle

#: The CPU the kernels are compiled for: ``bundle.PORTABLE_CPU`` or ``"host"``.
TARGET = bundle.select_target()

from numba.core import event  # noqa: E402  (after the target: numba reads it from os.environ)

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


class _BlasProbe:
    """Stands for ``numba.np.arraymath._HAVE_BLAS`` (a bool numba sets at import by
    importing SciPy's ``cython_blas``): the same probe, run the first time numba asks
    (when it types ``np.correlate`` or ``np.convolve``), then remembered."""

    def __init__(self, probe) -> None:
        self._probe = probe
        self._have: bool | None = None

    def __bool__(self) -> bool:
        if self._have is None:
            self._have = bool(self._probe())
        return self._have

    def __repr__(self) -> str:
        return f"<BLAS probe: {'not run yet' if self._have is None else self._have}>"


def defer_blas_probe() -> None:
    """Import ``numba.np.arraymath`` with its BLAS probe deferred to the probe's first use.

    numba imports ``arraymath`` the first time any jitted function is dispatched (also one
    loaded from the cache), and ``arraymath`` probes for a BLAS by importing SciPy's
    ``cython_blas``: all of ``scipy.linalg``, 0.1-0.4 s of a warm-cache ``hepsmooth smooth``
    (docs/decisions.md, "First call from the kernel cache"). No hepsmooth kernel uses numba's
    BLAS or LAPACK (``np.dot``, ``np.linalg``, ``@`` on arrays: none in nopython code), so
    the probe is left to the first code that needs it, in this process, with the same
    answer. Does nothing when ``arraymath`` (or SciPy's BLAS) is already imported. Written
    against numba 0.68 (``ensure_blas``, ``_check_blas``, ``_HAVE_BLAS``): were those names
    to change, the worst case is a "no BLAS" answer that stays, with which numba's own
    ``np.correlate``/``np.convolve`` use a plain loop (same results); an ``arraymath``
    that fails to import without its BLAS is left for numba to import as before.
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg.cython_blas" in sys.modules:
        return
    try:
        from numba.np import linalg

        ensure_blas = linalg.ensure_blas
    except (ImportError, AttributeError):
        return

    def not_yet() -> None:
        raise ImportError("numba's BLAS probe is deferred to its first use (hepsmooth)")

    # Only for the import below: no thread can type BLAS code before arraymath is imported
    # (numba imports it with the other registries before it types anything).
    linalg.ensure_blas = not_yet
    try:
        from numba.np import arraymath
    except ImportError:  # a numba that needs the BLAS at import: numba imports it later
        return
    finally:
        linalg.ensure_blas = ensure_blas
    if getattr(arraymath, "ensure_blas", None) is not_yet:  # its ``from linalg import``
        arraymath.ensure_blas = ensure_blas
    if getattr(arraymath, "_HAVE_BLAS", None) is False and hasattr(arraymath, "_check_blas"):
        arraymath._HAVE_BLAS = _BlasProbe(arraymath._check_blas)


defer_blas_probe()


def seed_shipped_kernels() -> int:
    """:func:`bundle.seed_cache` for :data:`TARGET`; a failure only warns (the kernels are
    then compiled, as without the shipped ones)."""
    try:
        return bundle.seed_cache(TARGET)
    except Exception as exc:  # an optimisation only: it must never stop the import
        warnings.warn(
            f"hepsmooth: the shipped compiled kernels could not be used ({exc}); "
            "compiling them instead",
            RuntimeWarning,
            stacklevel=2,
        )
        return 0


bundle.install_tree_stamps()  # before the modules that import this one define kernels
seed_shipped_kernels()
