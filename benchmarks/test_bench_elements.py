"""Benchmarks of the element kernels: transforms, quality measures, smoothing.

Every kernel runs with 1 and 2 numba threads; its group (one per kernel and
input) also holds the baselines: ``np.copyto`` of the input into a preallocated
array (the memory-bandwidth floor), ``np.copy`` for allocating transforms, and
the NumPy reference implementation (``hepsmooth.testing.reference``, up to
``--bench-reference-max`` elements).
"""

from __future__ import annotations

import numpy as np
import pytest
import workloads
from conftest import NUMPY_SMOOTH_MAX
from workloads import BENCH_SIGMA, METHODS, REFERENCE_QUALITY, tag

import hepsmooth as hs

QUALITY = {"energy": hs.energy, "mean_ratio": hs.mean_ratio, "regularity": hs.regularity}
OUT_GROUPS = [f"transform-out[{m}]" for m in METHODS]
ALLOC_GROUPS = [f"transform[{m}]" for m in METHODS]
#: NumPy reference of each group's kernel.
REFERENCES = {
    **{g: workloads.reference_transform(m) for g, m in zip(ALLOC_GROUPS, METHODS, strict=True)},
    **REFERENCE_QUALITY,
}
#: Rounds of the (slow: ~10 s on 10^4 elements) NumPy smoothing loop.
NUMPY_SMOOTH_ROUNDS = 3


# -- kernels ------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_transform_out(benchmark, case, threads, method):
    """``transform`` into a preallocated ``out``."""
    tag(benchmark, f"transform-out[{method}]", case.X, threads)
    benchmark(hs.transform, case.X, method, sigma=BENCH_SIGMA, out=case.out)


@pytest.mark.parametrize("method", METHODS)
def test_transform(benchmark, case, threads, method):
    """``transform`` allocating its result."""
    tag(benchmark, f"transform[{method}]", case.X, threads)
    benchmark(hs.transform, case.X, method, sigma=BENCH_SIGMA)


@pytest.mark.parametrize("name", QUALITY)
def test_quality(benchmark, case, threads, name):
    """``energy``, ``mean_ratio``, ``regularity``."""
    tag(benchmark, name, case.X, threads)
    benchmark(QUALITY[name], case.X)


def test_smooth(benchmark, smooth_case, threads):
    """``smooth`` with the library defaults (decomposition GETMe, σ = 2, tol 1e-6)."""
    tag(benchmark, "smooth", smooth_case.X, threads)
    benchmark(hs.smooth, smooth_case.X)


# -- baselines ----------------------------------------------------------------------------


@pytest.mark.parametrize("group", [*OUT_GROUPS, *ALLOC_GROUPS, *QUALITY])
def test_copyto_baseline(benchmark, case, group):
    """``np.copyto(out, X)``: reading the input and writing an array of its size."""
    tag(benchmark, group, case.X)
    benchmark(np.copyto, case.out, case.X)


@pytest.mark.parametrize("group", ALLOC_GROUPS)
def test_copy_baseline(benchmark, case, group):
    """``np.copy(X)``: the floor of a transform that allocates its result."""
    tag(benchmark, group, case.X)
    benchmark(np.copy, case.X)


@pytest.mark.parametrize("group", REFERENCES)
def test_numpy_reference(benchmark, case, group, reference_limit):
    """The plain NumPy reference implementation of the group's kernel."""
    if case.n > reference_limit:
        pytest.skip(f"N > --bench-reference-max={reference_limit}")
    tag(benchmark, group, case.X)
    benchmark(REFERENCES[group], case.X)


def test_smooth_copyto_baseline(benchmark, smooth_case):
    """``np.copyto`` of the smoothing input (what one pass over it costs at least)."""
    tag(benchmark, "smooth", smooth_case.X)
    benchmark(np.copyto, smooth_case.out, smooth_case.X)


def test_smooth_numpy_loop(benchmark, smooth_case):
    """The same smoothing loop in plain NumPy (``workloads.numpy_smooth``)."""
    if smooth_case.n > NUMPY_SMOOTH_MAX:
        pytest.skip(f"N > {NUMPY_SMOOTH_MAX} (the NumPy loop takes ~0.5 ms per element)")
    tag(benchmark, "smooth", smooth_case.X)
    benchmark.pedantic(
        workloads.numpy_smooth, args=(smooth_case.X,), rounds=NUMPY_SMOOTH_ROUNDS, iterations=1
    )
