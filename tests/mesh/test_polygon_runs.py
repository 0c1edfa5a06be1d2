"""Polygon runs (docs/spec.md §4.12, issue 28): the kernels against the NumPy reference, and
planar and surface meshes smoothed end to end, judged by VTK's own quad and triangle metrics."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.arrays import kernel_arrays, polygon_arrays
from hepsmooth.mesh.loops import MeshState
from hepsmooth.mesh.model import CellBlock, Mesh
from hepsmooth.mesh.polygonal import PolygonCells, polygon_cells, rim_edges
from hepsmooth.testing import reference_polygons as ref

from ..helpers import vtk_polygon_quality

SIGMA, RHO, ETA = 1.0, 1.0, 0.0


def _rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _loose_polygons(n: int, m: int, seed: int, noise: float, tilt: bool):
    """``m`` disjoint random n-gons (each its own nodes), rotated into 3-D with ``tilt``:
    ``(mesh, PolygonCells with the true normals, X (m, n, 3), normals (m, 3))``."""
    X2 = ref.random_polygons(m, n, seed=seed, noise=noise)
    X = np.concatenate([X2, np.zeros((m, n, 1))], axis=2)
    X += np.random.default_rng(seed + 1).normal(0, 0.05, X.shape) * [1, 1, 0]
    normals = np.tile([0.0, 0.0, 1.0], (m, 1))
    if tilt:
        R = _rotation(seed)
        X, normals = X @ R.T, normals @ R.T
    X += 3.0 * np.arange(m)[:, None, None]  # apart: no shared nodes
    cells = np.arange(m * n).reshape(m, n)
    mesh = Mesh(
        X.reshape(-1, 3), [CellBlock("polygon" if n > 4 else ("triangle", "quad")[n - 3], cells)]
    )
    ptr = np.arange(0, m * n + 1, n)
    pc = PolygonCells(ptr, cells.ravel(), np.arange(m), normals, None)
    return mesh, pc, X, normals


@pytest.mark.parametrize("tilt", [False, True])
@pytest.mark.parametrize("n", [3, 4, 5, 6, 8])
def test_kernel_quality_and_step_equal_the_reference(n, tilt):
    mesh, pc, X, normals = _loose_polygons(n, 300, seed=n, noise=0.9, tilt=tilt)
    state = MeshState(polygon_arrays(mesh, pc), mesh.points, np.ones(mesh.num_points, bool))
    q, valid = ref.harmonic_mean_ratio(X, normals)
    assert valid.any() and ((~valid).any() or n == 3)  # the noise makes some invalid
    np.testing.assert_array_equal(state.valid, valid)
    np.testing.assert_allclose(state.q[valid], q[valid], rtol=1e-12, atol=1e-14)
    assert (state.q[~valid] == 0).all()
    lam, theta = ref.default_parameters(n, "book-examples")
    for rho in (1.0, 0.3):
        Y, _ = state.transform_cells("getme", (SIGMA, rho, ETA))
        want = ref.transform(X, normals, lam, theta, relaxation=rho)
        np.testing.assert_allclose(Y.reshape(X.shape), want, rtol=0, atol=1e-12 * 3 * 300)


def test_float32_points_compute_in_float32_close_to_float64():
    mesh, pc, _, _ = _loose_polygons(5, 200, seed=3, noise=0.5, tilt=True)
    P32 = mesh.points.astype(np.float32)
    s64 = MeshState(polygon_arrays(mesh, pc), mesh.points, np.ones(mesh.num_points, bool))
    s32 = MeshState(polygon_arrays(mesh, pc), P32, np.ones(mesh.num_points, bool))
    assert s32.P.dtype == np.float32
    np.testing.assert_array_equal(s32.valid, s64.valid)
    # coordinates up to 600 in float32 (6e-5 apart): a near-flat corner moves q by 0.2 %
    np.testing.assert_allclose(s32.q, s64.q, rtol=5e-3, atol=2e-4)
    Y32 = s32.transform_cells("getme", (SIGMA, RHO, ETA))[0]
    assert Y32.dtype == np.float32
    np.testing.assert_allclose(Y32, s64.transform_cells("getme", (SIGMA, RHO, ETA))[0], atol=3e-4)


def grid(n: int, kind: str = "quad", jitter: float = 0.3, seed: int = 0) -> Mesh:
    """A unit square of ``n × n`` quads (or each split in two triangles), inner nodes moved
    by up to ``jitter`` cell sizes."""
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    P = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    inner = (P[:, 0] > 0) & (P[:, 0] < 1) & (P[:, 1] > 0) & (P[:, 1] < 1)
    P[inner, :2] += np.random.default_rng(seed).uniform(-jitter, jitter, (inner.sum(), 2)) / n
    i = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.stack([i[:-1, :-1], i[:-1, 1:], i[1:, 1:], i[1:, :-1]], -1).reshape(-1, 4)
    if kind == "quad":
        return Mesh(P, [CellBlock("quad", quads)])
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return Mesh(P, [CellBlock("triangle", tris)])


@pytest.mark.parametrize("kind", ["quad", "triangle"])
@pytest.mark.parametrize("method", ["getme", "getme-simultaneous", "getme-sequential", "laplace"])
def test_planar_grids_improve_with_the_boundary_held(kind, method):
    mesh = grid(12, kind)
    out, info = hs.smooth_mesh(mesh, method=method, return_info=True)
    before, after = info.before["all"], info.after["all"]
    assert after.invalid == 0 and after.min > before.min and after.mean > before.mean
    rim = np.unique(rim_edges(polygon_cells(mesh)))
    np.testing.assert_array_equal(out.points[rim], mesh.points[rim])
    assert np.abs(out.points[:, 2]).max() == 0.0  # the plane is kept exactly
    shape, jacobian = vtk_polygon_quality(out)
    assert (jacobian > 0).all()  # every corner positive for VTK too
    if kind == "triangle":  # the triangle mean ratio is Verdict's triangle shape
        np.testing.assert_allclose(shape.min(), after.min, rtol=1e-12)


def test_a_tangled_quad_grid_is_untangled():
    mesh = grid(10, "quad", jitter=0.9, seed=4)
    assert not MeshState(
        kernel_arrays(mesh), mesh.points, np.ones(mesh.num_points, bool)
    ).valid.all()
    out, info = hs.smooth_mesh(mesh, return_info=True)
    assert info.untangle.invalid_before > 0 and info.after["all"].invalid == 0
    assert (vtk_polygon_quality(out)[1] > 0).all()


def test_a_clockwise_planar_mesh_is_measured_about_its_own_side():
    mesh = grid(6, "triangle")
    flipped = Mesh(mesh.points, [CellBlock("triangle", mesh.blocks[0].cells[:, ::-1])])
    pc = polygon_cells(flipped)
    np.testing.assert_allclose(pc.plane, [0, 0, -1])
    q0 = hs.cell_quality(mesh)["triangle"].quality
    np.testing.assert_allclose(hs.cell_quality(flipped)["triangle"].quality, q0, rtol=1e-12)


def test_sliding_rim_keeps_the_square_and_its_corners():
    mesh = grid(12, "triangle")
    out, info = hs.smooth_mesh(mesh, boundary="slide", return_info=True)
    assert info.held["corner"] == 4 and info.after["all"].min > info.before["all"].min
    corners = [0, 12, 12 * 13, 13 * 13 - 1]
    np.testing.assert_array_equal(out.points[corners], mesh.points[corners])
    rim = np.unique(rim_edges(polygon_cells(mesh)))
    x, y = out.points[rim, 0], out.points[rim, 1]
    on_side = np.minimum.reduce([np.abs(x), np.abs(x - 1), np.abs(y), np.abs(y - 1)])
    assert on_side.max() <= 1e-15  # rim nodes stay on the square's sides
    moved = np.linalg.norm(out.points[rim] - mesh.points[rim], axis=1)
    assert moved.max() > 1e-3  # and do slide along them
    assert abs(info.area_change) <= 1e-12


def _jittered_sphere(subdivisions: int = 3, jitter: float = 0.15, seed: int = 0) -> Mesh:
    trimesh = pytest.importorskip("trimesh")
    s = trimesh.creation.icosphere(subdivisions)
    rng = np.random.default_rng(seed)
    V = s.vertices + rng.normal(0, jitter, s.vertices.shape) * s.edges_unique_length.mean()
    V /= np.linalg.norm(V, axis=1, keepdims=True)  # back onto the sphere
    return Mesh(V, [CellBlock("triangle", s.faces)])


@pytest.mark.parametrize("surface", ["faceted", "smooth"])
def test_a_sphere_surface_slides_within_itself(surface):
    trimesh = pytest.importorskip("trimesh")
    mesh = _jittered_sphere()
    out, info = hs.smooth_mesh(mesh, slide_surface=surface, return_info=True)
    assert info.after["all"].invalid == 0 and info.after["all"].min > info.before["all"].min + 0.1
    assert info.slid_nodes == mesh.num_points and info.fixed_nodes == 0
    facets = trimesh.Trimesh(mesh.points, mesh.blocks[0].cells, process=False)
    distance = np.abs(trimesh.proximity.closest_point(facets, out.points)[1]).max()
    radius = np.linalg.norm(out.points, axis=1)
    if surface == "faceted":
        assert distance <= 1e-12  # on the input's facets (diagonal 2)
    else:  # on the curved surface through the input nodes: nearer the true sphere
        assert (
            np.abs(radius - 1).max()
            < np.abs(np.linalg.norm(facets.triangles_center, axis=1) - 1).max()
        )
    # Nodes moving within the facets cut the chords deeper (-0.54 % here); the curved
    # surface keeps the volume (-0.02 %).
    assert abs(info.volume_change) < (1e-2 if surface == "faceted" else 1e-3)


def test_a_surface_with_inverted_triangles_is_untangled_within_it():
    mesh = _jittered_sphere(4, jitter=0.25, seed=1)
    state = MeshState(kernel_arrays(mesh), mesh.points, np.ones(mesh.num_points, bool))
    assert (~state.valid).sum() > 10
    out, info = hs.smooth_mesh(mesh, return_info=True)
    assert info.after["all"].invalid == 0 and info.held["corner"] == 0
    assert np.abs(np.linalg.norm(out.points, axis=1) - 1).max() < 5e-3


def test_a_mesh_with_volume_cells_stays_a_volume_run():
    mesh = hs.honeycomb(2, 2, 1)
    assert kernel_arrays(mesh).polygons is None
    with_faces = Mesh(mesh.points, [*mesh.blocks, CellBlock("triangle", [[0, 1, 2]])])
    assert kernel_arrays(with_faces).polygons is None


def test_polygon_runs_refuse_volume_targets():
    with pytest.raises(hs.InputError, match="polygon"):
        hs.smooth_mesh(grid(4), target="initial")


def test_preserve_volume_gives_a_closed_surface_its_volume_back():
    from hepsmooth.mesh.polygonal import area_and_volume

    mesh = _jittered_sphere()
    out, info = hs.smooth_mesh(mesh, preserve_volume=True, return_info=True)
    assert abs(info.region_volume_corrected["all"]) > 1e-3  # the facets' chords cut it
    cells = polygon_cells(mesh)
    v0, v1 = area_and_volume(mesh.points, cells)[1], area_and_volume(out.points, cells)[1]
    assert abs(v1 / v0 - 1) < 1e-12 and abs(info.volume_change) < 1e-12
    assert info.after["all"].invalid == 0


def test_polygon_runs_refuse_the_solver_objective_and_parts_of_a_surface():
    with pytest.raises(hs.InputError, match="polygon mesh"):
        hs.smooth_mesh(grid(4), objective="skewness")
    pytest.importorskip("distributed")
    from hepsmooth.dask import smooth_mesh as smooth_parts

    with pytest.raises(hs.InputError, match="surface mesh"):
        smooth_parts(_jittered_sphere(2), parts=2)


def test_polygon_blocks_are_smoothed_with_triangles_and_quads():
    """A mesh of triangles, quads and a pentagon (a ``polygon`` block, as every reader names
    k-gons of k >= 5): all three take part."""
    from hepsmooth.mesh.warmup import _polygon_meshes

    mesh = _polygon_meshes()["planar polygons"]
    A = kernel_arrays(mesh)
    assert set(A.ranges_by_name) == {"triangle", "quad", "polygon5"}
    _, info = hs.smooth_mesh(mesh, return_info=True)
    assert info.held["unsupported"] == 0 and "polygon5" in info.after
