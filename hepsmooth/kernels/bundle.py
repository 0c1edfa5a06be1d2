"""Portable compiled kernels: one CPU target for every x86-64 machine with AVX2, and the
kernels of the README's main job shipped compiled for it (docs/decisions.md, "The cold
start: shipped kernels").

numba compiles for the host CPU and keys its cache by that CPU's name and features
(``magic_tuple``), so a cache made on one machine loads on no other. Compiled instead for
the portable target :data:`PORTABLE_CPU` (x86-64-v3: AVX2, FMA, BMI2; Intel since 2013,
AMD since 2015), the same object code loads on every machine that has those features,
and the package can ship it: :func:`seed_cache` copies the shipped entries into numba's
cache where numba itself would look for them, so the first run loads instead of compiling
(about 30 s on 2 cores). Measured on an AMD EPYC (AVX2): the sample's output is
bit-identical for both targets and the GETMe mesh iteration equally fast.
:func:`install_tree_stamps` keys numba's cache of every kernel by all kernel sources.

All three happen when :mod:`hepsmooth.kernels.jit` is imported (every kernel module
imports it before it defines a kernel). ``HEPSMOOTH_KERNEL_TARGET=host`` keeps numba's own
choice (the host CPU, no shipped kernels), and so does the default once ``hepsmooth
warmup`` has compiled every kernel for the host (:func:`host_marker`);
``HEPSMOOTH_KERNEL_BUNDLE=0`` leaves the shipped kernels unused; a ``NUMBA_CPU_NAME`` set
by the user is always kept. The target is
process-wide (numba has one CPU code generator): numba code of the caller's own compiled
in the same process after this is compiled for it too.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import lzma
import os
import pickle
import platform
import sys
import tarfile
from pathlib import Path

#: The portable target: LLVM's name of the x86-64 microarchitecture level 3, with its
#: own features (``NUMBA_CPU_FEATURES`` empty).
PORTABLE_CPU = "x86-64-v3"
#: The host features that x86-64-v3 needs, level 2's with them (LLVM's names; a virtual
#: machine may hide some of them).
PORTABLE_FEATURES = (
    "cx16", "sahf", "popcnt", "sse3", "ssse3", "sse4.1", "sse4.2",
    "avx", "avx2", "bmi", "bmi2", "f16c", "fma", "lzcnt", "movbe", "xsave",
)  # fmt: skip
#: Environment variable choosing the target: ``auto`` (default: the host where
#: ``hepsmooth warmup`` compiled for it, :func:`host_marker`; else portable), ``portable``
#: or ``host``.
TARGET_ENV = "HEPSMOOTH_KERNEL_TARGET"
TARGETS = ("auto", "portable", "host")
#: Environment variable that, set to ``0``, leaves the shipped kernels unused (numba
#: compiles as without them: how the cold compile is measured, and how they are built).
SEED_ENV = "HEPSMOOTH_KERNEL_BUNDLE"

KERNELS = Path(__file__).resolve().parent
#: Where the shipped kernels live: ``manifest.json`` and the cache files as ``.tar.xz``.
BUNDLE = KERNELS / "_bundle"
ARCHIVE = "kernels.tar.xz"
MANIFEST = "manifest.json"


def source_digest(root: Path = KERNELS) -> str:
    """SHA-256 over every kernel source file (relative path and bytes), hex.

    The shipped kernels are used only when this equals the manifest's: numba checks a
    cached kernel against its own file only, not the files of the functions it inlined.
    This module is left out (it compiles nothing).
    """
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        if path.resolve() == Path(__file__).resolve():
            continue
        h.update(path.relative_to(root).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


@functools.cache
def kernel_digest() -> str:
    """:func:`source_digest` of the installed kernels, computed once per process."""
    return source_digest()


def python_tag() -> str:
    """The Python part of numba's cache file names (``py311``)."""
    return f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"


def _host_has_portable_features() -> bool:
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        import llvmlite.binding as ll

        features = ll.get_host_cpu_features()
    except (ImportError, RuntimeError, OSError):
        return False
    return all(features.get(f, False) for f in PORTABLE_FEATURES)


