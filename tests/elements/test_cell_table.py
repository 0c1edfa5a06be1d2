"""Every entry of the cell type table, checked the same way (a new type is tested for free).

The facts declared in ``hepsmooth.elements.cells.CELL_TYPES`` (faces, best cell,
q_max) and everything derived from them (edges, corners, decomposition) are checked
against independent computations: VTK's own cells, Verdict's corner table, and the
NumPy reference of the mesh quality.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements.cells import (
    CELL_TYPES,
    CORNER_QUALITY_TYPES,
    DECOMPOSITION_QUALITY_TYPES,
    describe,
)
from hepsmooth.io.vtk_types import VTK_IDS, VTK_POLYHEDRON, vtk_id_of
from hepsmooth.testing import reference_mesh as rm

NAMES = list(CELL_TYPES)

#: Corner tetrahedra (corner, then its three edge neighbours) as VTK/Verdict define them
#: for the scaled Jacobian; the cyclic order of the neighbours is what matters.
VERDICT_CORNERS = {
    "hexahedron": [(0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7),
                   (4, 7, 5, 0), (5, 4, 6, 1), (6, 5, 7, 2), (7, 6, 4, 3)],
    "wedge": [(0, 1, 2, 3), (1, 2, 0, 4), (2, 0, 1, 5), (3, 5, 4, 0), (4, 3, 5, 1), (5, 4, 3, 2)],
    "pyramid": [(0, 1, 3, 4), (1, 2, 0, 4), (2, 3, 1, 4), (3, 0, 2, 4)],
}  # fmt: skip


def _det(X: np.ndarray, c: int, a: int, b: int, d: int) -> float:
    return float(np.linalg.det(np.array([X[a] - X[c], X[b] - X[c], X[d] - X[c]])))


def _rotations(t: tuple[int, ...]) -> set[tuple[int, ...]]:
    c, rest = t[0], t[1:]
    return {(c, *rest[i:], *rest[:i]) for i in range(3)}


@pytest.mark.parametrize("name", NAMES)
def test_faces_close_the_cell_and_agree_in_orientation(name):
    directed = [(f[i], f[(i + 1) % len(f)]) for f in CELL_TYPES[name].faces for i in range(len(f))]
    assert len(set(directed)) == len(directed)  # no directed edge twice
    assert {(b, a) for a, b in directed} == set(directed)  # every edge walked both ways
    assert {tuple(sorted(e)) for e in directed} == {tuple(e) for e in CELL_TYPES[name].edges}
    used = sorted({i for f in CELL_TYPES[name].faces for i in f})
    assert used == list(range(CELL_TYPES[name].num_nodes))


@pytest.mark.parametrize("name", NAMES)
def test_faces_point_out_of_the_best_cell(name):
    t = CELL_TYPES[name]
    mesh = hs.Mesh(t.best(1.3), [hs.CellBlock(name, np.arange(t.num_nodes)[None])])
    assert mesh.cell_volumes()[0] > 0.0
    centroid = t.best(1.3).mean(axis=0)
    X = t.best(1.3)
    for f in t.faces:  # each face's fan normal points away from the cell centroid
        c = X[list(f)].mean(axis=0)
        n = sum(np.cross(X[f[i]] - c, X[f[(i + 1) % len(f)]] - c) for i in range(len(f)))
        assert np.dot(n, c - centroid) > 0.0, f


@pytest.mark.parametrize("name", NAMES)
def test_vtk_finds_the_best_cell_positive(name, tmp_path):
    """VTK's own volume of the best cell in our node order (through our writer for polyhedra)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkCellSizeFilter
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    t = CELL_TYPES[name]
    hs.write(
        tmp_path / "best.vtu",
        hs.Mesh(t.best(1.0), [hs.CellBlock(name, [list(range(t.num_nodes))])]),
    )
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(tmp_path / "best.vtu"))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetCellType(0) == vtk_id_of(name)
    sizes = vtkCellSizeFilter()
    sizes.SetInputData(grid)
    sizes.Update()
    volume = vtk_to_numpy(sizes.GetOutput().GetCellData().GetArray("Volume"))[0]
    mesh = hs.Mesh(t.best(1.0), [hs.CellBlock(name, np.arange(t.num_nodes)[None])])
    assert volume == pytest.approx(mesh.cell_volumes()[0], rel=1e-9)
    back = hs.read(tmp_path / "best.vtu")  # recognised again on reading, same node order
    if t.polyhedral and name != "heptahedron":
        # read as a polyhedron block (faces kept) that the kernels see as the type (§4.4)
        block = f"polyhedron{t.num_nodes}"
        assert back.cell_types == [block] and list(hs.cell_quality(back)) == [name]
        assert hs.cell_quality(back)[name].quality[0] == pytest.approx(1.0, abs=1e-12)
        name = block
    assert back.cell_types == [name]
    np.testing.assert_array_equal(back.points[back.cells(name)[0]], t.best(1.0))


@pytest.mark.parametrize("name", NAMES)
def test_corners_are_positive_edge_triples(name):
    t = CELL_TYPES[name]
    X = t.best(1.0)
    edges = {tuple(e) for e in t.edges}
    assert len(t.corners) > 0
    for c, a, b, d in t.corners:
        assert all(tuple(sorted((c, n))) in edges for n in (a, b, d))
        assert _det(X, c, a, b, d) > 0.0
    if name in VERDICT_CORNERS:
        ours = {tuple(int(i) for i in row) for row in t.corners}
        assert len(ours) == len(VERDICT_CORNERS[name])
        for corner in VERDICT_CORNERS[name]:
            assert _rotations(corner) & ours, corner


