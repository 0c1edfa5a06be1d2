"""Element batches larger than memory: the element API on ``dask.array`` chunks.

Every function takes an ``(N, k, 3)`` dask array (or anything :func:`as_batch` accepts)
chunked along ``N`` only and maps the in-memory function of :mod:`hepsmooth.elements`
over its chunks. Elements are independent, so the result equals the in-memory call bit
for bit, whatever the chunks. Arguments are checked when the graph is built (by the
in-memory function on an empty batch), not when it runs; a chunk with bad coordinates
fails with the element's index in the whole array.

Each chunk runs the numba kernels on ``threads`` numba threads (default 1): dask already
runs one task per worker thread, so a cluster with as many worker threads as cores is
not oversubscribed.
"""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path
from typing import Any

import dask.array as da
import numpy as np

import hepsmooth.elements as el

from ..elements.families import FAMILIES, family_keyword, node_range
from ..elements.results import Regularity
from ..elements.smoothing import DEFAULT_MAX_ITER, DEFAULT_TOL
from ..errors import InputError, InputTypeError, from_validation
from ..io import MeshFileError
from ..methods import DEFAULT_TRANSFORMATION, DEFAULT_UNTANGLE

#: Elements per chunk when the input has none of its own (~1.7 MB of float64 heptahedra).
DEFAULT_CHUNK = 1 << 13
_FIRST_AT = re.compile(r"\(first at element (\d+)\)")


@family_keyword
def as_batch(
    H: Any, chunk: int | None = None, name: str = "H", family: str = "pyramid"
) -> da.Array:
    """``H`` as an ``(N, k, 3)`` float dask array whose chunks never split an element.

    ``H``: a dask array, a NumPy array (a ``.npy`` memory map too), a zarr array, or the
    path of a ``.npy`` file or ``.zarr`` store (:func:`open_batch`). ``chunk``: elements per
    chunk (default: the input's own chunks, else ``DEFAULT_CHUNK``). Chunks across nodes
    or coordinates are merged (rechunked), since an element must stay in one chunk.
    """
    if isinstance(H, (str, os.PathLike)):
        return open_batch(H, chunk, family=family)
    if not isinstance(H, da.Array):
        if not hasattr(H, "shape") or not hasattr(H, "dtype"):
            H = np.asarray(H, dtype=np.float64)
        H = da.from_array(H, chunks=(chunk or DEFAULT_CHUNK, -1, -1))
    elif chunk is not None:
        H = H.rechunk({0: chunk})
    _check(H, name, family)
    if len(H.chunks[1]) > 1 or len(H.chunks[2]) > 1:
        H = H.rechunk({1: -1, 2: -1})
    return H


def _check(H: da.Array, name: str, family: str) -> None:
    if family not in FAMILIES:
        raise InputError(f"family must be one of {', '.join(map(repr, FAMILIES))}, got {family!r}")
    if H.dtype not in (np.float32, np.float64):
        raise InputTypeError(
            f"{name} must be a float32 or float64 array, got dtype {H.dtype}; convert it "
            f"first, e.g. {name}.astype(np.float64)"
        )
    lo, hi = node_range(family)
    if H.ndim != 3 or H.shape[2] != 3 or not lo <= H.shape[1] <= hi:
        raise InputError(
            f"{name} must have shape (N, k, 3) with {lo} <= k <= {hi} nodes per {family}, "
            f"got shape {H.shape}"
        )


def _offset(block_info: dict | None) -> int:
    """Index in the whole array of the chunk's first element."""
    if not block_info:
        return 0
    return int(block_info[0]["array-location"][0][0])


def _in_chunk(fn, threads: int):
    """``fn`` run on one chunk: numba limited to ``threads``, errors naming whole-array
    indices (the in-memory API names the element "first at element i" of its chunk)."""

    # No functools.wraps: dask passes ``block_info`` only when the signature it inspects
    # (which would then be ``fn``'s) asks for it.
    def run(block: np.ndarray, block_info: dict | None = None) -> Any:
        import numba

        previous = numba.get_num_threads()
        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
        try:
            return fn(np.ascontiguousarray(block))
        except ValueError as exc:
            if not from_validation(exc):
                raise  # a bug, not the chunk's coordinates: keep its traceback
            start = _offset(block_info)
            message = _FIRST_AT.sub(lambda m: f"(first at element {int(m[1]) + start})", str(exc))
            if message == str(exc) and start:
                message = f"{exc} (in the chunk starting at element {start})"
            raise InputError(message) from None
        finally:
            numba.set_num_threads(previous)

    return run


