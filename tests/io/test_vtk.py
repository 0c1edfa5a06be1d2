"""VTK files (.vtu 1.0 / 2.x, legacy .vtk): round trips, VTK-written and hand-written files.

Files written by hepsmooth are checked with VTK's own readers and pyvista (real
libraries, no mocks); files written by VTK directly and hand-written VTU 1.0 files
are read back by hepsmooth.
"""

from __future__ import annotations

import meshio
import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth import io
from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.io import MeshFileError
from hepsmooth.mesh import Mesh
from hepsmooth.mesh.generate import honeycomb

from ..helpers import (
    assert_same_mesh,
    heptahedron_faces,
    mixed_mesh,
    vtk_read,
    vtk_reference_cell,
    vtk_volumes,
    with_data,
)


@pytest.mark.parametrize("ext", [".vtu", ".vtk"])
def test_honeycomb_read_by_vtk(tmp_path, ext):
    from vtkmodules.util.numpy_support import vtk_to_numpy

    m = with_data(honeycomb(3, 3, 2))
    path = tmp_path / f"h{ext}"
    io.write(path, m)
    g = vtk_read(path)
    assert g.GetNumberOfCells() == m.num_cells == 7 * 18
    types = np.array([g.GetCellType(i) for i in range(g.GetNumberOfCells())])
    assert (types[:18] == 42).all() and (types[18:] == 14).all()
    np.testing.assert_array_equal(vtk_to_numpy(g.GetPoints().GetData()), m.points)
    assert g.GetCell(0).GetNumberOfFaces() == 7
    np.testing.assert_array_equal(
        vtk_to_numpy(g.GetCellData().GetArray("quality")), np.concatenate(m.cell_data["quality"])
    )
    assert vtk_to_numpy(g.GetFieldData().GetArray("tags")).tolist() == [3, 7]
    # Planar faces, convex cells: VTK's volumes equal hepsmooth's exactly.
    vol = vtk_volumes(g)
    np.testing.assert_allclose(vol[:18], hs.volume(m.elements("heptahedron")), rtol=1e-12)
    np.testing.assert_allclose(vol[18:], hs.volume(m.elements("pyramid")), rtol=1e-12)
    assert_same_mesh(io.read(path), m)


def test_distorted_honeycomb_volumes_by_pyvista(tmp_path):
    import pyvista as pv

    m = honeycomb(4, 4, 2, distort=0.3, seed=2)
    path = tmp_path / "d.vtu"
    io.write(path, m)
    grid = pv.read(path)
    assert grid.n_cells == m.num_cells
    vol = np.asarray(grid.compute_cell_sizes()["Volume"])
    ours = hs.volume(m.elements("heptahedron"))
    nh = len(ours)
    assert (vol > 0).all()
    # VTK tetrahedralises a polyhedron's points (their convex hull), so a cell with
    # a warped, partly concave base comes out at least as large as its true volume.
    assert (vol[:nh] >= ours * (1 - 1e-12)).all()
    np.testing.assert_allclose(vol[nh:], hs.volume(m.elements("pyramid")), rtol=1e-12)
    assert np.isclose(vol[:nh], ours, rtol=1e-12).any()  # the convex ones agree exactly


@pytest.mark.parametrize("ext", [".vtu", ".vtk"])
def test_mixed_mesh_round_trip_is_lossless(tmp_path, ext):
    m = mixed_mesh()
    path = tmp_path / f"mixed{ext}"
    io.write(path, m)
    back = io.read(path)
    assert back.cell_types == [
        "tetra",
        "pyramid",
        "polyhedron7",
        "wedge",
        "hexahedron",
        "heptahedron",
        "triangle",
    ]
    assert_same_mesh(back, m)
    vol = vtk_volumes(vtk_read(path))
    np.testing.assert_allclose(vol[:-1], m.cell_volumes()[:-1], rtol=1e-12)


