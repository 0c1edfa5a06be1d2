"""Tests of ``benchmarks/peers.py``: gmsh/Mmg adapters, the distortion and the global optimum."""

from __future__ import annotations

import numpy as np
import peers
import pytest

import hepsmooth as hs

H = 0.2  # 734 tets, 235 nodes (35 interior)
AMOUNT = 0.5
SEED = 0


def _random_tets(n_points: int = 10, n_tets: int = 16, seed: int = 3) -> tuple:
    """Random tets on shared random nodes, each positively oriented, none near-flat."""
    rng = np.random.default_rng(seed)
    points = rng.random((n_points, 3))
    tets = np.array([rng.choice(n_points, 4, replace=False) for _ in range(4 * n_tets)])
    flip = peers.signed_volumes(points, tets) < 0
    tets[flip] = tets[flip][:, [0, 1, 3, 2]]
    tets = tets[peers.tet_quality(points, tets) > 0.1][:n_tets]
    assert len(tets) == n_tets
    return points, tets


def _central_differences(points: np.ndarray, tets: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    fd = np.zeros_like(points)
    for i in range(len(points)):
        for c in range(3):
            up, down = points.copy(), points.copy()
            up[i, c] += eps
            down[i, c] -= eps
            f_up = peers.mean_quality_and_gradient(up, tets)[0]
            f_down = peers.mean_quality_and_gradient(down, tets)[0]
            fd[i, c] = (f_up - f_down) / (2 * eps)
    return fd


def _stats(points: np.ndarray, tets: np.ndarray) -> tuple[float, float]:
    q = peers.tet_quality(points, tets)
    return float(q.min()), float(q.mean())


def _assert_cube_boundary_kept(points, tets, start, start_tets) -> None:
    """The result's boundary = its nodes on the cube faces = the start's boundary nodes."""
    on_faces = peers.on_cube_faces(points)
    np.testing.assert_array_equal(peers.boundary_mask(points, tets), on_faces)
    before = start[peers.boundary_mask(start, start_tets)]
    np.testing.assert_array_equal(np.unique(points[on_faces], axis=0), np.unique(before, axis=0))


@pytest.fixture(scope="module")
def box() -> tuple[np.ndarray, np.ndarray]:
    pytest.importorskip("gmsh")
    return peers.box_tet_mesh(H)


@pytest.fixture(scope="module")
def distorted(box) -> np.ndarray:
    return peers.distort(*box, AMOUNT, SEED)


# --- the objective of the global optimum ---------------------------------------------------


def test_signed_mean_ratio_is_hepsmooths_mean_ratio(box, distorted):
    tets = box[1]
    q = peers.signed_mean_ratio(distorted, tets)
    np.testing.assert_allclose(q, hs.tet_mean_ratio(distorted[tets]), rtol=0, atol=1e-12)
    mean, _ = peers.mean_quality_and_gradient(distorted, tets)
    assert abs(mean - hs.tet_mean_ratio(distorted[tets]).mean()) <= 1e-12
    mirrored = peers.signed_mean_ratio(distorted, tets[:, [0, 1, 3, 2]])
    np.testing.assert_allclose(mirrored, -q, rtol=0, atol=1e-12)


def test_gradient_matches_central_differences():
    points, tets = _random_tets()
    _, grad = peers.mean_quality_and_gradient(points, tets)
    fd = _central_differences(points, tets)
    assert np.abs(fd).max() > 1e-3
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_gradient_of_the_signed_extension_on_inverted_tets():
    points, tets = _random_tets(seed=4)
    tets[:3] = tets[:3, [0, 1, 3, 2]]
    assert (peers.signed_mean_ratio(points, tets)[:3] < 0).all()
    _, grad = peers.mean_quality_and_gradient(points, tets)
    fd = _central_differences(points, tets)
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


def test_global_optimum_is_at_least_getme(box, distorted):
    pytest.importorskip("scipy")
    points, tets = box
    free = ~peers.boundary_mask(points, tets)
    optimum, info = peers.global_optimum(distorted, tets, free)
    getme = hs.smooth_mesh(hs.Mesh(distorted, [hs.CellBlock("tetra", tets)]), "getme-simultaneous")
    _, getme_mean = _stats(getme.points, tets)
    q_min, q_mean = _stats(optimum, tets)
    assert info["mean"] == q_mean and info["min"] == q_min > 0
    assert q_mean > _stats(distorted, tets)[1] + 0.02
    assert q_mean >= getme_mean - 1e-3
    np.testing.assert_array_equal(optimum[~free], distorted[~free])
    assert info["iterations"] > 0 and info["evaluations"] >= info["iterations"]
    assert info["seconds"] > 0 and isinstance(info["message"], str)


# --- the box mesh and its distortion --------------------------------------------------------


def test_box_tet_mesh_is_valid_and_its_boundary_is_the_cube(box):
    points, tets = box
    assert points.dtype == np.float64 and tets.dtype == np.int64 and tets.shape[1] == 4
    np.testing.assert_array_equal(np.unique(tets), np.arange(len(points)))
    assert (peers.tet_quality(points, tets) > 0).all()
    assert (points >= 0).all() and (points <= 1).all()
    np.testing.assert_array_equal(peers.boundary_mask(points, tets), peers.on_cube_faces(points))
    assert abs(peers.signed_volumes(points, tets).sum() / 6 - 1.0) < 1e-12
    again = peers.box_tet_mesh(H)
    assert np.array_equal(again[0], points) and np.array_equal(again[1], tets)


@pytest.mark.parametrize("amount", [AMOUNT, 2.0])
def test_distort_moves_the_interior_and_keeps_the_mesh_valid(box, amount):
    points, tets = box
    start = points.copy()
    moved = peers.distort(points, tets, amount, SEED)
    np.testing.assert_array_equal(points, start)
    boundary = peers.boundary_mask(points, tets)
    np.testing.assert_array_equal(moved[boundary], points[boundary])
    assert (moved[~boundary] != points[~boundary]).any(axis=1).all()
    assert (peers.tet_quality(moved, tets) > 0).all()
    np.testing.assert_array_equal(peers.distort(points, tets, amount, SEED), moved)


def test_distort_half_is_clearly_distorted(box, distorted):
    q_min, q_mean = _stats(*box)
    d_min, d_mean = _stats(distorted, box[1])
    assert d_min < q_min / 2
    assert d_mean < q_mean - 0.02


# --- gmsh and Mmg -----------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["", "Netgen", "Relocate3D"])
def test_gmsh_optimize_improves_and_keeps_the_boundary(box, distorted, method):
    points, tets, seconds = peers.gmsh_optimize(H, distorted, method)
    assert seconds > 0 and tets.dtype == np.int64
    np.testing.assert_array_equal(np.unique(tets), np.arange(len(points)))
    q_min, q_mean = _stats(points, tets)
    d_min, d_mean = _stats(distorted, box[1])
    assert q_min > d_min and q_mean > d_mean
    _assert_cube_boundary_kept(points, tets, distorted, box[1])
    if method == "Relocate3D":
        np.testing.assert_array_equal(tets, box[1])


def test_gmsh_optimize_rejects_other_points(box, distorted, monkeypatch):
    with pytest.raises(ValueError, match="shape"):
        peers.gmsh_optimize(H, distorted[:-1], "")
    shifted = (box[0] + 1e-9, box[1])
    monkeypatch.setattr(peers, "_reference_box", lambda h: shifted)
    with pytest.raises(RuntimeError, match="different box mesh"):
        peers.gmsh_optimize(H, distorted, "")


@pytest.mark.parametrize("swaps", [False, True])
def test_mmg_optimize_improves_and_keeps_the_boundary(box, distorted, swaps):
    pytest.importorskip("mmgpy")
    points, tets, seconds = peers.mmg_optimize(distorted, box[1], swaps=swaps)
    assert seconds > 0 and points.shape == distorted.shape
    q_min, q_mean = _stats(points, tets)
    d_min, d_mean = _stats(distorted, box[1])
    assert q_min > d_min and q_mean > d_mean
    boundary = peers.boundary_mask(distorted, box[1])
    np.testing.assert_array_equal(points[boundary], distorted[boundary])
    _assert_cube_boundary_kept(points, tets, distorted, box[1])
    if not swaps:
        np.testing.assert_array_equal(tets, box[1])