def _elementwise(H: da.Array, fn, threads: int) -> da.Array:
    """``fn (n, k, 3) -> (n, k, 3)`` over every chunk."""
    return H.map_blocks(_in_chunk(fn, threads), dtype=H.dtype, meta=np.empty((0, 0, 0), H.dtype))


def _per_element(H: da.Array, fn, threads: int, dtype, width: int | None = None) -> da.Array:
    """``fn (n, k, 3) -> (n,)`` (or ``(n, width)``) over every chunk."""
    if width is None:
        return H.map_blocks(_in_chunk(fn, threads), dtype=dtype, drop_axis=[1, 2],
                            meta=np.empty((0,), dtype))  # fmt: skip
    return H.map_blocks(_in_chunk(fn, threads), dtype=dtype, drop_axis=2,
                        chunks=(H.chunks[0], (width,)), meta=np.empty((0, 0), dtype))  # fmt: skip


def _validated(fn, H: da.Array, **kw) -> None:
    """Check ``kw`` now: the in-memory ``fn`` on an empty batch of ``H``'s shape and dtype."""
    fn(np.empty((0, *H.shape[1:]), dtype=H.dtype), **kw)


@family_keyword
def transform(
    H: Any,
    method: str = DEFAULT_TRANSFORMATION,
    sigma: float | None = None,
    orientation: str = "consistent",
    scaling: str = "sqrt",
    family: str = "pyramid",
    threads: int = 1,
) -> da.Array:
    """:func:`hepsmooth.transform` on every chunk: one step of a transformation, lazily.

    Returns a dask array like ``H`` (compute it, or store it with :func:`save_batch`).
    """
    H = as_batch(H, family=family)
    kw = dict(method=method, sigma=sigma, orientation=orientation, scaling=scaling, family=family)
    _validated(el.transform, H, **kw)
    return _elementwise(H, functools.partial(el.transform, **kw), threads)


@family_keyword
def smooth(
    H: Any,
    method: str = DEFAULT_TRANSFORMATION,
    sigma: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    tol: float = DEFAULT_TOL,
    normalize: bool = True,
    relaxation: float = 1.0,
    orientation: str = "consistent",
    scaling: str = "sqrt",
    family: str = "pyramid",
    threads: int = 1,
    untangle: str = DEFAULT_UNTANGLE,
) -> da.Array:
    """:func:`hepsmooth.smooth` on every chunk (each element is iterated on its own, so the
    chunks need no communication)."""
    H = as_batch(H, family=family)
    kw = dict(method=method, sigma=sigma, max_iter=max_iter, tol=tol, normalize=normalize)
    kw.update(relaxation=relaxation, orientation=orientation, scaling=scaling, family=family)
    kw.update(untangle=untangle)
    _validated(el.smooth, H, **kw)
    return _elementwise(H, functools.partial(el.smooth, **kw), threads)


@family_keyword
def energy(
    H: Any, center: str = "centroid", family: str = "pyramid", threads: int = 1
) -> da.Array:
    """:func:`hepsmooth.energy` per element, ``(N,)`` (``center``: ``"centroid"`` or
    ``"diagonals"``)."""
    H = as_batch(H, family=family)
    _validated(el.energy, H, center=center, family=family)
    fn = functools.partial(el.energy, center=center, family=family)
    return _per_element(H, fn, threads, H.dtype)


@family_keyword
def mean_ratio(
    H: Any, center: str = "centroid", family: str = "pyramid", threads: int = 1
) -> da.Array:
    """:func:`hepsmooth.mean_ratio` per element, ``(N,)``."""
    H = as_batch(H, family=family)
    _validated(el.mean_ratio, H, center=center, family=family)
    fn = functools.partial(el.mean_ratio, center=center, family=family)
    return _per_element(H, fn, threads, H.dtype)


@family_keyword
def valid(H: Any, family: str = "pyramid", threads: int = 1) -> da.Array:
    """:func:`hepsmooth.valid` per element, ``(N,)`` bool."""
    H = as_batch(H, family=family)
    return _per_element(H, functools.partial(el.valid, family=family), threads, np.bool_)


def _regularity_columns(X: np.ndarray, family: str) -> np.ndarray:
    return np.stack(el.regularity(X, family=family), axis=1)


@family_keyword
def regularity(H: Any, family: str = "pyramid", threads: int = 1) -> Regularity:
    """:func:`hepsmooth.regularity`: a :class:`Regularity` of six ``(N,)`` float64 dask arrays
    (one pass over the batch computes all six)."""
    H = as_batch(H, family=family)
    fn = functools.partial(_regularity_columns, family=family)
    table = _per_element(H, fn, threads, np.float64, width=len(Regularity._fields))
    return Regularity(*(table[:, j] for j in range(len(Regularity._fields))))


