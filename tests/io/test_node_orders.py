"""Node orders per format and writer, against gmsh's own Jacobians and VTK's scaled Jacobian.

gmsh lists prisms in VTK's wedge order in ``.msh`` files, but its ``.vtk`` export and
meshio's VTU writer (for meshes meshio did not read from VTK) list them mirrored:
VTK then finds every wedge inverted. hepsmooth reads all of them the same way.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hepsmooth as hs
from tests.helpers import vtk_scaled_jacobian


@pytest.fixture(scope="module")
def gmsh_files(tmp_path_factory):
    """A box of tets on top of one extruded layer of prisms (t3-style), written by gmsh as
    .msh 2.2, .msh 4.1 and .vtk; plus gmsh's own verdict on its prisms."""
    import gmsh

    d = tmp_path_factory.mktemp("gmsh")
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        g = gmsh.model.geo
        p = [g.addPoint(x, y, 0, 0.3) for x, y in ((0, 0), (1, 0), (1, 1), (0, 1))]
        lines = [g.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
        s = g.addPlaneSurface([g.addCurveLoop(lines)])
        layer = g.extrude([(2, s)], 0, 0, 0.3, numElements=[2], recombine=True)
        g.extrude([layer[0]], 0, 0, 0.5)  # tets above the prisms
        g.synchronize()
        gmsh.model.mesh.generate(3)
        prism = gmsh.model.mesh.getElementType("Prism", 1)
        local, _ = gmsh.model.mesh.getIntegrationPoints(prism, "Gauss1")
        _, det, _ = gmsh.model.mesh.getJacobians(prism, local)
        files = {}
        for name, version in (("msh22", 2.2), ("msh41", 4.1)):
            gmsh.option.setNumber("Mesh.MshFileVersion", version)
            files[name] = d / f"t.{name[:3]}{name[3:]}.msh"
            gmsh.write(str(files[name]))
        files["vtk"] = d / "t.vtk"
        gmsh.write(str(files["vtk"]))
    finally:
        gmsh.finalize()
    return files, det


def _read(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = hs.read(path)
    return mesh, [str(w.message) for w in caught]


def test_gmsh_finds_its_prisms_positive(gmsh_files):
    _, det = gmsh_files
    assert len(det) > 0 and (det > 0).all()


def test_every_gmsh_file_reads_to_the_same_valid_mesh(gmsh_files):
    files, det = gmsh_files
    reference, _ = _read(files["msh22"])
    wedges = len(reference.cells("wedge"))
    assert wedges and len(det) % wedges == 0 and len(reference.cells("tetra")) > 0
    for name, path in files.items():
        mesh, notes = _read(path)
        for t in ("wedge", "tetra"):
            np.testing.assert_array_equal(mesh.cells(t), reference.cells(t), err_msg=name)
        assert all((sj > 0).all() for sj in vtk_scaled_jacobian(mesh).values()), name
        assert all(c.valid.all() for c in hs.cell_quality(mesh, energy=False).values()), name
        assert (len(notes) == 1 and "gmsh" in notes[0]) if name == "vtk" else not notes


def test_meshio_vtu_of_a_gmsh_mesh_reads_back_valid(gmsh_files, tmp_path):
    import meshio

    reference, _ = _read(gmsh_files[0]["msh41"])
    m = meshio.read(gmsh_files[0]["msh41"])
    m.cell_sets = {}  # meshio 5.3.5 fails converting gmsh's sets for VTU (an IndexError)
    meshio.write(tmp_path / "m.vtu", m)
    mesh, notes = _read(tmp_path / "m.vtu")
    assert len(notes) == 1 and "meshio" in notes[0]
    np.testing.assert_array_equal(mesh.cells("wedge"), reference.cells("wedge"))
    # meshio writes a mesh it read from a VTU back in VTK's order: that one is not flipped
    meshio.write(tmp_path / "again.vtu", meshio.read(tmp_path / "m.vtu"))
    again, notes = _read(tmp_path / "again.vtu")
    np.testing.assert_array_equal(again.cells("wedge"), reference.cells("wedge"))
    assert (vtk_scaled_jacobian(again)["wedge"] > 0).all()
