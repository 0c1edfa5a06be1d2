"""Pentagonal and hexagonal prisms (VTK 15, 16) and voxels in meshes (issue 13, items 2, 4)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.generate import distort_interior, prism_honeycomb
from hepsmooth.mesh.polyfaces import PolyFaces
from hepsmooth.methods import MESH_METHODS, METHODS
from hepsmooth.testing import reference_mesh as rm

from ..helpers import vtk_volumes

pv = pytest.importorskip("pyvista")


@pytest.fixture(scope="module")
def prisms():
    return prism_honeycomb(4, 4, 3, distort=0.3, seed=2)


def test_the_prism_honeycomb_is_valid_and_conforming(prisms):
    q = hs.cell_quality(prisms)["hexa_prism"]
    assert q.valid.all() and q.quality.min() < 0.9
    assert hs.cell_quality(prism_honeycomb(3, 3, 2))["hexa_prism"].quality.min() == pytest.approx(
        1
    )
    # conforming: every face is shared by two cells or on the outer boundary
    counts = {s: c for s, (_, c) in prisms.face_counts().items()}
    assert all(((c == 1) | (c == 2)).all() for c in counts.values())
    assert len(prisms.boundary_nodes()) < prisms.num_points


@pytest.mark.parametrize("method", list(MESH_METHODS))
def test_every_method_smooths_prisms_validly(prisms, method):
    kw = {"max_steps": 3000} if "sequential" in METHODS[method].phases else {}
    out, info = hs.smooth_mesh(prisms, method, return_info=True, **kw)
    X = out.points[out.cells("hexa_prism")]
    q, valid = rm.quality(X, "hexa_prism")
    assert valid.all() and info.after["all"].invalid == 0
    assert q.min() > hs.cell_quality(prisms)["hexa_prism"].quality.min()
    free = np.setdiff1d(np.arange(prisms.num_points), prisms.boundary_nodes())
    assert (np.linalg.norm(out.points[free] - prisms.points[free], axis=1) > 0).mean() > 0.9


def _voxels() -> hs.Mesh:
    grid = pv.ImageData(dimensions=(4, 4, 4), origin=(20.0, 0.0, 0.0)).cast_to_unstructured_grid()
    from hepsmooth.io.vtk import grid_to_mesh

    mesh = grid_to_mesh(grid)
    return distort_interior(mesh, 0.25, seed=3)


def _single(name: str, offset: float) -> hs.Mesh:
    X = hs.elements.cells.CELL_TYPES[name].ideal(1.0) + np.array([offset, 0.0, 0.0])
    return hs.Mesh(X, [hs.CellBlock(name, np.arange(len(X))[None])])


def _union(*meshes: hs.Mesh) -> hs.Mesh:
    points, blocks, offset = [], [], 0
    for m in meshes:
        points.append(m.points)
        for b in m.blocks:
            faces = b.faces
            if faces is not None:  # the face lists name point ids too
                faces = PolyFaces(faces.cell_offsets, faces.face_offsets, faces.nodes + offset)
            blocks.append(hs.CellBlock(b.type, b.cells + offset, faces))
        offset += m.num_points
    return hs.Mesh(np.vstack(points), blocks)


def _general_polyhedra() -> hs.Mesh:
    """A distorted median dual (general polyhedra), its cells not star-shaped left out."""
    from .test_polyhedra import _valid_dual

    tets = hs.testing.gmsh_meshes.tet_sphere(0.4)
    dual = _valid_dual(tets.points, tets.cells("tetra"), distort=0.15, seed=2)
    return hs.Mesh(dual.points + np.array([0.0, -20.0, 0.0]), dual.blocks)


def test_a_vtu_of_every_prism_voxels_heptahedra_and_polyhedra_round_trips(tmp_path):
    """Types 13, 15, 16, 11 (read as hexahedra), heptahedra and general polyhedra (42) in one
    VTU: read, smoothed (no invalid cell, the interior of every multi-cell piece moves),
    written, and VTK reads the same cell types and counts, and the same faces, back."""
    honey = hs.honeycomb(3, 3, 2, distort=0.3, seed=4)
    honey = hs.Mesh(honey.points + np.array([0.0, 20.0, 0.0]), honey.blocks)
    poly = _general_polyhedra()
    mesh = _union(prism_honeycomb(3, 3, 2, distort=0.3, seed=5), _voxels(), honey,
                  _single("wedge", -10.0), _single("penta_prism", -20.0), poly)  # fmt: skip
    src, out = tmp_path / "mixed.vtu", tmp_path / "smoothed.vtu"
    hs.write(src, mesh)
    before = pv.read(src)
    read = hs.read(src)
    smoothed, info = hs.smooth_mesh(read, "getme", max_steps=3000, return_info=True)
    assert info.after["all"].invalid == 0
    for t, q in hs.cell_quality(smoothed).items():
        assert q.valid.all(), t
    moved = np.linalg.norm(smoothed.points - read.points, axis=1) > 0
    for t in ("hexa_prism", "hexahedron", "heptahedron", "pyramid"):
        assert moved[smoothed.cells(t)].any(), t
    general = [b for b in smoothed.blocks if b.type.startswith("polyhedron")]
    assert moved[np.concatenate([b.cells.ravel() for b in general])].any()
    hs.write(out, smoothed)
    after = pv.read(out)
    assert sorted(np.unique(after.celltypes, return_counts=True)[1]) == sorted(
        np.unique(before.celltypes, return_counts=True)[1]
    )
    assert set(after.celltypes) == set(before.celltypes) == {12, 13, 14, 15, 16, 42}
    assert (vtk_volumes(after) > 0).all()
    back = hs.read(out)
    for a, b in zip(back.blocks, read.blocks, strict=True):
        assert a.type == b.type and (a.faces is None or a.faces.equals(b.faces))


def test_generate_prisms_from_the_command_line(tmp_path):
    from ..helpers import run

    proc = run("generate", "prisms", str(tmp_path / "p.vtu"), "--nx", "3", "--ny", "2",
               "--nz", "2", "--distort", "0.2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    grid = pv.read(tmp_path / "p.vtu")
    assert set(grid.celltypes) == {16} and grid.n_cells == 12
    assert (vtk_volumes(grid) > 0).all()


def _as_polyhedra(mesh: hs.Mesh, rng) -> hs.Mesh:
    """Every cell of ``mesh`` as a polyhedron: faces shuffled, some walked backwards."""
    from hepsmooth.elements.cells import CELL_TYPES
    from hepsmooth.mesh.polyfaces import PolyFaces

    blocks = []
    for b in mesh.blocks:
        lists = []
        for row in b.cells:
            faces = [row[list(f)] for f in CELL_TYPES[b.type].faces]
            order = rng.permutation(len(faces))
            lists.append([faces[i][::-1] if i % 3 == 0 else faces[i] for i in order])
        pf = PolyFaces.from_lists(lists)
        k = b.cells.shape[1]
        blocks.append(hs.CellBlock(f"polyhedron{k}", np.sort(b.cells, axis=1), pf))
    return hs.Mesh(mesh.points, blocks)


def test_polyhedra_that_are_table_types_are_smoothed_as_such(tmp_path):
    """Hexagonal prisms written as VTK polyhedra (faces in any order and direction): measured
    and smoothed as hexagonal prisms, written back as polyhedra with their face lists."""
    native = prism_honeycomb(3, 3, 2, distort=0.3, seed=6)
    poly = _as_polyhedra(native, np.random.default_rng(0))
    src, out = tmp_path / "poly.vtu", tmp_path / "out.vtu"
    hs.write(src, poly)
    read = hs.read(src)
    assert read.cell_types == ["polyhedron12"]
    q_native = hs.cell_quality(native)["hexa_prism"]
    q_poly = hs.cell_quality(read)["hexa_prism"]
    np.testing.assert_allclose(np.sort(q_poly.quality), np.sort(q_native.quality), atol=1e-12)
    smoothed, info = hs.smooth_mesh(read, "getme", max_steps=2000, return_info=True)
    assert info.held["unsupported"] == 0 and info.after["all"].invalid == 0
    assert info.after["all"].min > q_poly.quality.min()
    hs.write(out, smoothed)
    back = pv.read(out)
    assert set(back.celltypes) == {42} and back.n_cells == len(native.cells("hexa_prism"))
    assert hs.read(out).blocks[0].faces.equals(read.blocks[0].faces)


def test_voxels_go_back_as_voxels_until_they_move(tmp_path):
    grid = pv.ImageData(dimensions=(4, 4, 4)).cast_to_unstructured_grid()
    src = tmp_path / "voxels.vtu"
    grid.save(src)
    mesh = hs.read(src)
    assert mesh.cell_types == ["hexahedron"] and hs.cell_quality(mesh)["hexahedron"].valid.all()
    hs.write(tmp_path / "same.vtu", mesh)  # read and written back: still voxels
    assert set(pv.read(tmp_path / "same.vtu").celltypes) == {pv.CellType.VOXEL}
    moved = distort_interior(mesh, 0.25, seed=1)
    with pytest.warns(UserWarning, match="written as hexahedra"):
        hs.write(tmp_path / "moved.vtu", hs.smooth_mesh(moved, "getme-simultaneous"))
    back = pv.read(tmp_path / "moved.vtu")
    assert set(back.celltypes) == {pv.CellType.HEXAHEDRON} and (vtk_volumes(back) > 0).all()
