"""The polygon reference (hepsmooth.testing.reference_polygons, issue 28) against VTK/Verdict,
closed forms and the authors' published test values (docs/spec.md §4.12).

The reference is the oracle of the polygon kernels, so it is pinned here to things outside
it: VTK's triangle and quad ``shape`` (Verdict), VTK's cell normals and areas, regular
polygons, the eigenvalue theory of the GETMe book, and the reference values of the authors'
test suite (github.com/twt-gmbh/getme, ``Cpp/*/Test``). Transcendental results are compared
with tolerances only, never bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from hepsmooth.testing import reference_polygons as rp
from hepsmooth.testing.vtk_oracle import vtk_element_grid

try:
    import vtk
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonDataModel import vtkPolygon, vtkTriangle
    from vtkmodules.vtkFiltersVerdict import vtkMeshQuality
except ImportError:  # the closed forms and the published values run without VTK
    vtk = None

needs_vtk = pytest.mark.skipif(vtk is None, reason="needs VTK")

#: Agreement with VTK: relative, plus an absolute floor for the near-degenerate cells (their
#: ``q`` is a small difference of O(1) products, so its error is absolute, ~1e-16).
VTK_RTOL, VTK_ATOL = 1e-12, 1e-14
NS = tuple(range(3, 13))


# --- VTK ---------------------------------------------------------------------------------


def vtk_measure(cell_type: str, X: np.ndarray, measure: str) -> np.ndarray:
    """VTK's ``vtkMeshQuality`` ``measure`` of the triangles or quads ``X (M, k, 3)``."""
    prefix = {"triangle": "Triangle", "quad": "Quad"}[cell_type]
    quality = vtkMeshQuality()
    quality.SetInputData(vtk_element_grid(cell_type, X))
    getattr(quality, f"Set{prefix}QualityMeasureTo{measure}")()
    quality.Update()
    return vtk_to_numpy(quality.GetOutput().GetCellData().GetArray("Quality")).copy()


def vtk_normals(X: np.ndarray) -> np.ndarray:
    """VTK's unit normal of every polygon ``X (M, k, 3)`` by its node order: triangles
    ``vtkTriangle::ComputeNormal`` (a cross product), others ``vtkPolygon::ComputeNormal``
    (only approximate for slivers: off by degrees at a corner near 180°)."""
    out = np.empty((len(X), 3))
    for i, poly in enumerate(X):
        if len(poly) == 3:
            n = [0.0, 0.0, 0.0]
            vtkTriangle.ComputeNormal(*(list(p) for p in poly), n)
            out[i] = n
            continue
        points = vtk.vtkPoints()
        for p in poly:
            points.InsertNextPoint(*p)
        n = [0.0, 0.0, 0.0]
        vtkPolygon.ComputeNormal(points, n)
        out[i] = n
    return out


# --- samples -----------------------------------------------------------------------------


def rotations(m: int, rng) -> np.ndarray:
    """``m`` random proper rotations ``(m, 3, 3)``."""
    Q, R = np.linalg.qr(rng.normal(size=(m, 3, 3)))
    Q = Q * np.sign(np.diagonal(R, axis1=1, axis2=2))[:, None, :]
    Q[np.linalg.det(Q) < 0, :, 0] *= -1.0
    return Q


def tilt(X2: np.ndarray, rng, warp: float = 0.0):
    """Planar ``X2 (M, n, 2)`` (optionally warped off the plane by ``warp``) rotated and
    translated at random into 3-D: ``(X3, normals)``, ``normals`` the images of ``+z``."""
    m, n = X2.shape[:2]
    X3 = np.concatenate([X2, warp * rng.uniform(-1, 1, (m, n, 1))], axis=-1)
    Q = rotations(m, rng)
    scale = 10.0 ** rng.uniform(-2, 2, (m, 1, 1))
    shift = rng.uniform(-5, 5, (m, 1, 3))  # comparable to the size: rounding stays small
    return scale * (np.einsum("mij,mkj->mki", Q, X3) + shift), Q[:, :, 2]


def ccw(T: np.ndarray) -> np.ndarray:
    """The planar triangles ``T (M, 3, 2)`` listed counter-clockwise."""
    u, v = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    flip = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] < 0
    T = T.copy()
    T[flip] = T[flip][:, ::-1]
    return T


def triangles(rng, m: int = 400) -> np.ndarray:
    """Counter-clockwise planar triangles ``(4m, 3, 2)``: random, needles (two nodes close),
    slivers (one node close to the opposite edge), and near-equilateral ones."""
    random = rng.uniform(-1, 1, (m, 3, 2))
    eps = 10.0 ** rng.uniform(-9, -3, (m, 1))
    p0, p1 = rng.uniform(-1, 1, (2, m, 2))
    e = p1 - p0
    perp = np.stack([-e[:, 1], e[:, 0]], axis=-1)
    t = rng.uniform(0.1, 0.9, (m, 1))
    sliver = np.stack([p0, p1, p0 + t * e + eps * perp], axis=1)
    needle = np.stack([p0, p0 + eps * e, p0 + 0.5 * e + perp], axis=1)
    near_regular = rp.regular_polygons(3, m) + 0.05 * rng.normal(size=(m, 3, 2))
    return ccw(np.concatenate([random, sliver, needle, near_regular]))


