"""pytest-benchmark configuration of the hepsmooth benchmark suite.

Run ``python -m pytest benchmarks`` (all benchmarks, default sizes) or
``python -m pytest benchmarks --bench-smoke`` (every benchmark once on tiny
inputs, for CI). A plain ``pytest`` from the repository root does not collect
this directory (``testpaths = ["tests", "tools"]``).

Parametrization, shared by every ``test_bench_*.py`` module:

* ``case``: an element batch (session scoped, one alive at a time), over the
  sizes N (``--bench-sizes``, ``--bench-large``) and dtypes float32/float64;
* ``smooth_case``: the smoothing workload, the sizes N up to ``SMOOTH_MAX`` (all
  of them with ``--bench-large``), over the dtypes;
* ``mesh_case`` (``test_bench_mesh.py``): a distorted honeycomb of about N cells
  and its VTU file, over the same sizes N (meshes are float64);
* ``threads``: numba thread count 1 and 2 (those this machine has).

Benchmarks of one kernel on one input share a pytest-benchmark group with their
baselines (``np.copyto`` of the input, the NumPy reference), so that
``--benchmark-group-by=group`` tables show the ratios directly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
import workloads

DEFAULT_SIZES = (10**3, 10**4, 10**5, 10**6)
LARGE_SIZES = (10**7,)
SMOKE_SIZES = (64,)
#: Largest N of the smoothing benchmark by default (~70 iterations: ~100x a transform;
#: 10^6 elements take ~20 s a call).
SMOOTH_MAX = 10**5
#: Largest N of the NumPy smoothing loop (~0.5 ms per element).
NUMPY_SMOOTH_MAX = 10**4
DTYPES = (np.float32, np.float64)
#: NumPy references are slow (µs per element) and need ~5 kB per element of temporaries.
DEFAULT_REFERENCE_MAX = 10**5


@dataclass
class Case:
    """One benchmark input: elements ``X`` and a preallocated (page-mapped) ``out``."""

    X: np.ndarray
    out: np.ndarray = field(repr=False)

    @property
    def n(self) -> int:
        return self.X.shape[0]

    @property
    def dtype(self) -> str:
        return self.X.dtype.name


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("hepsmooth-bench", "hepsmooth benchmarks")
    group.addoption(
        "--bench-large",
        action="store_true",
        help="also run N = 10^7 (float64: 1.7 GB input + 1.7 GB out + 1.7 GB result)",
    )
    group.addoption(
        "--bench-smoke",
        action="store_true",
        help="tiny inputs, every benchmark run once (implies --benchmark-disable); for CI",
    )
    group.addoption(
        "--bench-sizes",
        default=None,
        help="comma-separated element counts N, replacing the defaults (e.g. 1000,100000)",
    )
    group.addoption(
        "--bench-reference-max",
        type=int,
        default=DEFAULT_REFERENCE_MAX,
        help=f"largest N for the NumPy reference baselines (default {DEFAULT_REFERENCE_MAX})",
    )


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("--bench-smoke", default=False):
        config.option.benchmark_disable = True


def sizes(config: pytest.Config) -> tuple[int, ...]:
    """Element counts N of the ``case`` fixture for this run."""
    if config.getoption("--bench-smoke"):
        return SMOKE_SIZES
    if config.getoption("--bench-sizes"):
        return tuple(int(float(s)) for s in config.getoption("--bench-sizes").split(","))
    return DEFAULT_SIZES + (LARGE_SIZES if config.getoption("--bench-large") else ())


def smooth_sizes(config: pytest.Config) -> tuple[int, ...]:
    """Element counts of the ``smooth_case`` fixture for this run."""
    ns = sizes(config)
    if config.getoption("--bench-smoke") or config.getoption("--bench-large"):
        return ns
    return tuple(n for n in ns if n <= SMOOTH_MAX) or (min(ns),)


def reference_max(config: pytest.Config) -> int:
    """Largest N on which NumPy reference baselines run."""
    if config.getoption("--bench-smoke"):
        return max(SMOKE_SIZES)
    return config.getoption("--bench-reference-max")


def _case_params(ns: tuple[int, ...]) -> tuple[list[tuple[int, type]], list[str]]:
    params = [(n, dt) for n in ns for dt in DTYPES]
    return params, [f"{workloads.power_of_ten(n)}-{np.dtype(dt).name}" for n, dt in params]


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Parametrize ``case``/``smooth_case`` (session scope) and ``threads``."""
    config = metafunc.config
    for name, ns in (("case", sizes(config)), ("smooth_case", smooth_sizes(config))):
        if name in metafunc.fixturenames:
            params, ids = _case_params(ns)
            metafunc.parametrize(name, params, ids=ids, indirect=True, scope="session")
    if "mesh_case" in metafunc.fixturenames:
        ns = sizes(config)
        ids = [f"{workloads.power_of_ten(n)}cells" for n in ns]
        metafunc.parametrize("mesh_case", ns, ids=ids, indirect=True, scope="session")
    if "threads" in metafunc.fixturenames:
        ks = workloads.available_threads()
        metafunc.parametrize("threads", ks, ids=[f"t{k}" for k in ks], indirect=True)


def _make_case(request: pytest.FixtureRequest) -> Case:
    n, dtype = request.param
    workloads.warm_up(dtype)
    X = workloads.distorted_heptahedra(n, dtype)
    return Case(X, workloads.preallocated_like(X))


@pytest.fixture(scope="session")
def case(request: pytest.FixtureRequest) -> Case:
    """Distorted heptahedra of one (N, dtype); the kernels are compiled for the dtype."""
    return _make_case(request)


@pytest.fixture(scope="session")
def smooth_case(request: pytest.FixtureRequest) -> Case:
    """The smoothing workload: distorted heptahedra of one (N, dtype)."""
    return _make_case(request)


@pytest.fixture
def threads(request: pytest.FixtureRequest):
    """numba thread count for the test (restored afterwards)."""
    with workloads.numba_threads(request.param):
        yield request.param


@pytest.fixture
def reference_limit(request: pytest.FixtureRequest) -> int:
    """Largest N for NumPy reference baselines (``--bench-reference-max``)."""
    return reference_max(request.config)
