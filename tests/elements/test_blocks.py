"""The block layout of the element kernels (docs/simd.md): block edges, sizes, precision.

The kernels work on blocks of ``kernels.blocks.BLOCK`` elements; these tests check that
an element's result does not depend on where it falls in a block, that the largest and
smallest element families go through the rows, that float32 is computed in float32 to
float32 accuracy, and the vectorizable cube roots against NumPy's.
"""

import os

import mpmath
import numpy as np
import pytest
from numba import njit

import hepsmooth as hs
from hepsmooth.kernels.blocks import BLOCK
from hepsmooth.kernels.floatmath import acos, cbrt32, cbrt64
from hepsmooth.methods import TRANSFORMATIONS
from hepsmooth.testing import reference as ref
from hepsmooth.testing.samples import noisy_pyramids

from ..helpers import close

#: Batch sizes around the block edges.
SIZES = (1, BLOCK - 1, BLOCK, BLOCK + 1, 3 * BLOCK + 5)


@pytest.mark.parametrize("method", TRANSFORMATIONS)
def test_transform_of_a_batch_equals_each_element_alone(method):
    """Every lane of every block (and the short last block) computes its own element."""
    X = noisy_pyramids(3 * BLOCK + 5, seed=11)
    whole = hs.transform(X, method)
    alone = np.stack([hs.transform(x, method) for x in X[:: BLOCK // 4]])
    np.testing.assert_array_equal(whole[:: BLOCK // 4], alone)


@pytest.mark.parametrize("n_elements", SIZES)
def test_quality_at_every_block_size(n_elements):
    X = noisy_pyramids(n_elements, seed=12)
    close(hs.mean_ratio(X), ref.mean_ratio(X), rtol=1e-12, atol=1e-12)
    close(hs.energy(X), ref.energy(X), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(hs.valid(X), ref.valid(X))


@pytest.mark.parametrize("n", [3, 64])
def test_smallest_and_largest_pyramids_through_the_rows(n):
    """n = 3 (no virtual node: the tet is its own decomposition) and n = 64 (65 nodes,
    198 rows per block)."""
    X = noisy_pyramids(BLOCK + 3, n=n, noise=0.01, seed=13)
    close(hs.mean_ratio(X), ref.mean_ratio(X), rtol=1e-12, atol=1e-12)
    close(hs.transform(X), ref.decomposition_transform(X, 2.0), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method", ["decomposition", "face-normal", "apex-centroid"])
def test_float32_is_computed_to_float32_accuracy(method):
    """float32 arithmetic: results within a few float32 ulp of the float64 ones."""
    X = noisy_pyramids(500, seed=14)
    Y32 = hs.transform(X.astype(np.float32), method)
    assert Y32.dtype == np.float32
    close(Y32, hs.transform(X, method), rtol=0, atol=2e-6)
    q32 = hs.mean_ratio(X.astype(np.float32))
    assert q32.dtype == np.float32
    close(q32, hs.mean_ratio(X), rtol=0, atol=2e-6)


@njit(cache=True)
def _roots(x, out64, out32):
    for i in range(x.shape[0]):
        out64[i] = cbrt64(x[i])
        out32[i] = cbrt32(np.float32(x[i]))


def _ulps(got, want):
    return np.abs(got.astype(np.float64) - want) / np.spacing(want.astype(got.dtype))


def _correctly_rounded_cbrt(x: np.ndarray) -> np.ndarray:
    """The cube roots of ``x`` rounded once to float64 from 113-bit arithmetic (mpmath): a
    CPU-independent oracle (NumPy's ``cbrt`` takes another SIMD path on AVX2 than on AVX-512
    CPUs and is up to 3 ulp off on the former)."""
    with mpmath.workprec(113):
        return np.array([float(mpmath.cbrt(mpmath.mpf(float(v)))) for v in x])


def test_cube_roots_within_one_ulp_of_the_correctly_rounded_value():
    rng = np.random.default_rng(15)
    x = np.concatenate([10.0 ** rng.uniform(-44, 38, 20_000), rng.uniform(0, 10, 10_000)])
    r64, r32 = np.empty_like(x), np.empty(x.shape, np.float32)
    _roots(x, r64, r32)
    want = _correctly_rounded_cbrt(x)
    assert _ulps(r64, want).max() <= 1.0
    x32 = x.astype(np.float32)
    ok = x32 > 0
    want32 = _correctly_rounded_cbrt(x32[ok].astype(np.float64)).astype(np.float32)
    assert _ulps(r32[ok], want32).max() <= 1.0


def test_cube_roots_of_perfect_cubes_are_exact():
    n = np.arange(1, 2000, dtype=np.float64)
    r64, r32 = np.empty_like(n), np.empty(n.shape, np.float32)
    _roots(n**3, r64, r32)
    np.testing.assert_array_equal(r64, n)
    small = n <= 256  # n^3 exact in float32
    np.testing.assert_array_equal(r32[small], n[small].astype(np.float32))


def test_cube_roots_of_zero_negative_and_extreme_values():
    x = np.array([0.0, -1.0, 5e-324, 1e-310, 1e300, 27.0, np.inf, np.nan])
    r64, r32 = np.empty_like(x), np.empty(x.shape, np.float32)
    _roots(x, r64, r32)
    assert r64[0] == 0 and r64[1] == 0 and r64[5] == 3.0
    assert _ulps(r64[2:5], _correctly_rounded_cbrt(x[2:5])).max() <= 1.0
    assert r32[0] == 0 and r32[1] == 0 and r32[5] == 3.0
    assert np.isinf(r32[4]) and np.isinf(r32[6]) and np.isinf(r64[6])  # 1e300: inf in float32
    assert np.isnan(r32[7]) and np.isnan(r64[7])


def test_huge_float32_elements_give_nan_not_a_silent_zero_move():
    """|n|^2 overflows float32 for edges ~1e9 long: the transform says so with NaN."""
    X = (noisy_pyramids(2, seed=16) * 1e10).astype(np.float32)
    assert np.isnan(hs.transform(X, "decomposition")).all(axis=(1, 2)).any()
    assert np.isfinite(hs.transform(X.astype(np.float64), "decomposition")).all()


def test_llvm_alias_limits_are_raised_by_a_compile_not_by_an_import(tmp_path):
    """``jit.ALIAS_CHECKS`` is set when numba compiles a hepsmooth kernel, not when the
    kernels are imported, not for another library's kernel, not on a cache load."""
    import subprocess
    import sys

    script = (
        "from numba import njit\n"
        "import hepsmooth.kernels.mesh.sequential, hepsmooth.kernels.jit as j\n"
        "assert not j._alias_checks_set\n"
        "njit(lambda x: x + 1)(1)\n"
        "assert not j._alias_checks_set\n"
        "from hepsmooth.kernels.mesh.sequential import heap_build\n"
        "import numpy as np\n"
        "heap_build(np.empty(3, np.int64), np.empty(3, np.int64), np.ones(3))\n"
        "print(j._alias_checks_set)\n"
    )
    # the shipped kernels left out: the first run must compile (kernels.bundle)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "HEPSMOOTH_KERNEL_BUNDLE": "0"}
    runs = [subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, check=True).stdout.strip() for _ in range(2)]  # fmt: skip
    assert runs == ["True", "False"]  # compiled, then loaded from the cache


def test_numba_s_blas_probe_waits_for_the_code_that_needs_it(tmp_path):
    """``jit.defer_blas_probe``: running a hepsmooth kernel (compiled, then from the cache)
    imports no ``scipy.linalg``; numba's BLAS-backed code still works afterwards, and the
    deferred probe answers what numba's own probe answers."""
    import subprocess
    import sys

    script = (
        "import sys\n"
        "import numpy as np\n"
        "from hepsmooth.kernels.mesh.sequential import heap_build\n"
        "heap_build(np.empty(3, np.int64), np.empty(3, np.int64), np.ones(3))\n"
        "print('scipy.linalg' in sys.modules)\n"
        "from numba import njit\n"
        "from numba.np import arraymath\n"
        "x = np.arange(4.0)\n"
        "print(njit(lambda a, b: np.correlate(a, b))(x, x)[0] == x @ x,\n"
        "      bool(arraymath._HAVE_BLAS) == arraymath._check_blas(),\n"
        "      njit(lambda a, b: np.dot(a, b))(x, x) == x @ x)\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                           text=True, check=True).stdout.split() for _ in range(2)]  # fmt: skip
    assert runs == [["False", "True", "True", "True"]] * 2


@njit(cache=True)
def _arccos(x, out64, out32):
    for i in range(x.shape[0]):
        out64[i] = acos(x[i])
        out32[i] = acos(np.float32(x[i]))


def test_acos_within_one_ulp_of_the_correctly_rounded_value():
    """``floatmath.acos`` (fdlibm's algorithm, branch-free) against mpmath, at the ends of
    its three ranges too; NaN outside [-1, 1]."""
    rng = np.random.default_rng(16)
    edges = [-1.0, 1.0, 0.0, -0.0, 0.5, -0.5, np.nextafter(0.5, 0), np.nextafter(-0.5, 0)]
    near = 1 - 10.0 ** rng.uniform(-16, -1, 2000)
    x = np.concatenate([rng.uniform(-1, 1, 5000), near, -near, edges, 1e-300 * rng.random(10)])
    r64, r32 = np.empty_like(x), np.empty(x.shape, np.float32)
    _arccos(x, r64, r32)
    with mpmath.workprec(113):
        want = np.array([float(mpmath.acos(mpmath.mpf(float(v)))) for v in x])
        x32 = x.astype(np.float32)
        want32 = np.array([float(mpmath.acos(mpmath.mpf(float(v)))) for v in x32])
    assert _ulps(r64[want > 0], want[want > 0]).max() <= 1.0
    assert r64[x == 1.0].tolist() == [0.0]
    ok = want32 > 0
    assert _ulps(r32[ok], want32[ok].astype(np.float32)).max() <= 1.0
    bad = np.array([1.0000000000000002, -1.0000000000000002, 2.0, np.nan])
    r64, r32 = np.empty_like(bad), np.empty(bad.shape, np.float32)
    _arccos(bad, r64, r32)
    assert np.isnan(r64).all() and np.isnan(r32[2:]).all()  # float32(1 + 2^-52) is 1
