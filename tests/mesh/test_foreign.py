"""smooth_mesh takes meshio meshes and pyvista/VTK grids and returns the same kind."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from tests.helpers import SAMPLE


@pytest.fixture(scope="module")
def expected():
    return hs.smooth_mesh(hs.read(SAMPLE), "getme-simultaneous")


def test_meshio_in_meshio_out(expected):
    import meshio

    mesh = hs.read(SAMPLE)
    pyramids = hs.Mesh(mesh.points, [b for b in mesh.blocks if b.type == "pyramid"])
    m = hs.to_meshio(pyramids)
    m.point_data["temperature"] = np.arange(len(m.points), dtype=float)
    out = hs.smooth_mesh(m, "getme-simultaneous")
    assert isinstance(out, meshio.Mesh)
    ours = hs.smooth_mesh(hs.from_meshio(m), "getme-simultaneous")
    np.testing.assert_array_equal(out.points, ours.points)
    np.testing.assert_array_equal(out.cells_dict["pyramid"], m.cells_dict["pyramid"])
    np.testing.assert_array_equal(out.point_data["temperature"], m.point_data["temperature"])
    assert not np.array_equal(out.points, m.points)  # the input is not modified...
    np.testing.assert_array_equal(m.points, pyramids.points)  # ...and stays as it was


def test_pyvista_in_pyvista_out(expected):
    import pyvista as pv

    grid = pv.read(SAMPLE)
    grid.cell_data["weight"] = np.arange(grid.n_cells)  # not a region name
    out, info = hs.smooth_mesh(grid, "getme-simultaneous", return_info=True)
    assert isinstance(out, pv.UnstructuredGrid) and info.after["all"].invalid == 0
    np.testing.assert_array_equal(np.asarray(out.points), expected.points)
    np.testing.assert_array_equal(out.cell_data["weight"], np.arange(grid.n_cells))
    np.testing.assert_array_equal(np.asarray(grid.points), hs.read(SAMPLE).points)


def test_vtk_grid_in_vtk_grid_out(expected):
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(SAMPLE))
    reader.Update()
    out = hs.smooth_mesh(reader.GetOutput(), "getme-simultaneous")
    assert out.IsA("vtkUnstructuredGrid") and type(out).__module__.startswith("vtkmodules")
    assert hs.cell_quality(out)["heptahedron"].valid.all()


def test_anything_else_is_named():
    with pytest.raises(TypeError, match=r"meshio\.Mesh.*pyvista/VTK.*got numpy\.ndarray"):
        hs.smooth_mesh(np.zeros((4, 3)))
