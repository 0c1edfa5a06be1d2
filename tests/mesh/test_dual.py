"""The median-dual polyhedral mesh of a tet mesh (issue 13, item 5)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.metrics import cell_metrics
from hepsmooth.mesh.surface import boundary_surface
from hepsmooth.testing import gmsh_meshes as gm

from ..helpers import assert_user_error, run


@pytest.fixture(scope="module")
def sphere():
    mesh = gm.tet_sphere(0.3)
    return mesh.points, mesh.cells("tetra")


def test_the_dual_is_a_valid_closed_polyhedral_mesh(sphere):
    points, tets = sphere
    dual = median_dual(points, tets)
    volumes = dual.cell_volumes()  # divergence theorem over each cell's faces
    tet_volume = hs.Mesh(points, [hs.CellBlock("tetra", tets)]).cell_volumes().sum()
    assert (volumes > 0).all()
    assert volumes.sum() == pytest.approx(tet_volume, rel=1e-9)
    assert boundary_surface(dual).is_watertight
    for _, counts in dual.face_counts().values():
        assert ((counts == 1) | (counts == 2)).all()  # every face shared by two cells or boundary
    nodes = np.concatenate(dual.cell_data["dual_of"])
    np.testing.assert_array_equal(np.sort(nodes), np.unique(tets))  # one cell per node


def test_generate_dual_writes_a_file_vtk_reads(tmp_path):
    pv = pytest.importorskip("pyvista")
    src = tmp_path / "tets.vtu"
    hs.write(src, gm.tet_sphere(0.4))
    proc = run("generate", "dual", str(src), str(tmp_path / "dual.vtu"), "--distort", "0.2")
    assert proc.returncode == 0, proc.stderr
    grid = pv.read(tmp_path / "dual.vtu")
    n_nodes = len(np.unique(hs.read(src).cells("tetra")))
    assert set(grid.celltypes) == {42} and grid.n_cells == n_nodes
    back = hs.read(tmp_path / "dual.vtu")
    assert (back.cell_volumes() > 0).all()


@pytest.mark.parametrize("faces", ["merged", "merged-boundary"])
def test_generate_dual_with_merged_faces(tmp_path, faces):
    """``--faces``: what ``median_dual(merge_faces=True[, merge_boundary=True])`` makes,
    written and read back (each interior dual face one polygon: fewer faces)."""
    from hepsmooth.mesh.dual import median_dual

    src = tmp_path / "tets.vtu"
    tets = gm.tet_sphere(0.4)
    hs.write(src, tets)
    out = tmp_path / f"{faces}.vtu"
    proc = run("generate", "dual", str(src), str(out), "--faces", faces)
    assert proc.returncode == 0, proc.stderr
    back = hs.read(out)
    t = hs.read(src)
    made = median_dual(t.points, t.cells("tetra"), merge_faces=True,
                       merge_boundary=faces == "merged-boundary")  # fmt: skip
    faceted = median_dual(t.points, t.cells("tetra"))
    count = lambda m: sum(b.faces.num_faces for b in m.blocks)  # noqa: E731
    assert count(back) == count(made) < count(faceted)
    np.testing.assert_allclose(back.cell_volumes(), made.cell_volumes(), rtol=1e-12)


def test_generate_dual_needs_tets_and_two_paths(tmp_path):
    proc = run("generate", "dual", str(tmp_path / "out.vtu"))
    assert_user_error(proc, "generate dual needs an input tet mesh")
    hs.write(tmp_path / "prisms.vtu", hs.mesh.generate.prism_honeycomb(2, 2, 1))
    proc = run("generate", "dual", str(tmp_path / "prisms.vtu"), str(tmp_path / "o.vtu"))
    assert_user_error(proc, "prisms.vtu", "needs tets")
    proc = run("generate", "honeycomb", str(tmp_path / "a.vtu"), str(tmp_path / "b.vtu"))
    assert_user_error(proc, "one output path")


def test_the_shipped_polyhedral_samples():
    from ..helpers import ROOT

    dual = hs.read(ROOT / "data" / "dual_sphere.vtu")
    assert all(t.startswith("polyhedron") for t in dual.cell_types)
    assert (dual.cell_volumes() > 0).all() and boundary_surface(dual).is_watertight
    prisms = hs.read(ROOT / "data" / "prisms_distorted.vtu")
    q = hs.cell_quality(prisms)["hexa_prism"]
    assert q.valid.all() and q.quality.min() < 0.9


# -- merged faces: one polygon per primal edge, as polyDualMesh makes them (issue 27) -----


def _unique_faces(dual):
    """Every face of the dual once as ``{sorted nodes: [(cell, cycle), ...]}``."""
    faces, cell = {}, 0
    for b in dual.blocks:
        for cell_faces in b.faces.to_lists():
            for f in cell_faces:
                faces.setdefault(tuple(sorted(f.tolist())), []).append((cell, f.tolist()))
            cell += 1
    return faces


def _is_reverse(a, b):
    """Whether cycle ``b`` is cycle ``a`` walked backwards (from any start)."""
    r = b[::-1]
    return len(a) == len(b) and any(a == r[i:] + r[:i] for i in range(len(r)))


def _boundary_triangles(tets):
    """The tets' faces that only one tet has, ``(B, 3)`` sorted node ids."""
    tris = np.sort(tets[:, [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]].reshape(-1, 3), 1)
    rows, counts = np.unique(tris, axis=0, return_counts=True)
    return rows[counts == 1]


