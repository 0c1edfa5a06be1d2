"""File I/O: VTK (.vtu 1.0 / 2.x, legacy .vtk), meshio formats, .npy/.npz batches, errors.

Files written by hepsmooth are checked with VTK's own readers and pyvista (real
libraries, no mocks); files written by VTK directly and hand-written VTU 1.0 files
are read back by hepsmooth.
"""

import os
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest
from _meshcases import heptahedron_faces, pentagonal_bipyramid, unit_cells, vtk_reference_cell

import hepsmooth as hs
from hepsmooth import io
from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.io import MeshFileError
from hepsmooth.mesh import CellBlock, Mesh
from hepsmooth.mesh.generate import honeycomb
from hepsmooth.mesh.polyfaces import PolyFaces


def with_data(m):
    """``m`` with point, cell and field data of several shapes and dtypes."""
    rng = np.random.default_rng(0)
    m.point_data = {"temperature": rng.random(m.num_points), "v": rng.random((m.num_points, 3))}
    m.cell_data = {
        "quality": [rng.random(len(b)) for b in m.blocks],
        "material": [np.full(len(b), i, dtype=np.int32) for i, b in enumerate(m.blocks)],
    }
    m.field_data = {"tags": np.array([3, 7]), "scale": np.array([0.5])}
    return m


def mixed_mesh():
    """Every table type, a heptahedron, a non-pyramid polyhedron and a surface triangle."""
    m = unit_cells()
    bip, faces = pentagonal_bipyramid()
    off = m.num_points
    pf = PolyFaces.from_lists([[np.array(f) + off for f in faces]])
    blocks = [
        *m.blocks[:2],
        CellBlock("polyhedron7", np.arange(off, off + 7)[None], pf),
        *m.blocks[2:],
        CellBlock("triangle", [[0, 1, 2]]),
    ]
    return with_data(Mesh(np.vstack([m.points, bip + np.array([0.0, 10.0, 0.0])]), blocks))


def assert_same_mesh(a, b, data=True):
    assert [(x.type, len(x)) for x in a.blocks] == [(x.type, len(x)) for x in b.blocks]
    np.testing.assert_array_equal(a.points, b.points)
    for x, y in zip(a.blocks, b.blocks, strict=True):
        np.testing.assert_array_equal(x.cells, y.cells)
        assert (x.faces is None) == (y.faces is None)
        if x.faces is not None:
            assert x.faces.equals(y.faces)
    if data:
        assert a.point_data.keys() == b.point_data.keys()
        for k in a.point_data:
            np.testing.assert_array_equal(a.point_data[k], b.point_data[k])
        assert a.cell_data.keys() == b.cell_data.keys()
        for k in a.cell_data:
            for x, y in zip(a.cell_data[k], b.cell_data[k], strict=True):
                np.testing.assert_array_equal(x, y)
        assert a.field_data.keys() == b.field_data.keys()
        for k in a.field_data:
            np.testing.assert_array_equal(a.field_data[k], b.field_data[k])


def vtk_read(path):
    """A file through VTK's own reader: ``vtkUnstructuredGrid``."""
    if str(path).endswith(".vtu"):
        from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader as Reader
    else:
        from vtkmodules.vtkIOLegacy import vtkUnstructuredGridReader as Reader
    r = Reader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def vtk_volumes(grid):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkCellSizeFilter

    f = vtkCellSizeFilter()
    f.SetInputData(grid)
    f.Update()
    return vtk_to_numpy(f.GetOutput().GetCellData().GetArray("Volume"))


def no_temp_files(directory):
    return [p.name for p in Path(directory).iterdir() if ".tmp" in p.name] == []


# -- VTK round trips ---------------------------------------------------------------------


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


# -- meshio formats ----------------------------------------------------------------------


def test_msh_round_trip_of_the_pyramids(tmp_path):
    m = honeycomb(3, 3, 2)
    pyr = Mesh(m.points, [m.blocks[1]])
    pyr.point_data = {"temperature": np.linspace(0, 1, pyr.num_points)}
    pyr.cell_data = {"quality": [hs.mean_ratio(pyr.elements("pyramid"))]}
    path = tmp_path / "p.msh"
    io.write(path, pyr)
    back = io.read(path)
    assert back.cell_types == ["pyramid"]
    np.testing.assert_array_equal(back.cells("pyramid"), pyr.cells("pyramid"))
    np.testing.assert_allclose(back.points, pyr.points)
    np.testing.assert_allclose(back.point_data["temperature"], pyr.point_data["temperature"])
    np.testing.assert_allclose(back.cell_data["quality"][0], pyr.cell_data["quality"][0])