def test_polyhedral_vtu_is_version_2(tmp_path):
    path = tmp_path / "h.vtu"
    io.write(path, honeycomb(1, 1, 1))
    header = path.read_bytes()[:200].decode("ascii", "replace")
    assert 'version="2.' in header


def test_vtk_written_heptahedra_any_face_order(tmp_path):
    """A VTU 2.x file written by VTK itself, faces in random order and direction."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import VTK_ID_TYPE, VTK_UNSIGNED_CHAR, vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkUnstructuredGrid
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter

    rng = np.random.default_rng(7)
    n = 20
    X = regular_pyramid(6, 1.0, 0.9) + 0.1 * rng.standard_normal((n, 7, 3))
    X[::3, :, 2] *= -1  # some mirrored: negatively oriented as given
    nodes = np.arange(7 * n).reshape(n, 7)
    faces = []
    for i, fs in enumerate(heptahedron_faces(nodes)):
        fs = [np.roll(f, rng.integers(len(f))) for f in fs]
        fs = [f[::-1] for f in fs] if i % 2 else fs
        faces.append([fs[j] for j in rng.permutation(7)])
    flat = [f for fs in faces for f in fs]

    def ids(a):
        return numpy_to_vtk(np.asarray(a, dtype=np.int64), deep=True, array_type=VTK_ID_TYPE)

    def cell_array(sizes, conn):
        ca = vtkCellArray()
        ca.SetData(ids(np.concatenate([[0], np.cumsum(sizes)])), ids(conn))
        return ca

    g = vtkUnstructuredGrid()
    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(X.reshape(-1, 3), deep=True))
    g.SetPoints(pts)
    types = numpy_to_vtk(np.full(n, 42, np.uint8), deep=True, array_type=VTK_UNSIGNED_CHAR)
    g.SetPolyhedralCells(
        types,
        cell_array(np.full(n, 7), nodes.ravel()),
        cell_array(np.full(n, 7), np.arange(7 * n)),
        cell_array([len(f) for f in flat], np.concatenate(flat)),
    )
    w = vtkXMLUnstructuredGridWriter()
    w.SetFileName(str(tmp_path / "vtk.vtu"))
    w.SetInputData(g)
    assert w.Write() == 1
    m = io.read(tmp_path / "vtk.vtu")
    assert m.cell_types == ["heptahedron"]
    H = m.elements()
    assert (hs.volume(H) > 0).all()
    np.testing.assert_array_equal(np.sort(m.cells("heptahedron"), axis=1), nodes)
    np.testing.assert_array_equal(m.cells("heptahedron")[:, 6], nodes[:, 6])


def vtu_1_0(path):
    """A hand-written VTU 1.0 file (pre-9.4 layout: ``faces``/``faceoffsets`` arrays)."""
    t = np.linspace(0, 2 * np.pi, 7)[:-1]
    pts = np.zeros((11, 3))
    pts[:6, 0], pts[:6, 1], pts[6, 2] = np.cos(t), np.sin(t), 0.9
    pts[7:] = [[3, 0, 0], [4, 0, 0], [3, 1, 0], [3, 0, 1]]
    # Heptahedron: a triangle first, triangles listed inward, the hexagon rotated and
    # clockwise seen from the apex (so the given cycle is negatively oriented).
    faces = [[0, 6, 1], [1, 0, 5, 4, 3, 2], [1, 6, 2], [2, 6, 3], [3, 6, 4], [4, 6, 5], [5, 6, 0]]
    stream = [len(faces)] + [v for f in faces for v in [len(f), *f]]

    def arr(values):
        return " ".join(map(str, values))

    path.write_text(
        f"""<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="11" NumberOfCells="2">
      <PointData>
        <DataArray type="Float64" Name="t" format="ascii">{arr(range(11))}</DataArray>
      </PointData>
      <CellData>
        <DataArray type="Float64" Name="q" format="ascii">0.5 0.25</DataArray>
      </CellData>
      <Points>
        <DataArray type="Float64" NumberOfComponents="3" format="ascii">
          {arr(pts.ravel())}
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">
          {arr([7, 8, 9, 10, *range(7)])}
        </DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">4 11</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">10 42</DataArray>
        <DataArray type="Int64" Name="faces" format="ascii">{arr(stream)}</DataArray>
        <DataArray type="Int64" Name="faceoffsets" format="ascii">-1 {len(stream)}</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"""
    )
    return pts


def test_read_vtu_1_0_mixed(tmp_path):
    pts = vtu_1_0(tmp_path / "old.vtu")
    m = io.read(tmp_path / "old.vtu")
    assert m.cell_types == ["tetra", "heptahedron"]
    # b0 = the hexagon's first node, walked the positive way round.
    assert m.cells("heptahedron").tolist() == [[1, 2, 3, 4, 5, 0, 6]]
    np.testing.assert_allclose(hs.volume(m.elements()), hs.volume(pts[:7]), rtol=1e-14)
    assert hs.volume(m.elements()) > 0
    assert [a.tolist() for a in m.cell_data["q"]] == [[0.5], [0.25]]
    assert m.point_data["t"].tolist() == list(range(11))


def test_read_meshio_written_polyhedra(tmp_path):
    """meshio writes polyhedra as VTU 0.1 with sorted connectivity: order from the faces."""
    m = honeycomb(2, 2, 1)
    hep = Mesh(m.points, [m.blocks[0]], cell_data={"q": [np.arange(4.0)]})
    meshio.write(tmp_path / "mio.vtu", hs.to_meshio(hep))
    assert 'version="0.1"' in (tmp_path / "mio.vtu").read_text()[:300]
    back = io.read(tmp_path / "mio.vtu")
    assert_same_mesh(back, hep)


def test_vtk_written_vtu_without_polyhedra(tmp_path):
    """A plain mesh written by VTK (pyvista): types, nodes and arrays come through."""
    import pyvista as pv

    pts, _ = vtk_reference_cell("wedge")
    grid = pv.UnstructuredGrid(np.array([6, 0, 1, 2, 3, 4, 5]), np.array([13]), pts)
    grid.cell_data["c"] = np.array([4.5])
    grid.save(tmp_path / "w.vtu")
    m = io.read(tmp_path / "w.vtu")
    assert m.cell_types == ["wedge"] and m.cells("wedge").tolist() == [list(range(6))]
    assert m.cell_data["c"][0].tolist() == [4.5]
    assert m.cell_volumes()[0] == pytest.approx(0.5)


def test_heptahedron_face_stream_written_hexagon_first(tmp_path):
    from vtkmodules.vtkCommonCore import vtkIdList

    m = honeycomb(1, 1, 1)
    io.write(tmp_path / "h.vtu", m)
    g = vtk_read(tmp_path / "h.vtu")
    stream = vtkIdList()
    g.GetFaceStream(0, stream)
    s = [stream.GetId(i) for i in range(stream.GetNumberOfIds())]
    assert s[0] == 7 and s[1] == 6  # 7 faces, the first a hexagon
    expected, _ = CELL_TYPES["heptahedron"].face_stream
    assert s[2:8] == m.cells("heptahedron")[0, expected[:6]].tolist()


@pytest.mark.parametrize("ext", [".vtu", ".vtk"])
def test_truncated_vtk_files(tmp_path, ext):
    full = tmp_path / f"full{ext}"
    io.write(full, honeycomb(2, 2, 2))
    data = full.read_bytes()
    cut = tmp_path / f"cut{ext}"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(MeshFileError, match="cannot read"):
        io.read(cut)


def test_vtk_error_codes_have_their_text():
    """The fallback message when VTK reported an error code but no text (VTK 9.7 moved
    vtkErrorCode to vtkCommonMisc; the old import raised ImportError)."""
    from vtkmodules.vtkCommonMisc import vtkErrorCode

    from hepsmooth.io.vtk import _error_text

    code = vtkErrorCode.FileFormatError
    assert _error_text(code) == vtkErrorCode.GetStringFromErrorCode(code) != ""