def quads(rng, m: int = 400) -> np.ndarray:
    """Planar quads ``(5m, 4, 2)``: mostly convex, often non-convex (one reflex corner), random
    (bowties among them), near-degenerate (a corner within ``eps`` of 180°) and thin."""
    mild = rp.random_polygons(m, 4, seed=rng.integers(2**32), noise=0.3)
    wild = rp.random_polygons(m, 4, seed=rng.integers(2**32), noise=0.9)
    random = rng.uniform(-1, 1, (m, 4, 2))
    eps = 10.0 ** rng.uniform(-9, -3, (m, 1))
    square = rp.regular_polygons(4, m, phase=rng.uniform(0, 2 * np.pi, m))
    flat = square.copy()  # node 1 pushed to just outside the diagonal x0 x2: a ~180° corner
    flat[:, 1] = 0.5 * (square[:, 0] + square[:, 2]) + eps * (square[:, 1] - square[:, 3])
    thin = square * np.array([1.0, 1e-6])
    return np.concatenate([mild, wild, random, flat, thin])


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def center_normals(Q: np.ndarray) -> np.ndarray:
    """Verdict's unit centre normal of the quads ``Q (M, 4, 3)``: the cross product of its
    principal axes ``(x1 - x0 + x2 - x3) × (x2 - x1 + x3 - x0)``, which is twice
    ``(x2 - x0) × (x3 - x1)`` (the diagonals), also for a warped quad."""
    return unit(np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1]))


# --- against VTK: triangles --------------------------------------------------------------


@needs_vtk
def test_triangle_mean_ratio_is_vtk_triangle_shape():
    """``q = 4√3 A / Σ l²`` = Verdict's triangle shape (1 / condition), on tilted 3-D
    triangles with their own normals and on the planar ones; VTK's shape is blind to the
    orientation, ours is the negative for the reversed normal."""
    rng = np.random.default_rng(2028)
    T2 = triangles(rng)
    T3, normals = tilt(T2, rng)
    shape = vtk_measure("triangle", T3, "Shape")
    q, valid = rp.mean_ratio(T3, normals)
    assert valid.all()
    np.testing.assert_allclose(q, shape, rtol=VTK_RTOL, atol=VTK_ATOL)
    assert shape.min() < 1e-8 and shape.max() > 0.999  # near-degenerate and near-regular seen
    # the planar path against VTK in the plane z = 0; the cell's own cross product as normal
    flat = vtk_measure("triangle", np.concatenate([T2, np.zeros((len(T2), 3, 1))], -1), "Shape")
    np.testing.assert_allclose(rp.mean_ratio(T2)[0], flat, rtol=VTK_RTOL, atol=VTK_ATOL)
    own = unit(np.cross(T3[:, 1] - T3[:, 0], T3[:, 2] - T3[:, 0]))
    np.testing.assert_allclose(rp.mean_ratio(T3, own)[0], shape, rtol=VTK_RTOL, atol=VTK_ATOL)
    # VTK's cell normal agrees with our orientation; the reversed normal is invalid, -q
    assert (np.einsum("mi,mi->m", vtk_normals(T3), normals) > 0).all()
    q_rev, valid_rev = rp.mean_ratio(T3, -normals)
    assert not valid_rev.any()
    np.testing.assert_allclose(q_rev, -shape, rtol=VTK_RTOL, atol=VTK_ATOL)
    # ... and so is the reversed listing; VTK gives it the same shape and scaled Jacobian
    reverse = T3[:, ::-1]
    assert not rp.mean_ratio(reverse, normals)[1].any()
    same = {"rtol": VTK_RTOL, "atol": VTK_ATOL}
    np.testing.assert_allclose(vtk_measure("triangle", reverse, "Shape"), shape, **same)
    sj = vtk_measure("triangle", T3, "ScaledJacobian")
    np.testing.assert_allclose(vtk_measure("triangle", reverse, "ScaledJacobian"), sj, **same)
    assert (sj >= 0).all()
    # det_k / 2 is VTK's (unsigned) area, every corner alike
    area = vtk_measure("triangle", T3, "Area")
    dets = rp.corner_dets(T3, normals)
    size2 = np.sum((T3 - T3.mean(1, keepdims=True)) ** 2, axis=(1, 2))[:, None]
    assert (np.abs(dets / 2 - area[:, None]) <= 1e-12 * area[:, None] + 1e-14 * size2).all()


