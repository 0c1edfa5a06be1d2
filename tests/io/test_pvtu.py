"""VTK's parallel unstructured format (issue 14, item 3): .pvtu summaries and .vtu pieces."""

from __future__ import annotations

import os

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.io import MeshFileError
from hepsmooth.mesh.partition import cell_centroids, merge, piece, rcb

from ..helpers import ROOT, assert_user_error, run, vtk_volumes

pv = pytest.importorskip("pyvista")


def _mixed() -> hs.Mesh:
    """Heptahedra, pyramids and general polyhedra side by side, with point and cell data."""
    honey = hs.honeycomb(4, 4, 3, distort=0.2, seed=1)
    dual = hs.read(ROOT / "data" / "dual_sphere.vtu")
    from tests.mesh.test_prisms import _union

    m = _union(honey, hs.Mesh(dual.points + 10.0, dual.blocks))
    rng = np.random.default_rng(0)
    m.point_data = {"t": rng.random(m.num_points), "v": rng.random((m.num_points, 3))}
    m.cell_data = {
        "material": [np.full(len(b), i, dtype=np.int32) for i, b in enumerate(m.blocks)]
    }
    return m


def _same(a: hs.Mesh, b: hs.Mesh) -> None:
    np.testing.assert_array_equal(a.points, b.points)
    assert [x.type for x in a.blocks] == [x.type for x in b.blocks]
    for x, y in zip(a.blocks, b.blocks, strict=True):
        np.testing.assert_array_equal(x.cells, y.cells)
        assert (x.faces is None) == (y.faces is None) and (
            x.faces is None or x.faces.equals(y.faces)
        )
    assert sorted(a.point_data) == sorted(b.point_data)
    for k in a.point_data:
        np.testing.assert_array_equal(a.point_data[k], b.point_data[k])
    for k in a.cell_data:
        for x, y in zip(a.cell_data[k], b.cell_data[k], strict=True):
            np.testing.assert_array_equal(x, y)


def test_pieces_merge_back_exactly():
    m = _mixed()
    part = rcb(cell_centroids(m), 5)
    counts = np.bincount(part)
    assert len(counts) == 5 and counts.max() - counts.min() <= 1  # balanced
    _same(merge([piece(m, part, p) for p in range(5)]), m)


def test_a_pvtu_round_trips_and_vtk_reads_it(tmp_path):
    m = _mixed()
    out = tmp_path / "mixed.pvtu"
    hs.write(out, m, pieces=3)
    assert sorted(os.listdir(tmp_path / "mixed")) == [f"mixed_{i}.vtu" for i in range(3)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mixed", "mixed.pvtu"]
    grid = pv.read(out)  # VTK's vtkXMLPUnstructuredGridReader: every piece, points repeated
    assert grid.n_cells == m.num_cells and set(grid.celltypes) == {14, 42}
    hs.write(tmp_path / "single.vtu", m)  # VTK's polyhedron volume is its hull's: compare VTK
    expected = vtk_volumes(pv.read(tmp_path / "single.vtu")).sum()
    assert vtk_volumes(grid).sum() == pytest.approx(expected, rel=1e-12)
    back = hs.read(out)
    _same(back, m)
    assert back.file_info.format == "pvtu" and back.file_info.pieces == 3
    hs.write(tmp_path / "again.pvtu", back)  # as many pieces as it was read with
    assert len(os.listdir(tmp_path / "again")) == 3


def test_a_pvtu_that_vtk_wrote_without_global_ids():
    """Pieces without GlobalNodeIds are joined by merging points with equal coordinates."""
    from vtkmodules.vtkFiltersParallel import vtkExtractUnstructuredGridPiece
    from vtkmodules.vtkIOParallelXML import vtkXMLPUnstructuredGridWriter

    from hepsmooth.io.vtk import mesh_to_grid

    m = hs.honeycomb(4, 4, 3, distort=0.2)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        extract = vtkExtractUnstructuredGridPiece()
        extract.SetInputData(mesh_to_grid(m))
        w = vtkXMLPUnstructuredGridWriter()
        w.SetInputConnection(extract.GetOutputPort())
        w.SetFileName(os.path.join(d, "v.pvtu"))
        w.SetNumberOfPieces(3)
        w.SetStartPiece(0)
        w.SetEndPiece(2)
        w.SetUseSubdirectory(True)
        assert w.Write() == 1
        back = hs.read(os.path.join(d, "v.pvtu"))
    assert back.num_points == m.num_points and back.num_cells == m.num_cells
    # vtkExtractUnstructuredGridPiece hands the writer float32 points (file_info says so)
    assert back.file_info.points_dtype == "float32"
    np.testing.assert_allclose(np.sort(back.cell_volumes()), np.sort(m.cell_volumes()), rtol=1e-5)


def test_smooth_into_and_from_a_pvtu(tmp_path):
    src = ROOT / "data" / "honeycomb_distorted.vtu"
    proc = run("smooth", str(src), str(tmp_path / "s.pvtu"), "--pieces", "4")
    assert proc.returncode == 0, proc.stderr
    assert len(os.listdir(tmp_path / "s")) == 4
    single = hs.smooth_mesh(hs.read(src))
    np.testing.assert_array_equal(hs.read(tmp_path / "s.pvtu").points, single.points)
    proc = run("quality", str(tmp_path / "s.pvtu"))
    assert proc.returncode == 0, proc.stderr


def test_bad_pvtu_files(tmp_path):
    hs.write(tmp_path / "m.pvtu", hs.honeycomb(2, 2, 1), pieces=2)
    os.remove(tmp_path / "m" / "m_1.vtu")
    with pytest.raises(MeshFileError, match="missing piece"):
        hs.read(tmp_path / "m.pvtu")
    (tmp_path / "x.pvtu").write_text("<VTKFile type='UnstructuredGrid'/>")
    with pytest.raises(MeshFileError, match="not a PVTU file"):
        hs.read(tmp_path / "x.pvtu")
    (tmp_path / "y.pvtu").write_text("not xml")
    proc = run("quality", str(tmp_path / "y.pvtu"))
    assert_user_error(proc, "y.pvtu", "PVTU")
    with pytest.raises(ValueError, match="pieces must be a whole number"):
        hs.write(tmp_path / "z.pvtu", hs.honeycomb(2, 2, 1), pieces=0)
    assert not (tmp_path / "z.pvtu").exists() and not (tmp_path / "z").exists()
