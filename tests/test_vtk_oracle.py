"""Independent oracle: VTK/Verdict's tetrahedron "shape" metric is the mean ratio (SPEC §2.3)."""

from __future__ import annotations

import numpy as np
from conftest import perturbed

import hepsmooth as hs


def vtk_tet_shape(T: np.ndarray) -> np.ndarray:
    """VTK's ``shape`` quality of tets ``T (M, 4, 3)`` (vtkMeshQuality, Verdict)."""
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray, vtk_to_numpy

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
    q = vtk.vtkMeshQuality()
    q.SetInputData(grid)
    q.SetTetQualityMeasureToShape()
    q.Update()
    return vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))


def test_mean_ratio_equals_vtk_shape_on_bdame_tets():
    H = perturbed(2000, seed=21)
    T = hs.decompose(H).reshape(-1, 4, 3)
    ours = hs.tet_mean_ratio(T)
    positive = ours > 0  # VTK scores inverted tets differently (we give 0)
    assert positive.mean() > 0.9
    np.testing.assert_allclose(ours[positive], vtk_tet_shape(T)[positive], rtol=1e-12, atol=1e-14)
    # the element mean ratio is the mean over its six tets
    np.testing.assert_allclose(
        hs.mean_ratio(H), hs.tet_mean_ratio(T).reshape(-1, 6).mean(axis=1), rtol=1e-14
    )