@needs_vtk
def test_triangle_on_a_tilted_surface_normal():
    """A surface normal ``m`` at an angle φ to the triangle's plane scales every ``det_k`` by
    ``cos φ`` and leaves the trace: ``q = cos φ · shape``; valid iff ``m`` points to VTK's
    side of the cell."""
    rng = np.random.default_rng(7)
    T3, normals = tilt(triangles(rng, 200), rng)
    m = unit(rng.normal(size=normals.shape))
    cos = np.einsum("mi,mi->m", m, normals)
    keep = np.abs(cos) > 1e-3
    T3, m, cos, normals = T3[keep], m[keep], cos[keep], normals[keep]
    q, valid = rp.mean_ratio(T3, m)
    shape = vtk_measure("triangle", T3, "Shape")
    np.testing.assert_allclose(q, cos * shape, rtol=1e-11, atol=VTK_ATOL)
    np.testing.assert_array_equal(valid, np.einsum("mi,mi->m", vtk_normals(T3), m) > 0)
    assert 0.3 < valid.mean() < 0.7


@needs_vtk
def test_degenerate_triangles():
    """Exactly collinear or coincident nodes: VTK's area 0 and shape ~1e-30 (its floor); ours
    ``q = 0``, invalid."""
    T = np.array(
        [
            [[0, 0, 0], [1, 0, 0], [2, 0, 0]],
            [[0, 0, 0], [2, 2, 2], [1, 1, 1]],
            [[1, 1, 1], [1, 1, 1], [3, 0, 0]],
            [[1, 1, 1], [1, 1, 1], [1, 1, 1]],
        ],
        dtype=np.float64,
    )
    q, valid = rp.mean_ratio(T, [0.0, 0.0, 1.0])
    assert not valid.any()
    np.testing.assert_array_equal(q, 0.0)
    np.testing.assert_array_equal(vtk_measure("triangle", T, "Area"), 0.0)
    assert (vtk_measure("triangle", T, "Shape") <= 1e-30).all()


# --- against VTK: quads ------------------------------------------------------------------


def test_quad_corner_terms_are_verdicts_corner_shapes_on_paper():
    """For n = 4, ``a = -1``, ``b = 1``: ``det S_k = det_k / 2``, ``trace = (|u|² + |v|²)/2``,
    so ``2 t_k = 2 α_k / (|L_k|² + |L_{k+1}|²)``, Verdict's corner shape ``2/κ(A_k)`` with
    ``α_k`` the corner area and ``L`` the corner's edges."""
    a, b = rp.reference_corner(4)
    assert a == pytest.approx(-1.0, abs=1e-15) and b == pytest.approx(1.0, abs=1e-15)
    rng = np.random.default_rng(3)
    Q3, normals = tilt(quads(rng, 50), rng, warp=0.2)
    u, v = np.roll(Q3, -1, axis=1) - Q3, np.roll(Q3, 1, axis=1) - Q3
    alpha = np.einsum("mkc,mc->mk", np.cross(u, v), normals)
    expected = 2 * alpha / (np.sum(u * u, -1) + np.sum(v * v, -1))
    np.testing.assert_allclose(2 * rp.corner_terms(Q3, normals), expected, rtol=1e-12, atol=1e-15)


@needs_vtk
@pytest.mark.parametrize("warp", [0.0, 0.3])
def test_quad_min_corner_term_is_vtk_quad_shape(warp):
    """Verdict's quad shape is the worst corner, ``min_k 2 t_k`` with the quad's centre normal
    (planar quads: its plane normal; warped ones too, Verdict's own normal), and 0 for a quad
    with a corner ``α_k <= 0``; ours is valid exactly where VTK's scaled Jacobian is > 0, and
    VTK's area is ``Σ det_k / 4``."""
    rng = np.random.default_rng(11 + int(10 * warp))
    Q3, _ = tilt(quads(rng), rng, warp=warp)
    normals = center_normals(Q3)
    shape = vtk_measure("quad", Q3, "Shape")
    sj = vtk_measure("quad", Q3, "ScaledJacobian")
    q, valid = rp.mean_ratio(Q3, normals)
    worst = 2 * rp.corner_terms(Q3, normals).min(axis=1)
    assert 0.2 < valid.mean() < 0.9
    np.testing.assert_array_equal(valid, sj > 0)
    np.testing.assert_allclose(worst[valid], shape[valid], rtol=VTK_RTOL, atol=VTK_ATOL)
    np.testing.assert_array_equal(shape[~valid], 0.0)
    assert (q[valid] >= worst[valid] - 1e-15).all()  # the mean is no worse than the worst
    if warp == 0.0:
        assert shape[valid].min() < 1e-8  # the near-degenerate quads are among them
    area = vtk_measure("quad", Q3, "Area")
    scale = np.linalg.norm(Q3 - Q3.mean(1, keepdims=True), axis=-1).max(1) ** 2
    ours = rp.corner_dets(Q3, normals).sum(1) / 4
    assert (np.abs(ours - area) <= 1e-12 * np.abs(area) + 1e-14 * scale).all()
    # VTK's normal is the centre normal's direction; the reversed listing: VTK the same,
    # ours invalid about the same normal and identical about the reversed one
    nondegenerate = np.linalg.norm(np.cross(Q3[:, 2] - Q3[:, 0], Q3[:, 3] - Q3[:, 1]), axis=-1)
    nondegenerate = nondegenerate > 1e-6 * scale
    cos = np.einsum("mi,mi->m", vtk_normals(Q3), normals)
    assert (cos[nondegenerate] > 0.9).all()
    reverse = Q3[:, ::-1]
    np.testing.assert_allclose(
        vtk_measure("quad", reverse, "Shape"), shape, rtol=VTK_RTOL, atol=VTK_ATOL
    )
    assert not rp.mean_ratio(reverse, normals)[1][valid].any()
    q_rev, valid_rev = rp.mean_ratio(reverse, -normals)
    np.testing.assert_array_equal(valid_rev, valid)
    np.testing.assert_allclose(q_rev, q, rtol=1e-13, atol=1e-15)