def test_to_meshio_for_non_polyhedral_meshes(tmp_path):
    m = mixed_mesh()
    # meshio's VTU writer permutes wedges (see test_wedges_keep_vtk_node_order): left out.
    plain = Mesh(
        m.points,
        [b for b in m.blocks if b.faces is None and b.type not in ("heptahedron", "wedge")],
        point_data=m.point_data,
    )
    plain.cell_data = {"quality": [np.arange(len(b), dtype=float) for b in plain.blocks]}
    meshio.write(tmp_path / "plain.vtu", hs.to_meshio(plain))  # meshio's own VTU writer
    back = io.read(tmp_path / "plain.vtu")
    assert back.cell_types == plain.cell_types
    for t in plain.cell_types:
        np.testing.assert_array_equal(back.cells(t), plain.cells(t))
    np.testing.assert_array_equal(back.point_data["temperature"], m.point_data["temperature"])
    assert [a.tolist() for a in back.cell_data["quality"]] == [[0.0]] * len(plain.blocks)
    again = hs.from_meshio(meshio.read(tmp_path / "plain.vtu"))
    assert again.cell_types == plain.cell_types


def test_wedges_keep_vtk_node_order(tmp_path):
    """VTK 9.7's positive wedge is its parametric cell, (0, 1, 2) counter-clockwise seen
    from (3, 4, 5): gmsh's prism has the same order, so hepsmooth maps meshio wedges
    one to one. (meshio's own VTU writer swaps nodes 1/2 and 4/5, inverting them.)"""
    pts, _ = vtk_reference_cell("wedge")
    m = Mesh(pts, [CellBlock("wedge", [list(range(6))])])
    assert m.cell_volumes()[0] == pytest.approx(0.5)
    io.write(tmp_path / "w.msh", m)
    back = io.read(tmp_path / "w.msh")
    assert back.cells("wedge").tolist() == [list(range(6))]
    io.write(tmp_path / "w.vtu", back)
    assert vtk_volumes(vtk_read(tmp_path / "w.vtu"))[0] == pytest.approx(0.5)
    meshio.write(tmp_path / "meshio.vtu", hs.to_meshio(m))
    assert vtk_volumes(vtk_read(tmp_path / "meshio.vtu"))[0] == pytest.approx(-0.5)


def test_medit_round_trip_mixed_table_types(tmp_path):
    m = unit_cells()
    table = Mesh(m.points, [b for b in m.blocks if b.type in ("tetra", "pyramid", "hexahedron")])
    io.write(tmp_path / "t.mesh", table)
    back = io.read(tmp_path / "t.mesh")
    for t in table.cell_types:
        np.testing.assert_array_equal(back.cells(t), table.cells(t))


# -- batches ---------------------------------------------------------------------------


@pytest.mark.parametrize("ext", [".npy", ".npz"])
def test_batch_round_trip(tmp_path, ext):
    X = regular_pyramid(6) + np.random.default_rng(0).random((5, 7, 3))
    io.write(tmp_path / f"b{ext}", X)
    Y = io.read(tmp_path / f"b{ext}")
    np.testing.assert_array_equal(X, Y)
    assert Y.shape == (5, 7, 3)


def test_npz_keys(tmp_path):
    X = np.random.default_rng(0).random((3, 7, 3))
    np.savez(tmp_path / "one.npz", anything=X)
    np.testing.assert_array_equal(io.read(tmp_path / "one.npz"), X)
    np.savez(tmp_path / "two.npz", elements=X, other=X[:1])
    np.testing.assert_array_equal(io.read(tmp_path / "two.npz"), X)
    np.savez(tmp_path / "bad.npz", a=X, b=X)
    with pytest.raises(MeshFileError, match="'elements' or a single array"):
        io.read(tmp_path / "bad.npz")
    np.save(tmp_path / "shape.npy", np.zeros((3, 7)))
    with pytest.raises(MeshFileError, match="shape"):
        io.read(tmp_path / "shape.npy")


def test_batch_and_mesh_conversions(tmp_path):
    m = honeycomb(2, 1, 1)
    hep = Mesh(m.points, [m.blocks[0]])
    io.write(tmp_path / "h.npy", hep)
    np.testing.assert_array_equal(io.read(tmp_path / "h.npy"), hep.elements())
    with pytest.raises(MeshFileError, match="one pyramid-family cell type"):
        io.write(tmp_path / "m.npy", m)
    assert not (tmp_path / "m.npy").exists()
    io.write(tmp_path / "h.vtu", hep.elements())  # a batch to a mesh format
    assert io.read(tmp_path / "h.vtu").num_cells == 2