def _codegen_started() -> bool:
    """Whether numba's CPU code generator exists already (its CPU is fixed then)."""
    registry = sys.modules.get("numba.core.registry")
    target = getattr(registry, "cpu_target", None)
    return target is not None and "_toplevel_target_context" in vars(target)


def requested_target() -> str:
    """``HEPSMOOTH_KERNEL_TARGET`` (:data:`TARGETS`; unset or unknown: ``auto``)."""
    value = os.environ.get(TARGET_ENV, "auto").strip().lower()
    return value if value in TARGETS else "auto"


def select_target() -> str:
    """Make numba compile for :data:`PORTABLE_CPU` where that can be done and is wanted;
    return the target in use (``PORTABLE_CPU`` or ``"host"``).

    Kept ``"host"``: ``HEPSMOOTH_KERNEL_TARGET=host``; by default (``auto``) also where
    ``hepsmooth warmup`` compiled every kernel for this host (:func:`host_marker`); and
    always with a ``NUMBA_CPU_NAME`` of the user's, a CPU without x86-64-v3's features, or
    numba's code generator already made (the caller compiled numba code before importing
    the kernels).
    """
    requested = requested_target()
    if requested == "host":
        return "host"
    if os.environ.get("NUMBA_CPU_NAME") == PORTABLE_CPU:
        return PORTABLE_CPU if os.environ.get("NUMBA_CPU_FEATURES") == "" else "host"
    if "NUMBA_CPU_NAME" in os.environ or _codegen_started():
        return "host"
    if not _host_has_portable_features():
        return "host"
    if requested == "auto" and (marker := host_marker()) is not None and marker.exists():
        return "host"
    # numba re-reads its configuration from the environment before each compilation, so
    # the environment is set too (and Dask workers and other child processes inherit it).
    os.environ["NUMBA_CPU_NAME"] = PORTABLE_CPU
    os.environ["NUMBA_CPU_FEATURES"] = ""
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CPU_NAME, config.CPU_FEATURES = PORTABLE_CPU, ""
    return PORTABLE_CPU


def host_marker() -> Path | None:
    """The file ``hepsmooth warmup`` leaves in numba's cache of the kernels once it has
    compiled them all for this host; named by the host's CPU name and features, numba,
    Python and :func:`kernel_digest`, so another machine sharing the cache folder, an
    upgrade or a kernel change does not see it. ``None`` where numba can write no cache.
    The host-tuned kernels are faster on some CPUs (the element kernels by up to 1.4x on
    an AMD Zen 5: docs/decisions.md, "The cold start: shipped kernels").
    """
    import llvmlite.binding as ll
    import numba

    locator = _locator(KERNELS / "jit.py")
    if locator is None:
        return None
    key = "|".join((ll.get_host_cpu_name(), ll.get_host_cpu_features().flatten(),
                    numba.__version__, python_tag(), kernel_digest()))  # fmt: skip
    digest = hashlib.sha256(key.encode()).hexdigest()[:20]
    return Path(locator.get_cache_path()) / f"hepsmooth-host-kernels-{digest}"


def mark_host_kernels() -> Path | None:
    """Write :func:`host_marker` (after every kernel was compiled for the host); nothing
    with a ``NUMBA_CPU_NAME`` set (numba then compiled for that CPU, not the host's)."""
    if "NUMBA_CPU_NAME" in os.environ:
        return None
    path = host_marker()
    if path is not None:
        _write_atomically(path, b"compiled by hepsmooth warmup for this host\n")
    return path


def _is_kernel_file(py_file: str) -> bool:
    path = os.path.realpath(py_file)
    return path.startswith(str(KERNELS) + os.sep) and path != os.path.realpath(__file__)


def _tree_stamped(base: type, digest: str) -> type:
    """numba's locator ``base`` for the kernel files only, its stamp paired with
    ``digest``."""

    class Locator(base):
        def get_source_stamp(self):
            return (super().get_source_stamp(), digest)

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _is_kernel_file(py_file):
                return None
            return super().from_function(py_func, py_file)

    Locator.__name__ = Locator.__qualname__ = f"KernelTree{base.__name__}"
    Locator.hepsmooth_digest = digest
    return Locator


