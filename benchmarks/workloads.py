"""Shared benchmark workloads: test elements, kernel warm-up, NumPy baselines.

Used by the pytest-benchmark suite (``benchmarks/conftest.py`` and the
``test_bench_*.py`` modules) and by the stand-alone scripts
(``element_ratios.py``, ``compare.py`` and its sections), so that every
measurement of the project runs the same inputs and the same baselines.
"""

from __future__ import annotations

import contextlib
import math
import platform
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
import numpy as np

import hepsmooth as hs
from hepsmooth.elements.smoothing import DEFAULT_MAX_ITER, DEFAULT_TOL
from hepsmooth.methods import DECOMPOSITION_SIGMA, TRANSFORMATIONS
from hepsmooth.testing import reference as ref
from hepsmooth.testing.samples import noisy_pyramids

#: Element transformation methods, in the order the benchmarks report them.
#: The transformations, in the method table's order.
METHODS = TRANSFORMATIONS
#: σ of every benchmarked transformation (the paper's value; time does not depend on it).
BENCH_SIGMA = 0.1
#: Node noise (standard deviation, in units of the circumradius) of the test elements.
NOISE = 0.2
SEED = 0
#: Smoothing parameters: the library defaults of ``hs.smooth``.
SMOOTH_SIGMA = DECOMPOSITION_SIGMA
SMOOTH_TOL = DEFAULT_TOL
SMOOTH_MAX_ITER = DEFAULT_MAX_ITER


def distorted_heptahedra(
    n_elements: int, dtype=np.float64, noise: float = NOISE, seed: int = SEED
) -> np.ndarray:
    """``(N, 7, 3)`` regular hexagonal pyramids plus node noise (``samples.noisy_pyramids``)."""
    return noisy_pyramids(n_elements, noise=noise, seed=seed, dtype=dtype)


def preallocated_like(X: np.ndarray) -> np.ndarray:
    """An output array like ``X`` whose pages are already mapped (first touch done)."""
    out = np.empty_like(X)
    np.copyto(out, X)
    return out


@contextlib.contextmanager
def numba_threads(k: int) -> Iterator[None]:
    """Run the block with ``numba.set_num_threads(k)``; restore the previous count."""
    previous = numba.get_num_threads()
    numba.set_num_threads(k)
    try:
        yield
    finally:
        numba.set_num_threads(previous)


def available_threads(wanted=(1, 2)) -> list[int]:
    """The thread counts of ``wanted`` that numba can use on this machine."""
    return [k for k in wanted if k <= numba.config.NUMBA_NUM_THREADS]


def warm_up(dtype=np.float64) -> str:
    """Compile (or load from numba's cache) every benchmarked kernel for ``dtype``.

    Returns ``numba.threading_layer()``, which is only known after a parallel call.
    """
    X = distorted_heptahedra(16, dtype)
    out = np.empty_like(X)
    for method in METHODS:
        hs.transform(X, method, sigma=BENCH_SIGMA)
        hs.transform(X, method, sigma=BENCH_SIGMA, out=out)
    hs.energy(X)
    hs.mean_ratio(X)
    hs.regularity(X)
    hs.smooth(X, max_iter=3)
    return numba.threading_layer()


def reference_transform(method: str) -> Callable[[np.ndarray], np.ndarray]:
    """The NumPy reference of ``hs.transform(X, method, sigma=BENCH_SIGMA)``."""
    return lambda X: ref.transform(X, method, BENCH_SIGMA)


#: NumPy references of the quality measures, by public function name.
REFERENCE_QUALITY: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "energy": ref.energy,
    "mean_ratio": ref.mean_ratio,
    "regularity": ref.regularity,
}


def _done(X: np.ndarray, tol: float) -> np.ndarray:
    """``smooth``'s termination test: all regularity measures < tol, positive volume."""
    return (ref.regularity(X).max(axis=1) < tol) & (ref.volume(X) > 0.0)


def numpy_smooth(
    H: np.ndarray,
    sigma: float = SMOOTH_SIGMA,
    tol: float = SMOOTH_TOL,
    max_iter: int = SMOOTH_MAX_ITER,
) -> tuple[np.ndarray, np.ndarray]:
    """Straightforward NumPy version of ``hs.smooth(H, "decomposition", sigma, max_iter, tol)``.

    The same loop as the library's: each iteration applies the reference
    ``smooth_step`` (decomposition GETMe, normalize) to the still-active elements
    only, then freezes those that pass the termination test.
    Returns ``(result in float64, iterations per element)``.
    """
    X = np.array(H, dtype=np.float64)
    iterations = np.zeros(X.shape[0], dtype=np.int64)
    active = np.flatnonzero(~_done(X, tol))
    for it in range(1, max_iter + 1):
        if active.size == 0:
            break
        Y = ref.smooth_step(X[active], "decomposition", sigma)
        X[active] = Y
        iterations[active] = it
        active = active[~_done(Y, tol)]
    return X, iterations


#: Distortion (fraction of the edge) of the benchmark honeycombs: like the shipped sample.
MESH_DISTORT = 0.3


def honeycomb_of(cells: int, distort: float = MESH_DISTORT) -> hs.Mesh:
    """A distorted honeycomb (4 layers, 7 cells per prism) with about ``cells`` cells."""
    side = max(1, round(math.sqrt(cells / (7 * 4))))
    return hs.honeycomb(side, side, 4, distort=distort, seed=1)


def free_nodes(mesh: hs.Mesh) -> np.ndarray:
    """``(P,)`` bool: the nodes ``smooth_mesh`` moves by default (all but the boundary)."""
    free = np.ones(mesh.num_points, dtype=bool)
    free[mesh.boundary_nodes()] = False
    return free


def vtk_read(path: Path):
    """VTK's own XML reader: a ``vtkUnstructuredGrid`` of the file.

    A new reader each call: a reused one skips ``Update()`` when nothing changed.
    """
    import vtk

    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def vtk_write(grid, path: Path) -> None:
    """VTK's own XML writer, zlib level 1 (hepsmooth's level; VTK's default 5 is ~3x slower)."""
    import vtk

    writer = vtk.vtkXMLUnstructuredGridWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(grid)
    writer.SetCompressorTypeToZLib()
    writer.SetCompressionLevel(1)
    writer.Write()


def power_of_ten(n: int) -> str:
    """``"10^6"`` for 1000000, else the plain number."""
    e = len(str(n)) - 1
    return f"10^{e}" if n == 10**e else str(n)


def tag(benchmark, name: str, X: np.ndarray, threads: int | None = None):
    """Put ``benchmark`` in group ``"<name> N=<N> <dtype>"`` and record its input.

    Kernels and their baselines on the same input share a group; the thread
    count (``None`` for single-threaded NumPy baselines) goes to ``extra_info``.
    """
    benchmark.group = f"{name} N={power_of_ten(X.shape[0])} {X.dtype.name}"
    benchmark.extra_info.update(n=X.shape[0], dtype=X.dtype.name, threads=threads, bytes=X.nbytes)
    return benchmark


def cpu_model() -> str:
    """``model name`` of the first CPU in /proc/cpuinfo (platform string elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
