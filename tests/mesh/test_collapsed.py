"""Collapsed cells (repeated node ids) are the cell they really are (docs/spec.md §4.4)."""

from __future__ import annotations

import meshio
import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.collapsed import recognise
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.methods import MESH_METHODS, METHODS
from hepsmooth.testing import reference_mesh as rm
from hepsmooth.testing.samples import layered_block

from ..helpers import vtk_scaled_jacobian

#: How exporters write the lower cells as higher ones: stored type, slot pattern, real type.
COLLAPSES = [
    ("hexahedron", (0, 1, 2, 2, 4, 5, 6, 6), "wedge"),  # Tecplot's brick wedge
    ("hexahedron", (0, 1, 2, 3, 4, 4, 4, 4), "pyramid"),
    ("hexahedron", (0, 1, 2, 2, 4, 4, 4, 4), "tetra"),
    ("wedge", (0, 1, 2, 3, 3, 3), "tetra"),
    ("pyramid", (0, 1, 2, 2, 4), "tetra"),
]


def stored_as(cells: np.ndarray, name: str, pattern: tuple[int, ...]) -> np.ndarray:
    """``cells`` of their real type rewritten as ``name`` cells with the repeats of ``pattern``."""
    target, slots = recognise(name, pattern)
    assert target in CELL_TYPES
    out = np.empty((len(cells), len(pattern)), dtype=np.int64)
    out[:, list(slots)] = cells
    first = np.array(pattern)
    return out[:, first]


@pytest.mark.parametrize(("name", "pattern", "real"), COLLAPSES)
def test_recognised_as_the_real_type_with_the_same_volume(name, pattern, real):
    target, slots = recognise(name, pattern)
    assert target == real
    X = CELL_TYPES[name].best(1.0)
    stored = hs.Mesh(X, [hs.CellBlock(name, np.array([pattern]))])  # node ids repeat
    as_real = hs.Mesh(X, [hs.CellBlock(real, np.array([slots]))])
    vol = stored.cell_volumes()[0]
    assert vol > 0 and vol == pytest.approx(as_real.cell_volumes()[0], rel=1e-12)
    cq = hs.cell_quality(stored)
    assert list(cq) == [real] and cq[real].valid.all()


@pytest.mark.parametrize(
    "pattern", [(0, 0, 2, 2, 4, 4, 6, 6), (0, 1, 2, 3, 0, 1, 2, 3), (0, 1, 2, 3, 4, 5, 6, 4)]
)
def test_flat_and_knife_cells_are_no_table_type(pattern):
    assert recognise("hexahedron", pattern) is None


@pytest.fixture(scope="module")
def wedges():
    """A distorted block of wedges and the same mesh with every wedge stored as a hexahedron
    ``(0, 1, 2, 2, 3, 4, 5, 5)``."""
    mesh = distort_interior(layered_block(4, ("wedge",) * 4), 0.3, seed=2)
    w = mesh.cells("wedge")
    bricks = stored_as(w, "hexahedron", (0, 1, 2, 2, 4, 5, 6, 6))
    return mesh, hs.Mesh(mesh.points, [hs.CellBlock("hexahedron", bricks)])


def test_quality_and_boundary_are_those_of_the_real_cells(wedges):
    mesh, bricks = wedges
    real, stored = hs.cell_quality(mesh)["wedge"], hs.cell_quality(bricks)
    assert list(stored) == ["wedge"]
    np.testing.assert_array_equal(stored["wedge"].quality, real.quality)
    np.testing.assert_array_equal(stored["wedge"].cells, np.arange(len(real.quality)))
    assert stored["wedge"].valid.all()
    np.testing.assert_array_equal(bricks.boundary_nodes(), mesh.boundary_nodes())
    # judged as hexahedra, every one would have a zero corner
    X = bricks.points[bricks.cells("hexahedron")]
    assert (rm.corner_determinants(X, "hexahedron") <= 0).any(axis=1).all()


@pytest.mark.parametrize("method", list(MESH_METHODS))
def test_smoothing_collapsed_cells_is_smoothing_the_real_ones(wedges, method):
    mesh, bricks = wedges
    kw = {"max_steps": 2000} if "sequential" in METHODS[method].phases else {}
    expected = hs.smooth_mesh(mesh, method, **kw)
    got, info = hs.smooth_mesh(bricks, method, return_info=True, **kw)
    np.testing.assert_array_equal(got.points, expected.points)
    np.testing.assert_array_equal(got.cells("hexahedron"), bricks.cells("hexahedron"))
    assert info.after["all"].invalid == 0
    assert (vtk_scaled_jacobian(expected)["wedge"] > 0).all()


@pytest.mark.parametrize("suffix", [".vtu", ".msh", ".vtk"])
def test_written_back_with_the_original_node_lists(wedges, tmp_path, suffix):
    _, bricks = wedges
    out = tmp_path / f"bricks{suffix}"
    hs.io.write(out, hs.smooth_mesh(bricks, "getme-simultaneous"))
    back = meshio.read(out)
    np.testing.assert_array_equal(back.cells_dict["hexahedron"], bricks.cells("hexahedron"))