def install_tree_stamps() -> bool:
    """Key numba's cache of every kernel by all kernel sources, not by its own file only.

    numba keeps a cached function while its own file is unchanged, though it inlines code
    of other files (``geometry.py``, ``blocks.py``): after such a file changed (an edit, an
    upgrade), callers kept loading the old code. Each of numba's file-backed locators gets a
    twin in front of it, for the files of this package, whose stamp is numba's own paired
    with :func:`source_digest`: any kernel source changed, every kernel is compiled again.
    Returns whether the twins are in place (not with ``NUMBA_CACHE_LOCATOR_CLASSES``, the
    user's own choice of locators).
    """
    from numba.core import caching, config

    if config.CACHE_LOCATOR_CLASSES:
        return False
    impl = caching.CacheImpl
    if any(hasattr(c, "hepsmooth_digest") for c in impl._locator_classes):
        return True
    digest = kernel_digest()
    mixin = caching._SourceFileBackedLocatorMixin
    twins = [_tree_stamped(c, digest) for c in impl._locator_classes if issubclass(c, mixin)]
    impl._locator_classes = [*twins, *impl._locator_classes]
    return True


def read_manifest(bundle: Path = BUNDLE) -> dict | None:
    try:
        return json.loads((bundle / MANIFEST).read_text())
    except (OSError, ValueError):
        return None


def bundle_usable(manifest: dict | None, target: str) -> bool:
    """Whether the shipped kernels can load in this process: same target, Python, numba
    and kernel sources as when they were compiled."""
    import numba

    return (
        manifest is not None
        and target == manifest.get("cpu")
        and manifest.get("python") == python_tag()
        and manifest.get("numba") == numba.__version__
        and manifest.get("sources") == kernel_digest()
    )


def _locator(source: Path):
    """The locator numba gives the functions of ``source`` (its cache folder:
    ``NUMBA_CACHE_DIR``, the ``__pycache__`` beside it or the user-wide cache; its stamp),
    or ``None`` where numba can write no cache."""
    from numba.core import caching

    namespace: dict = {}
    exec(compile("def f():\n    pass\n", str(source), "exec"), namespace)
    try:
        return caching.CompileResultCacheImpl(namespace["f"]).locator
    except RuntimeError:  # no locator can write anywhere: numba will not cache either
        return None


def _index_fresh(path: Path, stamp) -> bool:
    """Whether numba would use the index ``path``: this numba's version, ``stamp``."""
    import numba

    try:
        with open(path, "rb") as f:
            version = pickle.load(f)
            if version != numba.__version__:
                return False
            return pickle.loads(f.read())[0] == stamp
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError,
            IndexError, TypeError, ValueError):  # fmt: skip
        return False


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def seed_cache(target: str, bundle: Path = BUNDLE) -> int:
    """Copy the shipped kernels into numba's cache where they are missing; return how many
    functions were seeded.

    A function is seeded when numba has no usable index for it (none, another numba's, or
    an older source's); an index of its own (kernels compiled here) is left alone. Data
    files are written before the index that names them, each by an atomic rename, so a
    process running at the same time reads either the old entry or the whole new one.
    Nothing happens unless :func:`bundle_usable`.
    """
    if os.environ.get(SEED_ENV, "1").strip() == "0":
        return 0
    manifest = read_manifest(bundle)
    if not bundle_usable(manifest, target):
        return 0
    todo = []
    for rel, functions in manifest["functions"].items():
        locator = _locator(KERNELS / rel)
        if locator is None:
            continue
        folder, stamp = Path(locator.get_cache_path()), locator.get_source_stamp()
        for index, data in functions.items():
            if not _index_fresh(folder / index, stamp):
                todo.append((Path(rel).parent, folder, index, data))
    if not todo:
        return 0
    # Decompressed at once: reading members of an .xz tar out of order decompresses it
    # again from the start for each one (1.5 s instead of 0.05 s for this bundle).
    archive = io.BytesIO(lzma.decompress((bundle / ARCHIVE).read_bytes()))
    with tarfile.open(fileobj=archive) as tar:
        for parent, folder, index, data in todo:
            for name in (*data, index):
                blob = tar.extractfile((parent / name).as_posix())
                _write_atomically(folder / name, blob.read())
    return len(todo)