@needs_vtk
def test_planar_quads_against_vtk_in_the_plane():
    """The 2-D path (normal +z) on quads in the plane z = 0: VTK's shape where valid, and
    valid exactly where VTK's scaled Jacobian is > 0 and VTK's normal is +z (VTK's metrics
    themselves do not see a clockwise listing)."""
    Q2 = quads(np.random.default_rng(12))
    flat = np.concatenate([Q2, np.zeros((*Q2.shape[:2], 1))], axis=-1)
    q, valid = rp.mean_ratio(Q2)
    shape = vtk_measure("quad", flat, "Shape")
    sj = vtk_measure("quad", flat, "ScaledJacobian")
    up = vtk_normals(flat)[:, 2] > 0
    assert 0.2 < valid.mean() < 0.9 and (~up).any()
    np.testing.assert_array_equal(valid, (sj > 0) & up)
    worst = 2 * rp.corner_terms(Q2).min(axis=1)
    np.testing.assert_allclose(worst[valid], shape[valid], rtol=VTK_RTOL, atol=VTK_ATOL)
    np.testing.assert_allclose(rp.mean_ratio(flat, [0, 0, 1.0])[0], q, rtol=1e-14, atol=1e-16)


@needs_vtk
def test_quad_on_a_tilted_surface_normal():
    """Planar quads about a surface normal ``m`` at φ to the plane: every term scales by
    ``cos φ``, so ``min_k 2 t_k = cos φ · VTK shape`` on the valid ones."""
    rng = np.random.default_rng(5)
    Q3, normals = tilt(quads(rng, 100), rng)
    m = unit(normals + rng.normal(scale=0.3, size=normals.shape))
    cos = np.einsum("mi,mi->m", m, normals)
    keep = cos > 0.1
    Q3, normals, m, cos = Q3[keep], normals[keep], m[keep], cos[keep]
    worst = 2 * rp.corner_terms(Q3, m).min(axis=1)
    shape = vtk_measure("quad", Q3, "Shape")
    valid = rp.mean_ratio(Q3, m)[1]
    np.testing.assert_array_equal(valid, rp.mean_ratio(Q3, normals)[1])
    np.testing.assert_allclose(worst[valid], cos[valid] * shape[valid], rtol=1e-11, atol=1e-14)


@needs_vtk
def test_inverted_and_bowtie_quads_in_vtk():
    """What VTK returns for the invalid quads: a non-convex quad has shape 0 and a negative
    scaled Jacobian (its reflex corner), a symmetric bowtie 0 for both (its centre normal
    vanishes); ours: invalid about either normal."""
    Q = np.array(
        [
            [[0, 0, 0], [2, 0, 0], [0.3, 0.3, 0], [0, 2, 0]],  # reflex corner at node 2
            [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],  # symmetric bowtie
            [[0, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1.5, 0]],  # asymmetric bowtie
        ]
    )
    shape = vtk_measure("quad", Q, "Shape")
    sj = vtk_measure("quad", Q, "ScaledJacobian")
    np.testing.assert_array_equal(shape, 0.0)
    assert sj[0] < 0 and sj[1] == 0 and sj[2] < 0
    for n in ([0, 0, 1.0], [0, 0, -1.0]):
        assert not rp.mean_ratio(Q, n)[1].any()
        assert not rp.mean_ratio(Q[..., :2] if n[2] > 0 else Q[:, ::-1, :2])[1].any()


# --- closed forms ------------------------------------------------------------------------