def _edges_and_boundary(tets):
    """Number of distinct tet edges and of boundary triangles."""
    pairs = {tuple(sorted(p)) for t in tets.tolist() for p in itertools.combinations(t, 2)}
    return len(pairs), len(_boundary_triangles(tets))


def test_the_merged_dual_partitions_the_tets_one_face_per_edge(sphere):
    """Volumes sum to the tets' (the boundary quads lie in the tet faces, a merged face is
    one surface fanned from its centroid for both cells), every internal face is shared by
    two cells walked in opposite directions, one internal face per primal edge (boundary
    edges too: they separate two boundary cells), three boundary quads per boundary face."""
    points, tets = sphere
    dual = median_dual(points, tets, merge_faces=True)
    volumes = dual.cell_volumes()
    tet_volume = hs.Mesh(points, [hs.CellBlock("tetra", tets)]).cell_volumes().sum()
    assert (volumes > 0).all()
    assert volumes.sum() == pytest.approx(tet_volume, rel=1e-12)
    assert boundary_surface(dual).is_watertight
    faces = _unique_faces(dual)
    shared = [v for v in faces.values() if len(v) == 2]
    alone = [v for v in faces.values() if len(v) == 1]
    assert len(shared) + len(alone) == len(faces)  # no face held three times
    for (c0, a), (c1, b) in shared:
        assert c0 != c1 and _is_reverse(a, b)
    n_edges, n_boundary_tris = _edges_and_boundary(tets)
    assert len(shared) == n_edges
    assert len(alone) == 3 * n_boundary_tris and all(len(v[0][1]) == 4 for v in alone)
    nodes = np.concatenate(dual.cell_data["dual_of"])
    np.testing.assert_array_equal(np.sort(nodes), np.unique(tets))
    # an interior edge with k tets gives a 2k-gon: no face but the boundary quads is smaller
    # than a hexagon (k >= 3 around an interior edge, boundary fans have 2k + 2 >= 4 nodes)
    assert min(len(v[0][1]) for v in shared) >= 4


def test_the_merged_dual_of_one_tet_by_hand():
    """One tet: four cells of a quarter of its volume each (the barycentric subdivision's
    24 simplices have equal volume), six edge faces (m_ij, f, g, f'), each an open fan
    closed through the edge midpoint, pointing from node i towards node j; 12 quads."""
    x = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0], [0, 0, 5]], dtype=float)
    tet = np.array([[0, 1, 2, 3]])
    dual = median_dual(x, tet, merge_faces=True)
    assert dual.num_cells == 4
    np.testing.assert_allclose(dual.cell_volumes(), 5.0 / 4, rtol=1e-13)
    faces = _unique_faces(dual)
    quads = [v for v in faces.values() if len(v) == 1]
    shared = [v for v in faces.values() if len(v) == 2]
    assert len(quads) == 12 and len(shared) == 6
    P = dual.points
    g = x.mean(0)
    order = np.concatenate(dual.cell_data["dual_of"])  # cell -> tet node
    for (c0, a), (c1, b) in shared:
        i, j = sorted((order[c0], order[c1]))
        # the four corners: the edge midpoint, the centroids of the two faces on the edge
        # and of the tet
        k, m = sorted(set(range(4)) - {i, j})
        want = {tuple(np.round(v, 12)) for v in (
            (x[i] + x[j]) / 2, (x[i] + x[j] + x[k]) / 3, (x[i] + x[j] + x[m]) / 3, g)}  # fmt: skip
        assert {tuple(np.round(P[n], 12)) for n in a} == want
        cycle = a if order[c0] == i else b  # the face as cell i lists it
        q = P[cycle]
        normal = np.cross(q[1] - q[0], q[2] - q[0]) + np.cross(q[2] - q[0], q[3] - q[0])
        assert normal @ (x[j] - x[i]) > 0  # outward from i's cell: towards j


