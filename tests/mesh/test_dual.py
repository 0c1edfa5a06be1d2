"""The median-dual polyhedral mesh of a tet mesh (issue 13, item 5)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.dual import median_dual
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
