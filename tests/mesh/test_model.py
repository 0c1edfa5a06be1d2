"""The mesh model (hepsmooth.mesh.model, topology): volumes, boundary, blocks, validation."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.mesh import CellBlock, Mesh
from hepsmooth.mesh.topology import singleton_rows, unique_rows_count

from ..helpers import unit_cells


def test_cell_volumes():
    m = unit_cells()
    hept = hs.volume(regular_pyramid(6, 1.0, 0.9))
    np.testing.assert_allclose(m.cell_volumes(), [1 / 6, 1 / 3, 1 / 2, 1.0, hept], rtol=1e-13)


def test_cell_volumes_match_hepsmooth_volume_for_warped_elements():
    rng = np.random.default_rng(1)
    X = regular_pyramid(6, 1.0, 0.9) + 0.2 * rng.standard_normal((50, 7, 3))
    np.testing.assert_allclose(Mesh.from_elements(X).cell_volumes(), hs.volume(X), atol=1e-13)


def test_boundary_nodes_and_faces():
    # Two tetrahedra sharing the face (1, 2, 3): every node is on the boundary.
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], dtype=float)
    m = Mesh(pts, [CellBlock("tetra", [[0, 1, 2, 3], [1, 2, 3, 4]])])
    assert (m.cell_volumes() > 0).all()
    assert m.boundary_nodes().tolist() == [0, 1, 2, 3, 4]
    assert len(m.boundary_faces()[3]) == 6
    _, counts = m.face_counts()[3]
    assert sorted(counts.tolist()) == [1] * 6 + [2]
    # 2 x 2 x 2 hexahedra: only the centre node is interior.
    g = np.stack(np.meshgrid(*[np.arange(3.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = np.arange(27).reshape(3, 3, 3)
    cells = []
    for i in range(2):
        for j in range(2):
            for k in range(2):
                c = [idx[i, j, k], idx[i + 1, j, k], idx[i + 1, j + 1, k], idx[i, j + 1, k]]
                cells.append(c + [v + 1 for v in c])  # +1 in k: the layer above
    hexes = Mesh(g, [CellBlock("hexahedron", cells)])
    assert (hexes.cell_volumes() > 0).all()
    assert set(range(27)) - set(hexes.boundary_nodes().tolist()) == {idx[1, 1, 1]}


def test_surface_cells_do_not_count_as_boundary_cells():
    m = unit_cells()
    tri = CellBlock("triangle", [[0, 1, 2]])
    with_surface = Mesh(m.points, [*m.blocks, tri])
    assert np.array_equal(with_surface.boundary_nodes(), m.boundary_nodes())
    assert np.isnan(with_surface.cell_volumes()[-1])


def test_elements_cells_and_indices():
    m = unit_cells()
    assert m.num_cells == 5 and m.cell_types[-1] == "heptahedron"
    X = m.elements("heptahedron")
    assert X.shape == (1, 7, 3) and hs.valid(X).all()
    assert m.elements("pyramid").shape == (1, 5, 3)
    assert m.cell_indices("heptahedron").tolist() == [4]
    assert m.cells("tetra").shape == (1, 4)
    with pytest.raises(ValueError, match="no 'quad' cells"):
        m.cells("quad")
    moved = m.with_points(m.points + 1.0)
    assert np.allclose(moved.points - m.points, 1.0) and moved.blocks[0] is m.blocks[0]


def test_from_elements():
    X = np.stack([regular_pyramid(6), regular_pyramid(6) + 2.0])
    m = Mesh.from_elements(X)
    assert m.cell_types == ["heptahedron"] and np.array_equal(m.elements(), X)
    assert Mesh.from_elements(X[:, [0, 1, 2, 6]]).cell_types == ["tetra"]
    with pytest.raises(ValueError, match="shape"):
        Mesh.from_elements(np.zeros((2, 6, 3)))


def test_validation_errors():
    with pytest.raises(ValueError, match=r"shape \(P, 3\) or \(P, 2\)"):
        Mesh(np.zeros((4, 4)), [])
    assert Mesh(np.ones((4, 2)), []).points.tolist() == [[1.0, 1.0, 0.0]] * 4  # planar: z = 0
    with pytest.raises(ValueError, match="outside"):
        Mesh(np.zeros((3, 3)), [CellBlock("tetra", [[0, 1, 2, 3]])])
    with pytest.raises(ValueError, match="5 nodes"):
        CellBlock("pyramid", [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="face lists"):
        CellBlock("polyhedron7", [[0, 1, 2, 3, 4, 5, 6]])
    with pytest.raises(ValueError, match="2 blocks"):
        m = unit_cells()
        Mesh(m.points, m.blocks[:2], cell_data={"q": [np.zeros(1)]})


# -- row grouping (topology) ------------------------------------------------------------


@pytest.mark.parametrize("high", [50, 2**40])  # one int64 key per row / lexsort fallback
def test_row_grouping_matches_numpy_unique(high):
    rng = np.random.default_rng(3)
    a = rng.integers(0, high, (4000, 3))
    a = np.concatenate([a, a[:1500]])  # some rows twice
    a = np.concatenate([a, a[:100]])  # some three times
    rows, inverse, counts = unique_rows_count(a)
    ref_rows, ref_inverse, ref_counts = np.unique(
        a, axis=0, return_inverse=True, return_counts=True
    )
    np.testing.assert_array_equal(rows, ref_rows)
    np.testing.assert_array_equal(inverse, ref_inverse.ravel())
    np.testing.assert_array_equal(counts, ref_counts)
    alone = np.sort(singleton_rows(a))
    np.testing.assert_array_equal(alone, np.flatnonzero(ref_counts[ref_inverse.ravel()] == 1))