@pytest.mark.parametrize("name", NAMES)
def test_decomposition_covers_the_cell_with_positive_tets(name):
    t = CELL_TYPES[name]
    d = t.decomposition
    assert (d.images > 0).all() and len(d.images) == t.num_nodes
    T = rm.extended(t.best(1.0)[None], name)[0][d.tets]
    assert all(_det(tet, 0, 1, 2, 3) > 0.0 for tet in T)
    mesh = hs.Mesh(t.best(1.0), [hs.CellBlock(name, np.arange(t.num_nodes)[None])])
    tet_volumes = [_det(tet, 0, 1, 2, 3) / 6.0 for tet in T]
    assert sum(tet_volumes) == pytest.approx(mesh.cell_volumes()[0], rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_q_max_is_the_decomposition_quality_of_the_best_cell(name):
    q, valid = rm.decomposition_quality(CELL_TYPES[name].best(0.7)[None], name)
    assert valid[0] and q[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_the_ideal_cell_has_quality_one(name):
    q, valid = rm.quality(CELL_TYPES[name].ideal(0.7)[None], name)
    assert valid[0] and q[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_kernels_agree_with_the_reference(name):
    t = CELL_TYPES[name]
    rng = np.random.default_rng(4)
    X = t.best(1.0) + 0.12 * rng.standard_normal((40, t.num_nodes, 3))
    cells = np.arange(40 * t.num_nodes).reshape(40, t.num_nodes)
    got = hs.cell_quality(hs.Mesh(X.reshape(-1, 3), [hs.CellBlock(name, cells)]))[name]
    q, valid = rm.quality(X, name)
    np.testing.assert_allclose(got.quality, q, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(got.valid, valid)
    np.testing.assert_allclose(got.energy, rm.energy(X, name), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("name", NAMES)
def test_decomposition_getme_regularizes_the_type(name):
    """300 reference GETMe steps lift perturbed best cells to the best cell's quality (to
    0.03; the decomposition's best cell is the limit, which for prisms is not the regular
    prism the corner quality measures against: hexagonal prism 0.947, docs/spec.md §8)."""
    t = CELL_TYPES[name]
    X = t.best(1.0) + 0.1 * np.random.default_rng(0).standard_normal((8, t.num_nodes, 3))
    q0 = rm.quality(X, name)[0]
    for _ in range(300):
        X = rm.getme_transform(X, name, 0.5, 1.0)
    q = rm.quality(X, name)[0]
    q_best = rm.quality(t.best(1.0)[None], name)[0][0]
    assert (q > q0).all() and q.min() > q_best - 0.03


@pytest.mark.parametrize("name", NAMES)
def test_mirror_reverses_the_orientation_and_keeps_the_cell(name):
    t = CELL_TYPES[name]
    order = t.mirror
    assert sorted(order) == list(range(t.num_nodes))
    np.testing.assert_array_equal(order[order], np.arange(t.num_nodes))  # an involution
    X = t.best(1.0)
    flipped = X[order]  # the same shape, nodes listed left-handed
    cells = np.arange(t.num_nodes)[None]
    assert hs.Mesh(flipped, [hs.CellBlock(name, cells)]).cell_volumes()[0] < 0.0
    # as a node relabelling it maps edges to edges: the same cell, walked the other way
    edges = {tuple(e) for e in t.edges}
    assert {tuple(sorted((int(order[a]), int(order[b])))) for a, b in edges} == edges


# --- what the table says about the types, in words and in files ----------------------------

ROOT = Path(__file__).resolve().parents[2]

#: Where the prose says which types the mesh measures at their corners.
PROSE = ("README.md", "docs/spec.md", "hepsmooth/mesh/results.py",
         "hepsmooth/mesh/smoothing.py", "hepsmooth/kernels/mesh/cell.py")  # fmt: skip


def test_the_corner_quality_types_are_the_types_with_corners():
    assert CORNER_QUALITY_TYPES == tuple(
        n for n, t in CELL_TYPES.items() if len(t.jacobian_corners)
    )
    assert set(CORNER_QUALITY_TYPES) | set(DECOMPOSITION_QUALITY_TYPES) == set(NAMES)
    assert all(t.plural for t in CELL_TYPES.values())


@pytest.mark.parametrize("path", PROSE)
def test_the_prose_names_the_types_as_the_table_does(path):
    """Each text lists the corner-quality and decomposition-quality types of the table
    (issue 23: the prisms' corner quality had been left out)."""
    text = " ".join((ROOT / path).read_text(encoding="utf-8").replace("**", "").split()).lower()
    assert describe(CORNER_QUALITY_TYPES) in text
    assert describe(DECOMPOSITION_QUALITY_TYPES) in text


def test_every_type_is_polyhedral_or_has_a_vtk_id():
    """Format knowledge lives in hepsmooth.io: a new table type needs a VTK id there, or the
    ``polyhedral`` flag (stored as a VTK polyhedron)."""
    assert set(VTK_IDS) | {n for n, t in CELL_TYPES.items() if t.polyhedral} == set(NAMES)
    assert not set(VTK_IDS) & {n for n, t in CELL_TYPES.items() if t.polyhedral}
    assert {vtk_id_of(n) for n, t in CELL_TYPES.items() if t.polyhedral} == {VTK_POLYHEDRON}
