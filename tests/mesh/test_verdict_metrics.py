"""Verdict's element metrics (docs/spec.md §9.2): kernels vs the NumPy reference, both vs VTK.

VTK (``vtkMeshQuality``, VTK 9.7) is the oracle: the reference follows Verdict's
arithmetic operation by operation, so the two agree to rounding (acos and the cube root
may differ by an ulp between libraries and CPUs, hence tolerances, never bit equality).
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.kernels.metrics.verdict import DEFINED, METRICS, element_metrics
from hepsmooth.mesh.metrics import cell_metrics
from hepsmooth.testing import gmsh_meshes
from hepsmooth.testing.reference_verdict import REFERENCE, reference_metric
from hepsmooth.testing.vtk_oracle import vtk_element_quality, vtk_grid_quality

TYPES = ("tetra", "pyramid", "wedge", "hexahedron")
#: Regular unit cells in VTK node order.
IDEAL = {
    "tetra": [[0, 0, 0], [1, 0, 0], [0.5, 3**0.5 / 2, 0], [0.5, 3**0.5 / 6, (2 / 3) ** 0.5]],
    "pyramid": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0.5**0.5]],
    "wedge": [[0, 0, 0], [1, 0, 0], [0.5, 3**0.5 / 2, 0], [0, 0, 1], [1, 0, 1],
              [0.5, 3**0.5 / 2, 1]],
    "hexahedron": [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                   [0, 1, 1]],
}  # fmt: skip


def cells(cell_type: str, n: int = 3000, seed: int = 0, degenerate: bool = True) -> np.ndarray:
    """``(n, k, 3)``: the ideal cell scaled, moved and distorted (noise 0 to 1 edge: many
    inverted), and with ``degenerate`` some with coincident nodes, flat or of zero size."""
    rng = np.random.default_rng(seed)
    X = np.repeat(np.array(IDEAL[cell_type], float)[None], n, axis=0)
    amp = rng.choice([0.0, 0.05, 0.3, 1.0], size=n)
    X = X + amp[:, None, None] * rng.normal(size=X.shape)
    X = X * rng.uniform(0.01, 100, size=(n, 1, 1)) + 100 * rng.normal(size=(n, 1, 3))
    if degenerate:
        k = X.shape[1]
        for c in range(0, n, 5):
            i, j = rng.choice(k, 2, replace=False)
            X[c, j] = X[c, i]
        X[1::7, :, 2] = 0.0
        X[2::11] = X[2::11, :1]
        X[4::13] = np.round(X[4::13])
    return X


def assert_close(got, want, rtol):
    """Relative to ``max(|want|, 1)`` (absolute near 0); NaN where ``want`` is NaN."""
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    ok = ~np.isnan(want)
    err = np.abs(got[ok] - want[ok]) / np.maximum(np.abs(want[ok]), 1.0)
    assert err.max(initial=0.0) <= rtol, f"max relative difference {err.max():.3g}"


@pytest.mark.parametrize("cell_type", TYPES)
def test_kernels_equal_the_reference(cell_type):
    X = cells(cell_type, seed=1)
    k = X.shape[1]
    out = element_metrics(cell_type, X.reshape(-1, 3), np.arange(len(X) * k), METRICS)
    for g, m in enumerate(METRICS):
        assert_close(out[g], reference_metric(cell_type, m, X), 1e-13)
    undefined = [g for g, m in enumerate(METRICS) if m not in DEFINED[cell_type]]
    assert np.isnan(out[undefined]).all()
    assert set(REFERENCE[cell_type]) == DEFINED[cell_type]


@pytest.mark.parametrize("cell_type", TYPES)
def test_reference_and_kernels_equal_vtk(cell_type):
    X = cells(cell_type, seed=2)
    k = X.shape[1]
    names = sorted(DEFINED[cell_type])
    out = element_metrics(cell_type, X.reshape(-1, 3), np.arange(len(X) * k), names)
    for g, m in enumerate(names):
        want = vtk_element_quality(cell_type, X, m)
        assert_close(reference_metric(cell_type, m, X), want, 1e-12)
        assert_close(out[g], want, 1e-12)


@pytest.mark.parametrize("cell_type", TYPES)
def test_ideal_cells_have_ideal_values(cell_type):
    X = np.array(IDEAL[cell_type], float)[None]
    values = element_metrics(cell_type, X[0], np.arange(X.shape[1]), METRICS)[:, 0]
    got = dict(zip(METRICS, values, strict=True))
    for m in ("scaled-jacobian", "shape"):
        assert got[m] == pytest.approx(1.0, abs=1e-12), m
    if "equiangle-skew" in DEFINED[cell_type]:
        assert got["equiangle-skew"] == pytest.approx(0.0, abs=1e-7)


@pytest.mark.parametrize("cell_type", TYPES)
def test_float32_is_computed_in_float32(cell_type):
    X = cells(cell_type, n=2000, seed=3, degenerate=False)
    well = np.ones(len(X), dtype=bool)
    k = X.shape[1]
    # well-shaped cells only: float32 rounding is amplified on near-flat ones
    ref = {m: reference_metric(cell_type, m, X) for m in DEFINED[cell_type]}
    well &= ref["scaled-jacobian"] > 0.2
    P = (X - X[:, :1]).reshape(-1, 3)  # near the origin: float32 keeps the shape
    names = sorted(DEFINED[cell_type])
    out = element_metrics(cell_type, P.astype(np.float32), np.arange(len(X) * k), names)
    assert out.dtype == np.float32
    for g, m in enumerate(names):
        want = reference_metric(cell_type, m, X[well] - X[well][:, :1])
        assert_close(out[g][well], want, 1e-3)


def grid(mesh, cell_type):
    """VTK's grid of the mesh's ``cell_type`` cells on the mesh's own (shared) points."""
    import pyvista as pv

    from hepsmooth.io.vtk_types import vtk_id_of

    c = mesh.cells(cell_type)
    conn = np.hstack([np.full((len(c), 1), c.shape[1]), c]).ravel()
    types = np.full(len(c), vtk_id_of(cell_type), dtype=np.uint8)
    return pv.UnstructuredGrid(conn, types, mesh.points)