def test_the_merged_face_around_an_interior_edge_by_hand():
    """Four tets around the axis 0-1 of an octahedron: the dual face of that interior edge
    is the octagon of the four face centroids r_i / 3 and the four tet centroids
    (r_i + r_i+1) / 4 in the plane z = 0 (the mirror z -> -z swaps nodes 0 and 1); its area
    by hand, eight triangles |(1/3, 0) x (1/4, 1/4)| / 2 = 1/24 about the origin: 1/3."""
    ring = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    x = np.array([[0, 0, -1], [0, 0, 1], *ring], dtype=float)
    tets = np.array([[0, 1, 2 + i, 2 + (i + 1) % 4] for i in range(4)])
    vol = hs.Mesh(x, [hs.CellBlock("tetra", tets)]).cell_volumes()
    tets[vol < 0] = tets[vol < 0][:, [0, 1, 3, 2]]  # positive tets
    dual = median_dual(x, tets, merge_faces=True)
    order = np.concatenate(dual.cell_data["dual_of"]).tolist()
    cell0 = order.index(0)
    all_faces = [f for b in dual.blocks for f in b.faces.to_lists()]
    octagon = [f for f in all_faces[cell0] if len(f) == 8]
    assert len(octagon) == 1
    q = dual.points[octagon[0]]
    np.testing.assert_allclose(q[:, 2], 0.0, atol=1e-15)
    area = 0.5 * sum(np.cross(q[i], q[(i + 1) % 8]) for i in range(8))
    np.testing.assert_allclose(area, [0, 0, 1 / 3], atol=1e-14)  # towards node 1: +z
    assert dual.cell_volumes().sum() == pytest.approx(np.abs(vol).sum(), rel=1e-13)


def test_merged_faces_lower_the_non_orthogonality(sphere):
    """On the undistorted dual of gmsh's h = 0.3 sphere, measured 2026-12-24: max
    non-orthogonality 77.4 deg faceted, 62.8 merged (its boundary quads lie under a cell
    centre off their own centre: hepsmooth's boundary rule), 36.2 with the boundary merged
    too; internal faces only (OpenFOAM's rule) 77.4 faceted, 36.4 merged. The bounds leave
    about 5 deg of margin for other gmsh versions' meshes."""
    points, tets = sphere
    names = ("non-orthogonality", "internal-non-orthogonality")
    faceted = cell_metrics(median_dual(points, tets), names)
    merged = cell_metrics(median_dual(points, tets, merge_faces=True), names)
    closed = cell_metrics(median_dual(points, tets, merge_faces=True, merge_boundary=True),
                          names)  # fmt: skip
    top = {k: {n: float(np.nanmax(m[n])) for n in names}
           for k, m in (("faceted", faceted), ("merged", merged), ("closed", closed))}  # fmt: skip
    assert top["faceted"]["internal-non-orthogonality"] > 70
    assert top["merged"]["internal-non-orthogonality"] < 42
    assert top["merged"]["non-orthogonality"] < 68
    assert top["closed"]["non-orthogonality"] < 42


def test_merging_the_boundary_too(sphere):
    """``merge_boundary``: one polygon per boundary node, so the cells no longer fill the
    curved boundary's caps (volume a little under the tets'); still closed and shared."""
    points, tets = sphere
    dual = median_dual(points, tets, merge_faces=True, merge_boundary=True)
    tet_volume = hs.Mesh(points, [hs.CellBlock("tetra", tets)]).cell_volumes().sum()
    volumes = dual.cell_volumes()
    assert (volumes > 0).all() and 0.9 * tet_volume < volumes.sum() < tet_volume
    assert boundary_surface(dual).is_watertight
    faces = _unique_faces(dual)
    alone = [v for v in faces.values() if len(v) == 1]
    boundary_nodes = np.unique(_boundary_triangles(tets))
    assert len(alone) == len(boundary_nodes)
    with pytest.raises(ValueError, match="needs merge_faces"):
        median_dual(points, tets, merge_boundary=True)


def test_vtk_reads_the_merged_dual(tmp_path, sphere):
    """VTK's XML reader sees the cells and faces hs.write wrote (polyhedra, warped faces)."""
    vtk = pytest.importorskip("vtk")
    points, tets = sphere
    dual = median_dual(points, tets, merge_faces=True)
    hs.write(tmp_path / "dual.vtu", dual)
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(tmp_path / "dual.vtu"))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetNumberOfCells() == dual.num_cells
    # GetCell reuses one cell object: read each cell's values before the next call
    cells = map(grid.GetCell, range(grid.GetNumberOfCells()))
    types, faces = np.array([(c.GetCellType(), c.GetNumberOfFaces()) for c in cells]).T
    assert set(types.tolist()) == {42}  # VTK_POLYHEDRON
    per_cell = np.concatenate([b.faces.faces_per_cell() for b in dual.blocks])
    assert list(faces) == per_cell.tolist()
    back = hs.read(tmp_path / "dual.vtu")
    np.testing.assert_allclose(back.cell_volumes(), dual.cell_volumes(), rtol=1e-12)
