"""VTK as an independent oracle: Verdict's tet ``shape`` quality is the mean ratio (docs/spec.md
§2.3), and its scaled Jacobian judges every mesh cell a solver would reject.

Used by the tests (``tests/elements/test_vtk_oracle.py``) and the benchmarks
(``benchmarks/compare_elements.py``); imports VTK only when called.
"""

from __future__ import annotations

import numpy as np


def vtk_tet_grid(T: np.ndarray):
    """A ``vtkUnstructuredGrid`` of the tets ``T (M, 4, 3)`` (nodes not shared)."""
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

    m = len(T)
    points = vtk.vtkPoints()
    points.SetData(numpy_to_vtk(T.reshape(-1, 3).astype(np.float64), deep=True))
    offsets = numpy_to_vtkIdTypeArray(np.arange(0, 4 * m + 1, 4, dtype=np.int64), deep=True)
    connectivity = numpy_to_vtkIdTypeArray(np.arange(4 * m, dtype=np.int64), deep=True)
    cells = vtk.vtkCellArray()
    cells.SetData(offsets, connectivity)
    grid = vtk.vtkUnstructuredGrid()
    grid.SetPoints(points)
    grid.SetCells(vtk.VTK_TETRA, cells)
    return grid


def vtk_shape(grid) -> np.ndarray:
    """VTK's (Verdict's) tet ``shape`` quality of every cell of ``grid``: the mean ratio."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy

    q = vtk.vtkMeshQuality()  # a new filter per call: a reused one would not re-execute
    q.SetInputData(grid)
    q.SetTetQualityMeasureToShape()
    q.Update()
    return vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))


def vtk_tet_shape(T: np.ndarray) -> np.ndarray:
    """VTK's ``shape`` quality of the tets ``T (M, 4, 3)``."""
    return vtk_shape(vtk_tet_grid(T))


#: VTK's setter prefix of each fixed-node type (``Set<prefix>QualityMeasureTo<measure>``).
VTK_MEASURE_PREFIX = {"tetra": "Tet", "pyramid": "Pyramid", "wedge": "Wedge", "hexahedron": "Hex"}


def vtk_quality(mesh, measure: str) -> dict[str, np.ndarray]:
    """VTK's (Verdict's) ``measure`` (e.g. ``"ScaledJacobian"``, ``"Shape"``) of every cell of
    the fixed-node types, by type, computed on VTK's own grid of the mesh."""
    import pyvista as pv
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkMeshQuality

    from ..io.vtk_types import vtk_id_of

    out = {}
    for name, prefix in VTK_MEASURE_PREFIX.items():
        if name not in mesh.cell_types:
            continue
        cells = mesh.cells(name)
        k = cells.shape[1]
        conn = np.hstack([np.full((len(cells), 1), k), cells]).ravel()
        types = np.full(len(cells), vtk_id_of(name), dtype=np.uint8)
        grid = pv.UnstructuredGrid(conn, types, mesh.points)
        quality = vtkMeshQuality()
        quality.SetInputData(grid)
        getattr(quality, f"Set{prefix}QualityMeasureTo{measure}")()
        quality.Update()
        out[name] = vtk_to_numpy(quality.GetOutput().GetCellData().GetArray("Quality"))
    return out


def vtk_scaled_jacobian(mesh) -> dict[str, np.ndarray]:
    """VTK's scaled Jacobian of every cell of the fixed-node types, by type."""
    return vtk_quality(mesh, "ScaledJacobian")


#: VTK's setter suffix (``Set<prefix>QualityMeasureTo<measure>``) of each Verdict metric name
#: of :mod:`hepsmooth.mesh.metrics.verdict`.
VTK_MEASURE_NAMES = {
    "scaled-jacobian": "ScaledJacobian",
    "shape": "Shape",
    "condition": "Condition",
    "aspect-ratio": "AspectRatio",
    "skew": "Skew",
    "edge-ratio": "EdgeRatio",
    "volume": "Volume",
    "equiangle-skew": "EquiangleSkew",
    "jacobian": "Jacobian",
}


def vtk_element_grid(cell_type: str, X: np.ndarray):
    """A ``vtkUnstructuredGrid`` of the ``cell_type`` cells ``X (M, k, 3)`` (nodes not shared,
    float64 points)."""
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray

    from ..io.vtk_types import vtk_id_of

    m, k = X.shape[:2]
    points = vtk.vtkPoints()
    points.SetData(
        numpy_to_vtk(np.ascontiguousarray(X.reshape(-1, 3), dtype=np.float64), deep=True)
    )
    offsets = numpy_to_vtkIdTypeArray(np.arange(0, k * m + 1, k, dtype=np.int64), deep=True)
    connectivity = numpy_to_vtkIdTypeArray(np.arange(k * m, dtype=np.int64), deep=True)
    cells = vtk.vtkCellArray()
    cells.SetData(offsets, connectivity)
    grid = vtk.vtkUnstructuredGrid()
    grid.SetPoints(points)
    grid.SetCells(vtk_id_of(cell_type), cells)
    return grid


def vtk_grid_quality(grid, cell_type: str, metric: str) -> np.ndarray:
    """VTK's ``vtkMeshQuality`` value of the Verdict metric ``metric`` (a name of
    :data:`VTK_MEASURE_NAMES`) for every cell of ``grid`` (all of type ``cell_type``)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkMeshQuality

    quality = vtkMeshQuality()
    quality.SetInputData(grid)
    prefix = VTK_MEASURE_PREFIX[cell_type]
    getattr(quality, f"Set{prefix}QualityMeasureTo{VTK_MEASURE_NAMES[metric]}")()
    quality.Update()
    return vtk_to_numpy(quality.GetOutput().GetCellData().GetArray("Quality")).copy()


def vtk_element_quality(cell_type: str, X: np.ndarray, metric: str) -> np.ndarray:
    """VTK's value of the Verdict metric ``metric`` for the ``cell_type`` cells ``X (M, k, 3)``."""
    return vtk_grid_quality(vtk_element_grid(cell_type, X), cell_type, metric)