# -- errors ------------------------------------------------------------------------------


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="no such file"):
        io.read("/nonexistent/x.vtu")


@pytest.mark.parametrize("ext", [".vtu", ".vtk", ".msh", ".npy", ".npz"])
def test_corrupt_files(tmp_path, ext, capfd):
    path = tmp_path / f"bad{ext}"
    path.write_bytes(b"this is not a mesh\n\x00\x01")
    with pytest.raises(MeshFileError, match=f"cannot read {path}"):
        io.read(path)
    assert "ERR" not in capfd.readouterr().err  # VTK's console noise is captured


@pytest.mark.parametrize("ext", [".vtu", ".vtk"])
def test_truncated_vtk_files(tmp_path, ext):
    full = tmp_path / f"full{ext}"
    io.write(full, honeycomb(2, 2, 2))
    data = full.read_bytes()
    cut = tmp_path / f"cut{ext}"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(MeshFileError, match="cannot read"):
        io.read(cut)


def test_empty_file_and_directory(tmp_path):
    (tmp_path / "e.vtu").write_bytes(b"")
    with pytest.raises(MeshFileError, match="empty"):
        io.read(tmp_path / "e.vtu")
    (tmp_path / "d.vtu").mkdir()
    with pytest.raises(MeshFileError, match="directory"):
        io.read(tmp_path / "d.vtu")


def test_unsupported_extension(tmp_path):
    (tmp_path / "x.foo").write_text("hello")
    with pytest.raises(MeshFileError, match=r"unsupported file extension \.foo.*\.vtu"):
        io.read(tmp_path / "x.foo")
    with pytest.raises(MeshFileError, match="unsupported file extension"):
        io.write(tmp_path / "y.foo", honeycomb(1, 1, 1))
    assert not (tmp_path / "y.foo").exists()
    assert ".msh" in io.supported_extensions() and ".vtu" in io.supported_extensions(True)


def test_polyhedra_to_msh_refused_without_output(tmp_path):
    path = tmp_path / "h.msh"
    with pytest.raises(MeshFileError, match=r"heptahedron.*\.vtu or \.vtk"):
        io.write(path, honeycomb(1, 1, 1))
    assert list(tmp_path.iterdir()) == []


def test_unstorable_cell_type_refused_without_output(tmp_path):
    m = honeycomb(1, 1, 1)
    with pytest.raises(MeshFileError, match="cannot store pyramid"):
        io.write(tmp_path / "p.inp", Mesh(m.points, [m.blocks[1]]))
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "keep.vtu"
    io.write(path, honeycomb(1, 1, 1))
    before = path.read_bytes()
    m = honeycomb(1, 1, 1)
    m.point_data = {"bad": np.array(["x"] * (m.num_points - 1))}  # wrong length
    with pytest.raises(ValueError, match="point_data 'bad'"):
        io.write(path, m)
    assert path.read_bytes() == before
    assert no_temp_files(tmp_path)


def test_write_into_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        io.write(tmp_path / "nope" / "h.vtu", honeycomb(1, 1, 1))


def test_written_file_permissions_follow_umask(tmp_path):
    path = tmp_path / "p.vtu"
    io.write(path, honeycomb(1, 1, 1))
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask


def test_import_hepsmooth_does_not_import_vtk():
    modules = "hepsmooth, hepsmooth.io, hepsmooth.mesh.generate, hepsmooth.testing.samples"
    code = (
        f"import sys, {modules};"
        "bad = [m for m in sys.modules if m.startswith(('vtk', 'vtkmodules', 'meshio', 'numba'))];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_reading_and_writing_compile_no_kernel(tmp_path):
    """Reading and writing VTU, legacy VTK and meshio formats never imports a numba kernel."""
    sample = Path(__file__).resolve().parents[1] / "data" / "honeycomb_distorted.vtu"
    code = (
        "import sys, hepsmooth as hs;"
        f"m = hs.read({str(sample)!r});"
        f"[hs.write({str(tmp_path)!r} + '/out' + e, m) for e in ('.vtu', '.vtk')];"
        f"hs.read({str(tmp_path)!r} + '/out.vtk');"
        f"t = hs.Mesh(m.points, [b for b in m.blocks if b.type == 'pyramid']);"
        f"hs.write({str(tmp_path)!r} + '/out.msh', t); hs.read({str(tmp_path)!r} + '/out.msh');"
        "bad = [k for k in sys.modules if k.startswith(('numba', 'hepsmooth.kernels'))];"
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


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