# --- batches on disk: .npy memory maps and zarr stores --------------------------------------


@family_keyword
def open_batch(path: str | os.PathLike, chunk: int | None = None, family: str = "pyramid"):
    """A batch on disk as a dask array, read lazily: a ``.npy`` file (memory-mapped) or a
    ``.zarr`` store (its own chunks along ``N`` unless ``chunk`` is given)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such batch: {path}")
    npy = path.suffix.lower() == ".npy"
    if not npy and not (path.suffix.lower() == ".zarr" or path.is_dir()):
        raise InputError(f"{path}: a batch on disk is a .npy file or a .zarr store")
    try:  # NumPy's and zarr's readers raise ValueError, KeyError, ... for a corrupt file
        X = np.load(path, mmap_mode="r", allow_pickle=False) if npy else da.from_zarr(str(path))
    except (ValueError, KeyError, TypeError, EOFError) as exc:
        raise MeshFileError(f"cannot read {path}: not a valid batch ({exc})") from exc
    if not npy:
        return as_batch(X, chunk, name=str(path), family=family)
    _check(X, str(path), family)  # before chunking, which needs its three axes
    return as_batch(da.from_array(X, chunks=(chunk or DEFAULT_CHUNK, -1, -1)), name=str(path),
                    family=family)  # fmt: skip


class _NpyTarget:
    """A ``.npy`` file as a ``da.store`` target that each worker opens itself (a memory map
    does not travel between processes)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __setitem__(self, key, value) -> None:
        out = np.load(self.path, mmap_mode="r+", allow_pickle=False)
        out[key] = value
        out.flush()
        del out


def save_batch(X: da.Array, path: str | os.PathLike, client=None, progress: bool = False) -> None:
    """Write ``X`` to a ``.npy`` file or a ``.zarr`` store, chunk by chunk.

    Written under a temporary name beside ``path`` and renamed into place only when every
    chunk is in, so a failed run leaves no partial output. ``client``: a
    ``distributed.Client`` to run on (default: Dask's local threads); ``progress``: Dask's
    progress bar on stderr.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot write {path}: no such directory {path.parent}")
    tmp = path.with_name(f".{path.name}.partial")
    if path.suffix.lower() == ".npy":
        np.lib.format.open_memmap(tmp, mode="w+", dtype=X.dtype, shape=X.shape).flush()
        job = da.store(X, _NpyTarget(tmp), lock=False, compute=False)
    elif path.suffix.lower() == ".zarr":
        job = X.to_zarr(str(tmp), overwrite=True, compute=False)
    else:
        raise InputError(f"cannot write {path}: a batch on disk is a .npy file or a .zarr store")
    try:
        run_job(job, client, progress)
    except BaseException:
        _remove(tmp)  # run_job returns only once no task can still write
        raise
    if path.is_dir():
        import shutil

        shutil.rmtree(path)
    os.replace(tmp, path)


def run_job(job, client, progress: bool) -> None:
    """Compute ``job``; on failure, return only after every task that could still write has
    stopped (a thread pool of our own, shut down; a cluster's tasks cancelled)."""
    import contextlib
    import sys

    if client is not None:
        future = client.compute(job)
        try:
            if progress:
                from distributed import progress as bar

                with contextlib.redirect_stdout(sys.stderr):
                    bar(future)
            future.result()
        except BaseException:
            client.cancel(future)
            _wait_idle(client)
            raise
        return
    from concurrent.futures import ThreadPoolExecutor

    from dask.diagnostics import ProgressBar

    bar = ProgressBar(out=sys.stderr, dt=1.0) if progress else contextlib.nullcontext()
    # Two threads per core: while one waits for the disk the other computes (measured: a
    # 10^7-element zarr-to-zarr transform took 3.0 s with 4 threads, 3.8-5.5 s with 2).
    with ThreadPoolExecutor(2 * (os.cpu_count() or 1)) as pool, bar:  # exit waits for the pool
        job.compute(scheduler="threads", pool=pool)


def _wait_idle(client, timeout: float = 30.0) -> None:
    """Wait until the cluster runs no task (after a cancel, running tasks still finish)."""
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end and any(client.processing().values()):
        time.sleep(0.05)


def _remove(tmp: Path) -> None:
    if tmp.is_dir():
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    else:
        tmp.unlink(missing_ok=True)
