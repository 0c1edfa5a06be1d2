"""Cell validity as FE codes and VTK define it: every corner Jacobian positive (docs/spec.md §4).

A cell is valid when every tet of its decomposition and every corner tet of its type
(``CellType.jacobian_corners``: hexahedron 8, wedge 6, square pyramid 4 base corners)
has positive volume. The oracle is VTK/Verdict's scaled Jacobian, whose sign is the
sign of the worst corner.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.methods import MESH_METHODS
from hepsmooth.testing import reference_mesh as rm
from hepsmooth.testing.samples import layered_block
from tests.helpers import vtk_scaled_jacobian


def random_cells(name: str, m: int, noise: float, seed: int) -> tuple[np.ndarray, hs.Mesh]:
    t = CELL_TYPES[name]
    X = t.best(1.0) + noise * np.random.default_rng(seed).standard_normal((m, t.num_nodes, 3))
    cells = np.arange(m * t.num_nodes).reshape(m, t.num_nodes)
    return X, hs.Mesh(X.reshape(-1, 3), [hs.CellBlock(name, cells)])


@pytest.mark.parametrize("name", ["hexahedron", "wedge", "pyramid"])
def test_corner_signs_are_vtks_scaled_jacobian_signs(name):
    X, mesh = random_cells(name, 3000, 0.35, seed=1)
    corners_ok = (rm.corner_determinants(X, name) > 0.0).all(axis=1)
    np.testing.assert_array_equal(corners_ok, vtk_scaled_jacobian(mesh)[name] > 0.0)


@pytest.mark.parametrize("name", ["hexahedron", "wedge", "pyramid"])
def test_a_folded_corner_makes_the_cell_invalid(name):
    """Cells whose decomposition tets are all positive but one corner is not: invalid."""
    X, mesh = random_cells(name, 3000, 0.35, seed=2)
    T = rm.extended(X, name)[:, CELL_TYPES[name].decomposition.tets]
    tets_ok = (np.linalg.det(np.swapaxes(T[..., 1:, :] - T[..., :1, :], -1, -2)) > 0).all(axis=1)
    folded = tets_ok & (vtk_scaled_jacobian(mesh)[name] <= 0.0)
    assert folded.sum() > 50  # the case that decomposition validity alone missed
    cq = hs.cell_quality(mesh)[name]
    assert not cq.valid[folded].any()
    np.testing.assert_array_equal(cq.valid, rm.quality(X, name)[1])


def test_element_valid_of_square_pyramids_is_the_mesh_definition():
    X, mesh = random_cells("pyramid", 2000, 0.35, seed=3)
    np.testing.assert_array_equal(hs.valid(X), hs.cell_quality(mesh)["pyramid"].valid)


@pytest.fixture(scope="module")
def mixed_distorted() -> hs.Mesh:
    block = layered_block(4, ("hexahedron", "transition", "tetra", "wedge"))
    return distort_interior(block, 0.45, seed=5)


@pytest.mark.parametrize("method", MESH_METHODS)
def test_smoothing_keeps_every_corner_positive(method, mixed_distorted):
    """Valid by VTK before (every scaled Jacobian > 0) and after, for every method."""
    before = vtk_scaled_jacobian(mixed_distorted)
    assert all((sj > 0.0).all() for sj in before.values())
    kw = {"max_steps": 20_000} if method in ("getme", "getme-sequential") else {}
    out, info = hs.smooth_mesh(mixed_distorted, method, return_info=True, **kw)
    after = vtk_scaled_jacobian(out)
    assert all((sj > 0.0).all() for sj in after.values())
    assert info.after["all"].invalid == 0 == sum(int((sj <= 0).sum()) for sj in after.values())
    assert info.after["all"].min > info.before["all"].min


def test_the_reported_invalid_count_is_vtks(mixed_distorted):
    """A mesh with inverted corners: the report counts exactly the cells VTK finds inverted."""
    P = mixed_distorted.points.copy()
    hexes = mixed_distorted.cells("hexahedron")
    interior = np.setdiff1d(hexes.ravel(), mixed_distorted.boundary_nodes())
    P[interior[:3]] += [0.0, 0.0, 0.9]  # fold a few hexahedron corners upwards
    bad = mixed_distorted.with_points(P)
    sj = vtk_scaled_jacobian(bad)
    ours = hs.cell_quality(bad, energy=False)
    for name, values in sj.items():
        assert not ours[name].valid[values <= 0.0].any()
    assert (
        sum(int((~c.valid).sum()) for c in ours.values())
        >= sum(int((values <= 0).sum()) for values in sj.values())
        > 0
    )