def _mesh_cases():
    return {
        "layered_hybrid_box": lambda: gmsh_meshes.layered_hybrid_box(),
        "honeycomb": lambda: hs.honeycomb(2, 2, 1, distort=0.3),
    }


@pytest.mark.parametrize("case", sorted(_mesh_cases()))
def test_mesh_metrics_equal_vtk_in_cell_order(case):
    mesh = _mesh_cases()[case]()
    got = cell_metrics(mesh, METRICS)
    measured = np.zeros(mesh.num_cells, dtype=bool)
    for t in TYPES:
        if t not in mesh.cell_types:
            continue
        ids = mesh.cell_indices(t)
        measured[ids] = True
        for name in METRICS:
            if name in DEFINED[t]:
                assert_close(got[name][ids], vtk_grid_quality(grid(mesh, t), t, name), 1e-12)
            else:
                assert np.isnan(got[name][ids]).all()
    for name in METRICS:  # heptahedra, surface cells: not Verdict's
        assert np.isnan(got[name][~measured]).all()
    assert measured.any()


def test_collapsed_cells_are_measured_as_what_they_are():
    """A hexahedron ``(0, 1, 2, 2, 4, 5, 6, 6)`` is the wedge ``(0, 1, 2, 4, 5, 6)``."""
    X = cells("wedge", n=50, seed=4, degenerate=False)
    points = X.reshape(-1, 3)
    w = np.arange(len(points)).reshape(-1, 6)
    hexes = w[:, [0, 1, 2, 2, 3, 4, 5, 5]]
    as_hex = hs.Mesh(points, [hs.CellBlock("hexahedron", hexes)])
    as_wedge = hs.Mesh(points, [hs.CellBlock("wedge", w)])
    a, b = cell_metrics(as_hex, METRICS), cell_metrics(as_wedge, METRICS)
    for name in METRICS:
        np.testing.assert_array_equal(a[name], b[name])
    assert not np.isnan(a["scaled-jacobian"]).any() and np.isnan(a["skew"]).all()


def test_results_do_not_depend_on_the_thread_count():
    import numba

    X = cells("hexahedron", n=1000, seed=5)
    P, c = X.reshape(-1, 3), np.arange(len(X) * 8)
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = element_metrics("hexahedron", P, c, METRICS)
    finally:
        numba.set_num_threads(previous)
    np.testing.assert_array_equal(element_metrics("hexahedron", P, c, METRICS), one)


def test_polyhedra_that_are_hexahedra_are_measured_as_hexahedra(tmp_path):
    # An OpenFOAM case stores every cell as a polyhedron: its hexahedra (recognised by the
    # smoother's recogniser) get the hexahedron's metrics, grouped under "hexahedron".
    from hepsmooth.mesh.summary import metric_types

    mesh = gmsh_meshes.hex_sphere(0.9)
    hs.write(tmp_path / "case" / "case.foam", mesh)
    case = hs.read(tmp_path / "case")
    assert all(b.type.startswith("polyhedron") for b in case.blocks if b.faces is not None)
    names = ["scaled-jacobian", "shape", "skew"]
    want = cell_metrics(mesh, names)
    got = cell_metrics(case, names)
    volume = metric_types(case)["hexahedron"]
    assert len(volume) == len(mesh.cells("hexahedron"))
    for n in names:
        np.testing.assert_allclose(np.sort(got[n][volume]), np.sort(want[n][~np.isnan(want[n])]),
                                   rtol=1e-12, atol=1e-14)  # fmt: skip
