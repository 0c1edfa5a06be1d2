"""The round-trip matrix (issue 12): for every format that can hold a mixed volume mesh,
what comes in goes out after ``smooth`` (cells, tags, point and cell data, point dtype),
only the coordinates move, and the format's own tool opens the result.

Formats measured (meshio 5.3.5) but not in the matrix: ``.ugrid`` (meshio cannot read its
own file back), ``.h5m`` (meshio's writer fails on cell data), ``.e``/``.exo`` (needs
netCDF4), surface formats (refused for volume meshes, ``test_fidelity.py``).
"""

from __future__ import annotations

import meshio
import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.testing.samples import layered_block

#: Extension -> how its own tool opens a file (``None``: meshio, the reference reader there).
MIXED_FORMATS = {
    ".vtu": "vtk",
    ".vtk": "vtk",
    ".msh": "gmsh",
    ".xdmf": None,
    ".med": "h5py",
    ".mesh": None,
    ".vol": None,
    ".bdf": None,
    ".f3grid": None,
    ".su2": None,
    ".cgns": "h5py",
    ".avs": None,
    ".dat": None,
    ".post": None,
}


def sample(kinds=("hexahedron", "hexahedron", "transition", "tetra", "tetra")) -> hs.Mesh:
    m = distort_interior(layered_block(3, kinds), 0.3, seed=1)
    m.point_data = {"temperature": np.linspace(0.0, 1.0, m.num_points)}
    m.cell_data = {
        "material": [np.full(len(b), i + 1, dtype=np.int64) for i, b in enumerate(m.blocks)]
    }
    return m


def opened_by_its_tool(path, tool) -> int:
    """Cells (or nodes) the format's own tool sees in ``path``."""
    if tool == "vtk":
        import pyvista as pv

        return pv.read(path).n_cells
    if tool == "gmsh":
        import gmsh

        gmsh.initialize(readConfigFiles=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.open(str(path))
            return sum(len(t) for t in gmsh.model.mesh.getElements(3)[1])
        finally:
            gmsh.finalize()
    if tool == "h5py":
        import h5py

        with h5py.File(path, "r") as f:
            return len(list(f.keys()))
    return sum(len(c.data) for c in meshio.read(path).cells)


def same_data(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, list):
            assert len(x) == len(y)
            for u, v in zip(x, y, strict=True):
                np.testing.assert_array_equal(np.asarray(u), np.asarray(v))
        else:
            np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=0, atol=1e-12)


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("ext", list(MIXED_FORMATS))
def test_what_comes_in_goes_out(tmp_path, ext):
    first, second = tmp_path / f"first{ext}", tmp_path / f"second{ext}"
    hs.write(first, sample())
    m1 = hs.read(first)
    hs.write(second, hs.smooth_mesh(m1, "getme-simultaneous", regions=False))
    m2 = hs.read(second)
    assert [(b.type, len(b)) for b in m2.blocks] == [(b.type, len(b)) for b in m1.blocks]
    for a, b in zip(m1.blocks, m2.blocks, strict=True):
        np.testing.assert_array_equal(a.cells, b.cells)
    same_data(m1.point_data, m2.point_data)
    same_data(m1.cell_data, m2.cell_data)
    assert m2.file_info.points_dtype == m1.file_info.points_dtype
    assert not np.array_equal(m1.points, m2.points)  # the interior moved...
    b = m1.boundary_nodes()
    np.testing.assert_array_equal(m2.points[b], m1.points[b])  # ...the boundary did not
    assert opened_by_its_tool(second, MIXED_FORMATS[ext]) > 0


def test_abaqus_round_trip_of_hexahedra(tmp_path):
    first, second = tmp_path / "first.inp", tmp_path / "second.inp"
    hs.write(first, sample(("hexahedron",) * 3))
    m1 = hs.read(first)
    hs.write(second, hs.smooth_mesh(m1, "getme-simultaneous"))
    m2 = hs.read(second)
    np.testing.assert_array_equal(m2.cells("hexahedron"), m1.cells("hexahedron"))
    assert not np.array_equal(m1.points, m2.points)
    assert len(meshio.read(second).cells_dict["hexahedron"]) == len(m1.cells("hexahedron"))


@pytest.mark.parametrize("ext", [".vtu", ".vtk", ".xdmf"])
def test_float32_coordinates_stay_float32(tmp_path, ext):
    first, second = tmp_path / f"first{ext}", tmp_path / f"second{ext}"
    hs.write(first, sample(), points_dtype="float32")
    m1 = hs.read(first)
    assert m1.file_info.points_dtype == "float32"
    hs.write(second, hs.smooth_mesh(m1, "getme-simultaneous", regions=False))
    if ext == ".xdmf":  # the format's own reader sees float32
        assert meshio.read(second).points.dtype == np.float32
    else:
        import pyvista as pv

        assert pv.read(second).points.dtype == np.float32
    assert hs.read(second).file_info.points_dtype == "float32"
