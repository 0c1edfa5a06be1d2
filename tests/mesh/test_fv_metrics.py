"""The finite-volume metrics (docs/spec.md §9.3): hand-built cells with known answers, the
kernels against the NumPy reference (``hepsmooth.testing.reference_fv``), VTK's centres."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.facetable import face_table
from hepsmooth.mesh.metrics import cell_metrics, parse_requirements
from hepsmooth.mesh.metrics.finite_volume import fv_cell_values, fv_geometry
from hepsmooth.testing import gmsh_meshes as gm
from hepsmooth.testing.reference_fv import fv_reference
from hepsmooth.testing.samples import CORNERS, layered_block

from ..helpers import mixed_mesh

FV_METRICS = (
    "non-orthogonality",
    "internal-non-orthogonality",
    "skewness",
    "internal-skewness",
    "boundary-skewness",
    "face-pyramid",
    "determinant",
    "snappy-determinant",
    "fv-aspect-ratio",
    "orthogonal-quality",
)


def _hexes(points, cells) -> hs.Mesh:
    return hs.Mesh(np.asarray(points, float), [hs.CellBlock("hexahedron", cells)])


def _box(lo, hi) -> np.ndarray:
    """The 8 corners of an axis-aligned box in VTK hexahedron order."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return lo + CORNERS * (hi - lo)


def _cube_grid(n: int) -> hs.Mesh:
    return layered_block(n, ("hexahedron",) * n)


# -- hand-built cells ----------------------------------------------------------------------


@pytest.mark.parametrize("theta_deg", [10.0, 30.0, 50.0])
def test_sheared_hexahedron_pair(theta_deg):
    # Cell A is the unit cube [0,1]^3; cell B shares its face x = 1 and is the
    # parallelepiped whose far face x = 2 is shifted by 2 tan(theta) in y. Both have planar
    # faces, so OpenFOAM's centres are the exact centroids: C_A = (1/2, 1/2, 1/2),
    # C_B = (3/2, 1/2 + tan(theta), 1/2). d = C_B - C_A = (1, tan(theta), 0) and S = (1, 0, 0):
    # the shared face is non-orthogonal by exactly theta. A's boundary faces are
    # orthogonal (0), so A's value is theta; B's sheared faces (normal ∝ (∓2 tan θ, ±1, 0),
    # centre - C_B = (0, ∓1/2, 0)) and its far face (centre - C_B = (1/2, tan θ, 0)) are at
    # atan(2 tan theta) from their area vectors: B's value.
    t = math.tan(math.radians(theta_deg))
    x = np.array([[i, j, k] for i in (0, 1, 2) for j in (0, 1) for k in (0, 1)], float)
    x[x[:, 0] == 2, 1] += 2 * t
    index = {
        tuple(p): n
        for n, p in enumerate(
            np.array([[i, j, k] for i in (0, 1, 2) for j in (0, 1) for k in (0, 1)])
        )
    }
    cells = [[index[(i + c[0], c[1], c[2])] for c in CORNERS] for i in (0, 1)]
    mesh = _hexes(x, cells)
    v = fv_cell_values(mesh)
    g = fv_geometry(mesh)
    np.testing.assert_allclose(g.cell_centres[1], [1.5, 0.5 + t, 0.5], atol=1e-14)
    np.testing.assert_allclose(v.non_orthogonality[0], theta_deg, atol=1e-12)
    # internal faces only (checkMesh's and snappyHexMesh's rule): theta for both cells
    np.testing.assert_allclose(v.internal_non_orthogonality, theta_deg, atol=1e-12)
    expect_b = math.degrees(math.atan(2 * t))
    np.testing.assert_allclose(v.non_orthogonality[1], expect_b, atol=1e-12)
    # Fluent's orthogonal quality of A: its internal face gives min(cos 0, cos theta).
    np.testing.assert_allclose(
        v.orthogonal_quality[0], math.cos(math.radians(theta_deg)), atol=1e-14
    )
    assert (v.face_pyramid > 0).all()


def test_skewed_wedge_pair():
    # Two wedges extruded along z in [0, 1] share the face x = 0 (y, z in [0, 1]):
    # A over the triangle (0,0), (0,1), (-1,0), centroid (-1/3, 1/3); B over (0,0), (1,0),
    # (0,1), centroid (1/3, 1/3). So d = C_B - C_A = (2/3, 0, 0) is parallel to S (the face
    # is orthogonal) but passes 1/6 below the face centre (0, 1/2, 1/2):
    # Cpf = x_f - C_A = (1/3, 1/6, 0), (S·Cpf)/(S·d) = 1/2, the skewness vector
    # sv = Cpf - d/2 = (0, 1/6, 0). Normalisation fd = max(0.2 |d| = 2/15, largest node
    # distance from x_f along sv = 1/2) = 1/2. Skewness = (1/6) / (1/2) = 1/3.
    base = np.array([[0, 0], [0, 1], [-1, 0], [1, 0]], float)
    x = np.array([[*p, z] for z in (0.0, 1.0) for p in base])  # node i + 4 above node i
    cells = [[0, 1, 2, 4, 5, 6], [0, 3, 1, 4, 7, 5]]
    mesh = hs.Mesh(x, [hs.CellBlock("wedge", cells)])
    assert (mesh.cell_volumes() > 0).all()
    v = fv_cell_values(mesh)
    np.testing.assert_allclose(v.internal_skewness, [1 / 3, 1 / 3], atol=1e-14)
    assert (v.skewness >= v.internal_skewness).all()
    assert not np.isnan(v.boundary_skewness).any()
    # the shared face is orthogonal, d ∥ S (to acos(1 - a few ulp) ~ 1e-6 degrees)
    np.testing.assert_allclose(v.internal_non_orthogonality, 0.0, atol=1e-5)
    r = fv_reference(mesh.points, face_table(mesh), mesh.num_cells)
    np.testing.assert_allclose(r["internal_skewness"], 1 / 3, atol=1e-14)


