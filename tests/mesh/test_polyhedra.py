"""General polyhedra in mesh smoothing (issue 13, item 3; docs/spec.md §4.6): the kernels'
run-time tables against the per-cell NumPy reference (``reference_mesh.PolyType``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.arrays import POLY_TYPE, mesh_arrays
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.loops import MeshState
from hepsmooth.mesh.polyfaces import PolyFaces
from hepsmooth.testing import gmsh_meshes as gm
from hepsmooth.testing import reference_mesh as rm

from ..helpers import ROOT, interior_free


def _valid_dual(points, tets, distort=0.0, seed=0) -> hs.Mesh:
    """The median dual without the cells that are not star-shaped about their centroid."""
    dual = median_dual(points, tets)
    if distort:
        dual = distort_interior(dual, distort, seed=seed)
    q = hs.cell_quality(dual)["polyhedron"]
    keep = np.zeros(dual.num_cells, dtype=bool)
    keep[q.cells[q.valid]] = True
    blocks, start = [], 0
    for b in dual.blocks:
        rows = np.flatnonzero(keep[start : start + len(b)])
        start += len(b)
        if len(rows):
            blocks.append(hs.CellBlock(b.type, b.cells[rows], b.faces.take(rows)))
    return hs.Mesh(dual.points, blocks)


@pytest.fixture(scope="module")
def dual():
    tets = gm.tet_sphere(0.35)
    return _valid_dual(tets.points, tets.cells("tetra"), distort=0.15, seed=1)


def test_quality_validity_and_energy_match_the_reference(dual):
    got = hs.cell_quality(dual)["polyhedron"]
    cells = rm.polyhedron_cells(dual)
    assert len(cells) == len(got.quality) > 50
    # polyhedron_cells walks the blocks in mesh order, as the kernels' arrays do
    q_ref = np.array([rm.quality(dual.points[c], t)[0][0] for t, c in cells.items()])
    ok_ref = np.array([rm.quality(dual.points[c], t)[1][0] for t, c in cells.items()])
    e_ref = np.array([rm.energy(dual.points[c], t)[0] for t, c in cells.items()])
    np.testing.assert_allclose(got.quality, q_ref, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(got.valid, ok_ref)
    np.testing.assert_allclose(got.energy, e_ref, rtol=1e-12, atol=1e-13)
    assert got.valid.all() and 0.3 < got.quality.min() < got.quality.max() < 1.2


def test_a_cube_with_a_split_face_is_a_general_polyhedron():
    """A cube whose top is two triangles is no table type (8 nodes, 7 faces): its quality is
    normalised by the cube's decomposition (docs/spec.md §4.6), its corners are the six
    nodes with three edges, and a folded cell is invalid."""
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                  [0, 1, 1]], dtype=float)  # fmt: skip
    faces = [(0, 3, 2, 1), (4, 5, 6), (4, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3),
             (1, 2, 6, 5)]  # fmt: skip
    block = hs.CellBlock("polyhedron8", np.arange(8)[None], PolyFaces.from_lists([faces]))
    m = hs.Mesh(P, [block])
    q = hs.cell_quality(m)["polyhedron"]
    t = rm.PolyType.of(P, faces)
    assert sorted(t.jacobian_corners[:, 0]) == [0, 1, 2, 3, 5, 7] and q.valid.all()
    assert q.quality[0] == pytest.approx(rm.quality(P[None], t)[0][0], rel=1e-12)
    assert 0.8 < q.quality[0] < 1.0  # the triangles are one tet each, not four
    cube = hs.Mesh(P, [hs.CellBlock("hexahedron", np.arange(8)[None])])
    assert rm.decomposition_quality(P[None], "hexahedron")[0][0] == pytest.approx(1.0)
    assert hs.cell_quality(cube)["hexahedron"].quality[0] == pytest.approx(1.0)
    P2 = P.copy()
    P2[5] = (0.3, 0.3, 0.3)  # corner 5 pushed inside past its neighbours: folded
    assert not hs.cell_quality(m.with_points(P2))["polyhedron"].valid[0]
    assert not rm.quality(P2[None], t)[1][0]


@pytest.mark.parametrize(("sigma", "relaxation", "eta"), [(0.5, 1.0, 0.0), (0.8, 0.6, 1.5)])
def test_getme_iteration_matches_the_reference(dual, sigma, relaxation, eta):
    free = interior_free(dual)
    state = MeshState(mesh_arrays(dual), dual.points, free)
    resets = state.getme_step(sigma, relaxation, eta)
    expected, ref_resets = rm.getme_iteration(
        dual.points, rm.mesh_cells(dual), free, sigma, relaxation, eta
    )
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets
    assert (state.P[free] != dual.points[free]).all(axis=1).mean() > 0.9


def test_laplace_pass_matches_the_reference(dual):
    free = interior_free(dual)
    state = MeshState(mesh_arrays(dual), dual.points, free)
    resets = state.laplace_step()
    expected, ref_resets = rm.laplace_iteration(dual.points, rm.mesh_cells(dual), free)
    np.testing.assert_allclose(state.P, expected, rtol=0, atol=1e-12)
    assert resets == ref_resets and (state.P != dual.points).any()


def test_faces_listed_inward_give_the_same_cells(dual):
    """A polyhedron whose faces are all listed inward is walked backwards in the tables."""
    flipped = []
    for b in dual.blocks:
        lists = [[f[::-1] for f in cell] for cell in b.faces.to_lists()]
        flipped.append(hs.CellBlock(b.type, b.cells, PolyFaces.from_lists(lists)))
    a = hs.cell_quality(dual)["polyhedron"]
    b = hs.cell_quality(hs.Mesh(dual.points, flipped))["polyhedron"]
    np.testing.assert_allclose(a.quality, b.quality, rtol=1e-12)
    np.testing.assert_array_equal(a.valid, b.valid)


@pytest.mark.parametrize("method", ["getme", "laplace"])
def test_smoothing_a_distorted_dual_raises_its_quality_validly(dual, method):
    kw = {"max_steps": 2000} if method == "getme" else {}
    out, info = hs.smooth_mesh(dual, method, return_info=True, **kw)
    q, valid = zip(
        *(rm.quality(out.points[c], t) for t, c in rm.polyhedron_cells(out).items()), strict=True
    )
    assert np.concatenate(valid).all() and info.after["all"].invalid == 0
    before = info.before["polyhedron"]
    assert info.after["polyhedron"].mean > before.mean
    assert min(np.concatenate(q)) >= before.min
    free = interior_free(dual)
    assert (np.linalg.norm(out.points[free] - dual.points[free], axis=1) > 0).mean() > 0.5
    for a, b in zip(out.blocks, dual.blocks, strict=True):
        assert a.faces.equals(b.faces)  # the face lists are kept as they came


def test_polyhedra_that_do_not_close_are_held_with_a_warning(dual):
    b = dual.blocks[0]
    lists = b.faces.to_lists()
    lists[0] = lists[0][1:]  # drop a face: the cell is open
    broken = hs.Mesh(dual.points, [hs.CellBlock(b.type, b.cells, PolyFaces.from_lists(lists)),
                                   *dual.blocks[1:]])  # fmt: skip
    A = mesh_arrays(broken)
    assert list(A.poly.rejected) == [0]
    with pytest.warns(RuntimeWarning, match="1 polyhedra have faces that do not close"):
        out, info = hs.smooth_mesh(broken, "laplace", return_info=True)
    np.testing.assert_array_equal(out.points[b.cells[0]], dual.points[b.cells[0]])
    assert info.held["unsupported"] > 0


def test_cells_not_star_shaped_about_their_centroid_are_held(tmp_path):
    """The shipped median dual has one boundary cell whose decomposition about its vertex
    centroid is not positive: without untangling, smoothing holds it and says so; with it
    (the default), untangling makes it positive."""
    mesh = hs.read(ROOT / "data" / "dual_sphere.vtu")
    q = hs.cell_quality(mesh)["polyhedron"]
    bad = q.cells[~q.valid]
    assert len(bad) == 1
    with pytest.warns(RuntimeWarning, match="1 polyhedra are not star-shaped"):
        out, info = hs.smooth_mesh(mesh, "laplace", untangle="off", return_info=True)
    nodes = mesh.cell_nodes(bad)
    np.testing.assert_array_equal(out.points[nodes], mesh.points[nodes])
    assert info.after["all"].invalid == 0 and info.held["unsupported"] == len(nodes)
    out, info = hs.smooth_mesh(mesh, "laplace", return_info=True)
    assert info.untangle.invalid_before == 1 and info.untangle.invalid_after == 0
    assert info.held["unsupported"] == 0 and hs.cell_quality(out)["polyhedron"].valid.all()


def test_no_polyhedra_gives_no_tables(sample):
    A = mesh_arrays(sample)
    assert POLY_TYPE not in A.type_ranges and A.poly.num_cells == 0
    assert A.topo.poly is None  # the passes leave the polyhedron branch out


def test_smooth_a_dual_mesh_from_the_command_line(tmp_path):
    from ..helpers import run

    pv = pytest.importorskip("pyvista")
    src, out = ROOT / "data" / "dual_sphere.vtu", tmp_path / "o.vtu"
    with warnings.catch_warnings():
        proc = run("smooth", str(src), str(out), "--method", "laplace", "--untangle", "off")
    assert proc.returncode == 0, proc.stderr
    assert "not star-shaped" in proc.stderr
    before, after = pv.read(src), pv.read(out)
    assert set(after.celltypes) == {42} and after.n_cells == before.n_cells
    back = hs.read(out)
    for a, b in zip(back.blocks, hs.read(src).blocks, strict=True):
        assert a.faces.equals(b.faces)