@pytest.mark.parametrize("n", NS)
def test_regular_polygons_have_mean_ratio_one(n):
    rng = np.random.default_rng(n)
    m = 20
    X2 = rp.regular_polygons(n, m, radius=10.0 ** rng.uniform(-3, 3, m)) + rng.uniform(
        -5, 5, (m, 1, 2)
    )
    X3, normals = tilt(X2, rng)
    for q, valid in (rp.mean_ratio(X2), rp.mean_ratio(X3, normals)):
        assert valid.all()
        np.testing.assert_allclose(q, 1.0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(rp.corner_terms(X3, normals), 0.5, rtol=0, atol=1e-13)
    # listed clockwise: invalid, every term -1/2
    for q, valid in (rp.mean_ratio(X2[:, ::-1]), rp.mean_ratio(X3, -normals)):
        assert not valid.any()
        np.testing.assert_allclose(q, -1.0, rtol=0, atol=1e-13)


def test_triangle_closed_form_and_equal_terms():
    rng = np.random.default_rng(1)
    T = ccw(rng.uniform(-1, 1, (500, 3, 2)))
    t = rp.corner_terms(T)
    np.testing.assert_allclose(t, np.repeat(t[:, :1], 3, axis=1), rtol=1e-10, atol=1e-15)
    u, v = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    area = 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    lsq = np.sum((T - np.roll(T, 1, axis=1)) ** 2, axis=(1, 2))
    np.testing.assert_allclose(rp.mean_ratio(T)[0], 4 * np.sqrt(3) * area / lsq, rtol=1e-12)


@pytest.mark.parametrize("n", (3, 4, 5, 7, 10))
def test_mean_ratio_invariances(n):
    """Scaling, rotation (with the normal), translation and the choice of the first node."""
    rng = np.random.default_rng(100 + n)
    X2 = rp.random_polygons(200, n, seed=n, noise=0.25)
    q, valid = rp.mean_ratio(X2)
    assert 0.2 < valid.mean()
    X3, normals = tilt(X2, rng, warp=0.0)
    q3, valid3 = rp.mean_ratio(X3, normals)
    np.testing.assert_allclose(q3, q, rtol=1e-11, atol=1e-13)
    np.testing.assert_array_equal(valid3, valid)
    np.testing.assert_allclose(rp.mean_ratio(1e4 * X2 - 3e3)[0], q, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(rp.mean_ratio(np.roll(X2, 2, axis=1))[0], q, rtol=1e-13)
    # a non-planar polygon: rotation invariance with its normal, the 2-D path sees its shadow
    W3 = np.concatenate([X2, 0.3 * rng.uniform(-1, 1, (*X2.shape[:2], 1))], axis=-1)
    Q = rotations(len(W3), rng)
    qw = rp.mean_ratio(W3, [0, 0, 1.0])[0]
    np.testing.assert_allclose(
        rp.mean_ratio(np.einsum("mij,mkj->mki", Q, W3), Q[:, :, 2])[0],
        qw,
        rtol=1e-11,
        atol=1e-13,
    )
    assert (qw[valid] < q[valid]).all()  # out-of-plane parts raise the trace only
    np.testing.assert_array_equal(rp.corner_dets(W3, [0, 0, 1.0]) > 0, rp.corner_dets(X2) > 0)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("parameter_set", rp.PARAMETER_SETS)
def test_regular_polygons_stay_regular(n, parameter_set):
    """A counter-clockwise regular n-gon is an eigenpolygon (``η_1``): transformed and scaled
    it is the same regular n-gon turned about its centre, of the same size; relaxed, still
    regular (a smaller one)."""
    rng = np.random.default_rng(n)
    lam, theta = rp.default_parameters(n, parameter_set)
    X2 = 3.0 * rp.regular_polygons(n, 5, phase=rng.uniform(0, 7, 5)) + [1.0, -2.0]
    X3, normals = tilt(X2, rng)
    for X, N in ((X2, None), (X3, normals)):
        Y = rp.transform(X, N, lam, theta)
        q, valid = rp.mean_ratio(Y, N)
        assert valid.all()
        np.testing.assert_allclose(q, 1.0, rtol=0, atol=1e-12)
        c = X.mean(axis=1, keepdims=True)
        np.testing.assert_allclose(Y.mean(axis=1, keepdims=True), c, rtol=1e-12, atol=1e-12)
        radius = np.linalg.norm(X - c, axis=-1)
        np.testing.assert_allclose(np.linalg.norm(Y - c, axis=-1), radius, rtol=1e-12)
        Z = rp.transform(X, N, lam, theta, relaxation=0.3)
        np.testing.assert_allclose(rp.mean_ratio(Z, N)[0], 1.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", (3, 4, 5, 6, 9))
def test_transform_keeps_centroid_and_perimeter(n):
    rng = np.random.default_rng(200 + n)
    X2 = rp.random_polygons(100, n, seed=n, noise=0.8)
    W3, normals = tilt(X2, rng, warp=0.4)  # off its plane: a polygon on a curved surface
    for X, N in ((X2, None), (W3, normals)):
        c = X.mean(axis=1)
        perimeter = np.linalg.norm(X - np.roll(X, 1, axis=1), axis=-1).sum(axis=1)
        for rho in (1.0, 0.4):
            Y = rp.transform(X, N, relaxation=rho)
            np.testing.assert_allclose(Y.mean(axis=1), c, rtol=1e-12, atol=1e-12 * np.abs(X).max())
        Y = rp.transform(X, N)
        np.testing.assert_allclose(
            np.linalg.norm(Y - np.roll(Y, 1, axis=1), axis=-1).sum(axis=1), perimeter, rtol=1e-12
        )
        # the relaxation is the convex combination of the old nodes and the scaled new ones
        np.testing.assert_allclose(
            rp.transform(X, N, relaxation=0.4), 0.6 * X + 0.4 * Y, rtol=1e-13, atol=1e-12
        )


@pytest.mark.parametrize("n", (3, 4, 5, 8))
def test_transform_equivariance(n):
    """Rotating (with the normal), translating or scaling the input does the same to the
    output; the 2-D path is the 3-D one in the plane z = 0."""
    rng = np.random.default_rng(300 + n)
    X2 = rp.random_polygons(50, n, seed=n, noise=0.5)
    lam, theta = 0.3, np.pi / 5
    Y2 = rp.transform(X2, lam=lam, theta=theta, relaxation=0.7)
    X3 = np.concatenate([X2, np.zeros((*X2.shape[:2], 1))], axis=-1)
    Y3 = rp.transform(X3, [0, 0, 1.0], lam, theta, relaxation=0.7)
    np.testing.assert_allclose(Y3[..., :2], Y2, rtol=1e-13, atol=1e-14)
    np.testing.assert_array_equal(Y3[..., 2], 0.0)
    np.testing.assert_allclose(rp.corner_dets(X3, [0, 0, 1.0]), rp.corner_dets(X2), rtol=1e-14)
    Q = rotations(len(X3), rng)
    shift = rng.uniform(-10, 10, (len(X3), 1, 3))
    moved = 2.5 * np.einsum("mij,mkj->mki", Q, X3) + shift
    Ym = rp.transform(moved, Q[:, :, 2], lam, theta, relaxation=0.7)
    np.testing.assert_allclose(
        Ym, 2.5 * np.einsum("mij,mkj->mki", Q, Y3) + shift, rtol=1e-12, atol=1e-12
    )


@pytest.mark.parametrize("parameter_set", rp.PARAMETER_SETS)
@pytest.mark.parametrize("n", range(3, 11))
def test_iterating_the_transform_regularizes(n, parameter_set):
    """From random (often invalid) polygons, the default parameters reach q = 1 (book
    Theorem 5.1), planar and on a tilted plane."""
    rng = np.random.default_rng(400 + n)
    lam, theta = rp.default_parameters(n, parameter_set)
    X2 = rp.random_polygons(100, n, seed=n, noise=0.6)
    X3, normals = tilt(X2, rng)
    for X, N in ((X2, None), (X3, normals)):
        size = np.linalg.norm(X - X.mean(1, keepdims=True), axis=-1).mean()
        for _ in range(300):
            X = rp.transform(X, N, lam, theta)
        q, valid = rp.mean_ratio(X, N)
        assert valid.all()
        np.testing.assert_allclose(q, 1.0, rtol=0, atol=1e-9)
        assert (
            np.isfinite(X).all()
            and np.abs(np.log(np.abs(X - X.mean(1, keepdims=True)).max() / size)) < 5
        )


def test_non_regularizing_parameters():
    """λ = 1/2, θ = 1.5 for pentagons: ``η_2`` dominates (not regularizing); the iteration
    goes to the regular pentagram {5/2}, whose corners are all convex: the corner-determinant
    validity (here and in the authors' code) does not see the self-intersection."""
    n, lam, theta = 5, 0.5, 1.5
    eta = rp.eigenvalues(n, lam, theta)
    assert not rp.is_regularizing(n, lam, theta) and np.argmax(eta) == 2
    X = rp.random_polygons(20, n, seed=1, noise=0.3)
    for _ in range(200):
        X = rp.transform(X, lam=lam, theta=theta)
    star = rp.regular_polygons(n)[:, (2 * np.arange(n)) % n]
    q_star, valid_star = rp.mean_ratio(star)
    assert valid_star.all() and 0.4 < q_star[0] < 0.5
    q, valid = rp.mean_ratio(X)
    assert valid.all()
    np.testing.assert_allclose(q, q_star[0], rtol=1e-9)


def test_small_theta_fails_the_check_but_still_regularizes_with_scaling():
    """θ < π/(2n): ``η_0 = 1`` (the translation) exceeds ``η_1``, so the check of eq. 5.11
    says no (the unscaled iteration shrinks polygons to their centroid); the scaling about
    the centroid discards that mode, and ``η_1`` still beats ``η_2..η_{n-1}`` here."""
    n, lam, theta = 4, 0.5, np.pi / 16
    eta = rp.eigenvalues(n, lam, theta)
    assert not rp.is_regularizing(n, lam, theta)
    assert eta[0] > eta[1] > eta[2:].max()
    X = rp.random_polygons(20, n, seed=2, noise=0.5)
    for _ in range(300):
        X = rp.transform(X, lam=lam, theta=theta)
    np.testing.assert_allclose(rp.mean_ratio(X)[0], 1.0, rtol=0, atol=1e-9)


# --- eigenvalues -------------------------------------------------------------------------


def real_matrix(n: int, lam: float, theta: float) -> np.ndarray:
    """The ``2n × 2n`` matrix of eq. 5.26 (unscaled), built from the coefficients."""
    c1, c2, c3 = rp.transformation_coefficients(n, lam, theta)
    R = np.array([[0.0, 1.0], [-1.0, 0.0]])  # (dx, dy) -> (dy, -dx)
    M = np.zeros((2 * n, 2 * n))
    for k in range(n):
        blocks = {(k + 1) % n: c1 * R + c2 * np.eye(2), (k - 1) % n: -c1 * R + c2 * np.eye(2)}
        for j, block in blocks.items():
            M[2 * k : 2 * k + 2, 2 * j : 2 * j + 2] += block
        M[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] += c3 * np.eye(2)
    return M


@pytest.mark.parametrize("n", (3, 4, 6, 9))
@pytest.mark.parametrize("lam,theta", [(0.5, None), (0.3, 0.9), (0.8, 0.2)])
def test_eigenvalues_are_those_of_the_real_form(n, lam, theta):
    """Eq. 5.11 against the eigenvalues of eq. 5.26's matrix (each ``η_k`` double), and the
    real form against the complex one of Def. 5.1."""
    theta = np.pi / n if theta is None else theta
    eta = rp.eigenvalues(n, lam, theta)
    got = np.sort(np.linalg.eigvals(real_matrix(n, lam, theta)).real)
    np.testing.assert_allclose(got, np.sort(np.repeat(eta, 2)), rtol=1e-10, atol=1e-12)
    X = rp.random_polygons(10, n, seed=n)
    z = X[..., 0] + 1j * X[..., 1]
    w = complex(lam, (1 - lam) * np.tan(theta))
    z1 = (
        w * (1 - np.conj(w)) * np.roll(z, 1, axis=1)
        + (abs(w) ** 2 + abs(1 - w) ** 2) * z
        + np.conj(w) * (1 - w) * np.roll(z, -1, axis=1)
    )
    Y = np.einsum("ij,mj->mi", real_matrix(n, lam, theta), X.reshape(10, -1)).reshape(X.shape)
    np.testing.assert_allclose(Y[..., 0] + 1j * Y[..., 1], z1, rtol=1e-12, atol=1e-12)
    # transform = this map, then the scaling about the centroid
    c = z.mean(axis=1, keepdims=True)
    s = np.abs(z - np.roll(z, 1, 1)).sum(1) / np.abs(z1 - np.roll(z1, 1, 1)).sum(1)
    expected = c + s[:, None] * (z1 - c)
    T = rp.transform(X, lam=lam, theta=theta)
    np.testing.assert_allclose(T[..., 0] + 1j * T[..., 1], expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("n", range(3, 11))
def test_lemma_5_7_interval(n):
    """λ = 1/2 regularises iff π/(2n) <= θ <= 3π/(2n) (book Lemma 5.7); the defaults do."""
    for parameter_set in rp.PARAMETER_SETS:
        assert rp.is_regularizing(n, *rp.default_parameters(n, parameter_set))
    lo, hi = np.pi / (2 * n), 3 * np.pi / (2 * n)
    for theta in np.arange(0.05, np.pi / 2, 0.05):
        if min(abs(theta - lo), abs(theta - hi)) < 1e-9:
            continue
        assert rp.is_regularizing(n, 0.5, theta) == (lo <= theta <= hi), theta


# --- parameters, coefficients, published values ------------------------------------------


def test_parameters_and_coefficients():
    assert rp.default_parameters(5) == (0.5, pytest.approx(np.pi / 5))
    assert rp.default_parameters(3) == (0.5, pytest.approx(np.pi / 3))
    assert rp.default_parameters(3, "book-examples") == (0.5, pytest.approx(np.pi / 4))
    assert rp.default_parameters(4, "book-examples") == (0.5, pytest.approx(np.pi / 6))
    assert rp.default_parameters(7, "book-examples") == (0.5, pytest.approx(np.pi / 7))
    c1, c2, c3 = rp.transformation_coefficients(4)  # λ = 1/2, θ = π/4: tan θ = 1
    assert (c1, c2, c3) == (pytest.approx(0.5), pytest.approx(0.0, abs=1e-15), pytest.approx(1))
    c1, c2, c3 = rp.transformation_coefficients(3, 0.3, 0.9)
    assert c1 == pytest.approx(0.7 * np.tan(0.9), rel=1e-15)
    assert c2 == pytest.approx(0.21 - c1 * c1, rel=1e-15)
    assert c3 + 2 * c2 == pytest.approx(1.0, rel=1e-15)
    for bad in ({"lam": 0.0, "theta": 0.5}, {"lam": 1.0, "theta": 0.5}, {"lam": 0.5}):
        with pytest.raises(ValueError):
            rp.transformation_coefficients(4, **bad)
    with pytest.raises(ValueError):
        rp.eigenvalues(4, 0.5, np.pi / 2)
    with pytest.raises(ValueError):
        rp.default_parameters(4, "book")
    with pytest.raises(ValueError):
        rp.mean_ratio(np.zeros((1, 4, 3)))  # 3-D needs normals
    with pytest.raises(ValueError):
        rp.mean_ratio(np.zeros((1, 4, 2)), [0, 0, 1.0])
    with pytest.raises(ValueError):
        rp.mean_ratio(np.zeros((1, 2, 2)))


#: The authors' test nodes (``MathematicsTestUtilities::getSampleNodes``).
SAMPLE_NODES = np.array(
    [
        [6.207745451271750, 6.047292283197333],
        [3.871441731416897, 8.962211743918193],
        [3.851480604892402, 6.612463251649158],
        [6.381051765134135, 2.996953307256387],
        [8.556975503241231, 7.629532136943106],
        [0.938376484716864, 1.081169718593975],
        [3.975393812489129, 6.204528406802986],
        [6.309683676346705, 9.709797463627504],
        [6.725611567202442, 0.541767102371060],
        [8.335806041391313, 8.285845003094725],
    ]
)

#: ``PolygonAlgorithms.getMeanRatio``: polygon (node indices), expected mean ratio (-1:
#: invalid).
PUBLISHED_MEAN_RATIOS = [
    ([8, 2, 3], -1.0),
    ([6, 5, 8], 9.954063108377308e-01),
    ([4, 0, 7, 1], -1.0),
    ([3, 9, 7, 5], 6.193918675611152e-01),
    ([7, 2, 4, 9, 3], -1.0),
    ([9, 1, 4, 7, 8], 3.485354135089186e-01),
    ([2, 0, 5, 9, 6, 3], -1.0),
    ([2, 3, 1, 5, 4, 7], 5.103058748841401e-01),
    ([9, 2, 3, 0, 4, 6, 8], -1.0),
    ([8, 7, 2, 0, 4, 1, 6], 4.691307597322946e-01),
]


@pytest.mark.parametrize("nodes,expected", PUBLISHED_MEAN_RATIOS)
def test_published_mean_ratios(nodes, expected):
    X2 = SAMPLE_NODES[nodes][None]
    q, valid = rp.mean_ratio(X2)
    assert valid[0] == (expected > 0)
    if expected > 0:
        assert q[0] == pytest.approx(expected, rel=1e-12)


def test_published_transform_scale_relax():
    """``CommonAlgorithms.transformAndScaleElement`` and ``transformScaleAndRelaxElement``
    (λ = 0.3, θ = π/5, ρ = 0.7) and ``applyEdgeLengthScaling``."""
    X = np.array([[6.0, -8.0], [8.0, -4.0], [-7.0, 1.0], [8.0, 9.0], [3.0, 9.0]])[None]
    scaled = [
        [+0.955412051458474, -6.836136432133172],
        [+9.828471223820758, +2.138754261004771],
        [+0.138965075543568, +1.053163587137887],
        [+9.598106992441132, +3.244484494788414],
        [-2.520955343263935, +7.399734089202100],
    ]
    relaxed = [
        [+2.468788436020932, -7.185295502493220],
        [+9.279929856674531, +0.297127982703340],
        [-2.002724447119503, +1.037214510996521],
        [+9.118674894708793, +4.971139146351890],
        [-0.864668740284754, +7.879813862441470],
    ]
    np.testing.assert_allclose(rp.transform(X, lam=0.3, theta=np.pi / 5)[0], scaled, atol=1e-12)
    np.testing.assert_allclose(
        rp.transform(X, lam=0.3, theta=np.pi / 5, relaxation=0.7)[0], relaxed, atol=1e-12
    )


def test_published_eigenvalues():
    """``GeneralizedPolygonTransformation.getEigenvalues`` for a triangle and a 14-gon."""
    np.testing.assert_allclose(
        rp.eigenvalues(3, 0.3, 0.723 * np.pi / 2),
        [1.0, 9.782099241153723, 4.565315750906144],
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        rp.eigenvalues(14, 0.77, 0.334 * np.pi / 2),
        [
            1.000000000000000e00, 1.083942769210607e00, 1.088124831730763e00,
            1.011717878788722e00, 8.698552444844360e-01, 6.906345633729032e-01,
            5.095526893456727e-01, 3.624751083772805e-01, 2.785323391666739e-01,
            2.743502766465173e-01, 3.507572295885588e-01, 4.926198638928445e-01,
            6.718405450043772e-01, 8.529224190316078e-01,
        ],
        rtol=1e-12,
    )  # fmt: skip
    # the 14-gon with these parameters is not regularizing (η_2 > η_1)
    assert not rp.is_regularizing(14, 0.77, 0.334 * np.pi / 2)


@needs_vtk
def test_newell_normals():
    rng = np.random.default_rng(9)
    X3, normals = tilt(rp.random_polygons(50, 6, seed=3, noise=0.2), rng)
    np.testing.assert_allclose(rp.newell_normals(X3), normals, rtol=0, atol=1e-10)
    np.testing.assert_allclose(rp.newell_normals(X3), unit(vtk_normals(X3)), atol=1e-6)