def test_unit_cube_grid():
    # 3 x 3 x 3 unit cubes. Every cube: centre at its centroid, every face orthogonal and
    # unskewed (d ∥ S through the face centre; on a boundary face x_f - C_P ∥ S), so
    # non-orthogonality 0, skewness 0, orthogonal quality 1, each face pyramid
    # (1/3)·|S|·(1/2) = 1/6, aspect ratio 1 (component sums of |S| (2, 2, 2),
    # (1/6)·6 / 1^(2/3) = 1), snappyHexMesh's determinant 27 det((2/6) I) = 1.
    # checkMesh's determinant takes the internal faces only, unit area each (their mean
    # |S| is 1): sum S S^T = diag(a_x, a_y, a_z), a_i the number of internal faces normal
    # to axis i (2 inside the grid, 1 on its boundary), so det = a_x a_y a_z: 8 for the
    # centre cube, 4 for a face cube, 2 for an edge cube, 1 for a corner cube.
    mesh = _cube_grid(3)
    v = fv_cell_values(mesh)
    np.testing.assert_allclose(v.non_orthogonality, 0.0, atol=1e-5)  # acos(1 - few ulp)
    np.testing.assert_allclose(v.skewness, 0.0, atol=1e-14)
    np.testing.assert_allclose(v.orthogonal_quality, 1.0, atol=1e-14)
    np.testing.assert_allclose(v.face_pyramid, 1 / 6, atol=1e-14)
    np.testing.assert_allclose(v.aspect_ratio, 1.0, atol=1e-14)
    np.testing.assert_allclose(v.snappy_determinant, 1.0, atol=1e-14)
    c = fv_geometry(mesh).cell_centres
    inside = ((c > 1) & (c < 2)).sum(axis=1)  # axes along which the cube is not on the boundary
    np.testing.assert_allclose(v.determinant, 2.0**inside, atol=1e-13)
    assert sorted(np.unique(v.determinant).round(12)) == [1, 2, 4, 8]


def test_single_cube_and_box():
    # Alone, a cube has no internal face: checkMesh's determinant is 0 by definition
    # (meshCheck::cellDeterminant); the others are as in the grid. A 1 x 1 x 4 box: |S|
    # component sums (8, 8, 2), ratio 4; hydraulic (1/6)·18 / 4^(2/3) = 1.19; so 4.
    mesh = _hexes(
        np.vstack([_box([0, 0, 0], [1, 1, 1]), _box([5, 0, 0], [6, 1, 4])]),
        [range(8), range(8, 16)],
    )
    v = fv_cell_values(mesh)
    np.testing.assert_allclose(v.determinant, 0.0)
    np.testing.assert_allclose(v.non_orthogonality, 0.0, atol=1e-5)
    np.testing.assert_allclose(v.skewness, 0.0, atol=1e-14)
    np.testing.assert_allclose(v.orthogonal_quality, 1.0, atol=1e-14)
    np.testing.assert_allclose(v.aspect_ratio, [1.0, 4.0], atol=1e-14)
    np.testing.assert_allclose(v.snappy_determinant[0], 1.0, atol=1e-14)
    assert np.isnan(v.internal_skewness).all()


def test_inverted_cell_has_a_negative_face_pyramid():
    # The unit cube with its top and bottom swapped: every face turns inward, the
    # centre stays at (1/2, 1/2, 1/2), and every face pyramid is -1/6 (the volume is -1).
    x = _box([0, 0, 0], [1, 1, 1])
    mesh = _hexes(x, [[4, 5, 6, 7, 0, 1, 2, 3]])
    v = fv_cell_values(mesh)
    np.testing.assert_allclose(v.face_pyramid, -1 / 6, atol=1e-14)
    np.testing.assert_allclose(fv_geometry(mesh).cell_volumes, -1.0, atol=1e-14)
    assert v.orthogonal_quality[0] == pytest.approx(-1.0)
    # node 6 (1, 1, 1) pulled down through the bottom to (1, 1, -2): the cell folds,
    # its volume stays positive (0.25) but a face pyramid towards the centre turns negative
    x = _box([0, 0, 0], [1, 1, 1])
    x[6] = [1.0, 1.0, -2.0]
    mesh = _hexes(x, [range(8)])
    assert fv_geometry(mesh).cell_volumes[0] == pytest.approx(0.25)
    assert fv_cell_values(mesh).face_pyramid[0] < 0
    reqs = parse_requirements("face-pyramid>0")
    assert reqs[0].failing(cell_metrics(mesh, "face-pyramid")["face-pyramid"]).tolist() == [0]


# -- kernels against the reference ---------------------------------------------------------


def _dual():
    m = gm.tet_sphere(0.5)
    return median_dual(m.points, m.cells("tetra"))


def _distorted_block():
    mesh = layered_block(3)
    rng = np.random.default_rng(1)
    return mesh.with_points(mesh.points + rng.uniform(-0.12, 0.12, mesh.points.shape))


MESHES = {
    "dual-sphere": _dual,
    "mixed-block": _distorted_block,
    "mixed-cells": mixed_mesh,
}


@pytest.fixture(scope="module", params=list(MESHES))
def mesh_and_table(request):
    mesh = MESHES[request.param]()
    return mesh, face_table(mesh)


def _scale(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.abs(finite).max()) if finite.size else 1.0


@pytest.mark.parametrize("dtype, rtol", [(np.float64, 1e-11), (np.float32, 2e-4)])
def test_kernels_match_the_reference(mesh_and_table, dtype, rtol):
    mesh, table = mesh_and_table
    got = fv_cell_values(mesh, table, dtype=dtype)
    ref = fv_reference(mesh.points, table, mesh.num_cells, dtype=np.float64)
    for name in got._fields:
        a, b = getattr(got, name), ref[name]
        assert a.dtype == dtype
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        # angles: acos near 1 amplifies float32 rounding (|dθ| ≈ ε / sin θ)
        tol = 0.05 if name == "non_orthogonality" and dtype == np.float32 else 0.0
        np.testing.assert_allclose(a, b, rtol=rtol, atol=tol + rtol * _scale(b), err_msg=name)
    geo = fv_geometry(mesh, table, dtype=dtype)
    for name in ("face_centres", "face_areas", "cell_centres", "cell_volumes"):
        a, b = getattr(geo, name), ref[name]
        np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * _scale(b), err_msg=name)


def test_volumes_agree_with_the_mesh(mesh_and_table):
    mesh, table = mesh_and_table
    vol = fv_geometry(mesh, table).cell_volumes
    expect = mesh.cell_volumes()
    solid = ~np.isnan(expect)
    assert (np.isnan(vol) == ~solid).all()  # the surface triangle has no faces
    np.testing.assert_allclose(vol[solid], expect[solid], rtol=1e-12, atol=1e-14)


def test_metrics_registered_and_nan_off_volume_cells():
    mesh = mixed_mesh()
    values = cell_metrics(mesh, FV_METRICS)
    triangle = mesh.num_cells - 1  # the surface triangle
    for name, v in values.items():
        assert v.shape == (mesh.num_cells,) and v.dtype == np.float64
        assert np.isnan(v[triangle]), name
    assert np.isfinite(values["non-orthogonality"][:triangle]).all()
    reqs = parse_requirements(
        "non-orthogonality<=65,skewness<=4,determinant>=0.001,face-pyramid>0"
    )
    assert [str(r) for r in reqs] == [
        "non-orthogonality<=65",
        "skewness<=4",
        "determinant>=0.001",
        "face-pyramid>0",
    ]


# -- VTK's centres, where they are the centroids -------------------------------------------


def _vtk_centres(mesh: hs.Mesh) -> np.ndarray:
    pytest.importorskip("vtkmodules")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersCore import vtkCellCenters

    from hepsmooth.io.vtk import mesh_to_grid

    f = vtkCellCenters()
    f.SetInputData(mesh_to_grid(mesh))
    f.Update()
    return vtk_to_numpy(f.GetOutput().GetPoints().GetData())


@pytest.mark.parametrize("which", ["tets", "parallelepipeds"])
def test_centres_match_vtk_where_parametric_centres_are_centroids(which):
    # vtkCellCenters gives the parametric centre: the vertex mean for a tetrahedron and
    # for a parallelepiped (the trilinear map at (1/2, 1/2, 1/2)), both the centroid, as
    # OpenFOAM's pyramid decomposition gives for cells with planar faces.
    if which == "tets":
        mesh = gm.tet_sphere(0.5)
    else:
        mesh = _cube_grid(3)
        shear = np.array([[1.0, 0.3, 0.1], [0.0, 0.9, 0.2], [0.1, 0.0, 1.1]])
        mesh = mesh.with_points(mesh.points @ shear.T)
    ours, vtk = fv_geometry(mesh).cell_centres, _vtk_centres(mesh)
    solid = ~np.isnan(ours[:, 0])  # gmsh's surface triangles have no volume faces
    assert solid.sum() >= 27
    np.testing.assert_allclose(ours[solid], vtk[solid], atol=1e-12)
