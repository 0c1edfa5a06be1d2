"""The numba-backed public API against the plain-NumPy reference (hepsmooth.testing.reference).

The reference is written from docs/spec.md alone, independently of the kernels; the first
tests pin the reference itself to the specification's known values, the rest compare the API
with it on random batches of n-gonal pyramids.
"""

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid, regular_tetrahedron
from hepsmooth.methods import PAPER_METHODS
from hepsmooth.testing import reference as ref
from hepsmooth.testing.samples import mixed_elements

from ..helpers import close

NS = (3, 4, 5, 6, 8)
SIZES = (0, 1, 37)
F64 = {"rtol": 1e-12, "atol": 1e-12}
F32 = {"rtol": 1e-4, "atol": 1e-4}


def regularity_array(X):
    return np.stack([np.asarray(c, dtype=np.float64) for c in hs.regularity(X)], axis=-1)


# --- the reference against the specification's known values -------------------------------


def test_reference_known_values():
    P = regular_pyramid(6)[None]
    assert ref.mean_ratio(P)[0] == pytest.approx(0.8585, abs=5e-5)
    assert ref.energy(P)[0] == pytest.approx(0.6547, abs=5e-5)
    assert ref.volume(P)[0] == pytest.approx(np.sqrt(3.0) / 2.0, rel=1e-14)
    T = regular_tetrahedron()[None]
    assert ref.tet_mean_ratio(T)[0] == pytest.approx(1.0, rel=1e-14)
    assert ref.tet_energy(T)[0] == pytest.approx(1.0 / 3.0, rel=1e-14)
    assert ref.tet_mean_ratio(T[:, [1, 0, 2, 3]])[0] == 0.0
    for n in NS:
        P = regular_pyramid(n)[None]
        np.testing.assert_allclose(ref.regularity(P), 0.0, atol=1e-14)
        assert ref.valid(P)[0]
        if n % 2 == 0:
            np.testing.assert_allclose(ref.diagonal_centers(P), 0.0, atol=1e-15)


def test_reference_normals_inward():
    """Consistent normals point into a regular (convex, positive) element (docs/spec.md §1.1)."""
    for n in NS:
        P = regular_pyramid(n)[None]
        N = ref.normals(P)
        C = ref.face_centroids(P)
        inside = P.mean(axis=1, keepdims=True) - C
        assert (np.einsum("nki,nki->nk", N, inside) > 0).all()
    P = regular_pyramid(6)[None]
    inside = P.mean(axis=1, keepdims=True) - ref.face_centroids(P)
    d = np.einsum("nki,nki->nk", ref.normals(P, "paper"), inside)
    np.testing.assert_array_equal(d[0, 4:] < 0, True)  # the paper's n5, n6, n7 point out


def test_reference_tet_getme_normals_inward():
    T = regular_tetrahedron()[None]
    moved = ref.tet_getme(T, 0.1)
    c = T.mean(axis=1, keepdims=True)
    # every vertex moves away from its opposite face, i.e. away from the centroid
    assert (np.linalg.norm(moved - c, axis=-1) > np.linalg.norm(T - c, axis=-1)).all()


def test_reference_decomposition_regularizes():
    """docs/spec.md §1.4: decomposition GETMe, normalized, σ = 0.5, noise 0.2.

    All CVs are below 1e-4 after 200 steps.
    """
    rng = np.random.default_rng(7)
    X = regular_pyramid(6) + 0.2 * rng.standard_normal((16, 7, 3))
    for _ in range(200):
        X = ref.smooth_step(X, "decomposition", 0.5)
    assert ref.regularity(X).max() < 1e-4
    assert (ref.volume(X) > 0).all()
    b = X[:, :6]
    c = b.mean(axis=1)
    ratio = np.linalg.norm(X[:, 6] - c, axis=-1) / np.linalg.norm(b - c[:, None], axis=-1).mean(1)
    np.testing.assert_allclose(ratio, 1.049, atol=5e-4)


def test_reference_normalize_and_relaxation():
    X = mixed_elements(6, 5, 1)
    Y = 3.0 * X[:, ::-1] + 1.0
    Z = ref.normalize(Y, X)
    np.testing.assert_allclose(Z.mean(axis=1), X.mean(axis=1), atol=1e-12)
    np.testing.assert_allclose(ref._centroid_and_size(Z)[1], ref._centroid_and_size(X)[1])
    np.testing.assert_array_equal(ref.smooth_step(X, "face-normal", 0.3, relaxation=0.0), X)
    np.testing.assert_allclose(ref.smooth_step(X, "apex", 0.0, normalize=False), X)


# --- the API against the reference ---------------------------------------------------


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("N", SIZES)
def test_normals_and_centroids(n, N):
    X = mixed_elements(n, N, 10 * n + N)
    orientations = ("consistent", "paper") if n == 6 else ("consistent",)
    for o in orientations:
        close(hs.normals(X, orientation=o), ref.normals(X, o), **F64)
    close(hs.face_centroids(X), ref.face_centroids(X), **F64)


def test_paper_orientation_rejected_for_other_n():
    for n in (3, 4, 5, 8):
        X = mixed_elements(n, 2, n)
        with pytest.raises(ValueError):
            ref.normals(X, "paper")
        with pytest.raises(ValueError):
            hs.normals(X, orientation="paper")


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("method", PAPER_METHODS)
@pytest.mark.parametrize("scaling", ["sqrt", "unit"])
def test_transform(n, method, scaling):
    X = mixed_elements(n, 37, n)
    orientations = ("consistent", "paper") if n == 6 else ("consistent",)
    for o in orientations:
        for sigma in (0.0, 0.1, 0.7):
            got = hs.transform(X, method, sigma=sigma, orientation=o, scaling=scaling)
            close(got, ref.transform(X, method, sigma, o, scaling), **F64)
    for N in (0, 1):
        got = hs.transform(X[:N], method, 0.3, scaling=scaling)
        assert got.shape == (N, n + 1, 3)
        close(got, ref.transform(X[:N], method, 0.3, scaling=scaling), **F64)
    single = hs.transform(X[5], method, 0.3, scaling=scaling)
    assert single.shape == (n + 1, 3)
    close(single, ref.transform(X[5:6], method, 0.3, scaling=scaling)[0], **F64)


@pytest.mark.parametrize("n", NS)
def test_transform_float32(n):
    X = mixed_elements(n, 37, 100 + n, np.float32)
    for method in PAPER_METHODS:
        for scaling in ("sqrt", "unit"):
            got = hs.transform(X, method, sigma=0.2, scaling=scaling)
            assert got.dtype == np.float32
            close(got, ref.transform(X, method, 0.2, scaling=scaling), **F32)


def test_transform_degenerate_face():
    """A zero normal gives ν = 0: the node stays at its origin (docs/spec.md §1.2)."""
    X = regular_pyramid(6)[None].copy()
    X[0, 2] = X[0, 1]  # face 0 = (b1, b2, a) collapses
    assert np.all(ref.normals(X)[0, 0] == 0)
    for method in PAPER_METHODS:
        got = hs.transform(X, method, sigma=0.3)
        assert np.isfinite(got).all()
        close(got, ref.transform(X, method, 0.3), **F64)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("N", SIZES)
def test_quality(n, N):
    X = mixed_elements(n, N, 1000 + 10 * n + N)
    expected_tets = ref.decompose(X)
    got_tets = hs.decompose(X)
    assert got_tets.shape == expected_tets.shape
    close(got_tets, expected_tets, **F64)
    close(hs.energy(X), ref.energy(X), **F64)
    close(hs.mean_ratio(X), ref.mean_ratio(X), **F64)
    close(hs.volume(X), ref.volume(X), **F64)
    np.testing.assert_array_equal(hs.valid(X), ref.valid(X))
    T = expected_tets.reshape(-1, 4, 3)
    close(hs.tet_mean_ratio(T), ref.tet_mean_ratio(T), **F64)
    # Planarity and apex offset go through the best-fit plane normal, an eigenvector,
    # whose error is ~ eps / (gap between the two smallest singular values): allow
    # 1e-10 there (it is far from tight for these well-separated random bases).
    got, expected = regularity_array(X), ref.regularity(X)
    assert got.shape == (N, 6)
    close(got[:, :4], expected[:, :4], **F64)
    close(got[:, 4:], expected[:, 4:], 1e-10)


@pytest.mark.parametrize("n", NS)
def test_quality_single(n):
    X = mixed_elements(n, 3, 2000 + n)
    x = X[1]
    assert isinstance(hs.energy(x), float)
    close(hs.energy(x), ref.energy(X)[1], **F64)
    close(hs.mean_ratio(x), ref.mean_ratio(X)[1], **F64)
    close(hs.volume(x), ref.volume(X)[1], **F64)
    assert hs.valid(x) == ref.valid(X)[1]
    close(hs.decompose(x), ref.decompose(X)[1], **F64)
    tets = ref.decompose(X)[1]
    close(hs.tet_mean_ratio(tets[0]), ref.tet_mean_ratio(tets)[0], **F64)
    got = np.array([float(c) for c in hs.regularity(x)])
    close(got[:4], ref.regularity(X)[1, :4], **F64)
    close(got[4:], ref.regularity(X)[1, 4:], 1e-10)  # eigenvector


@pytest.mark.parametrize("n", NS)
def test_quality_float32(n):
    X = mixed_elements(n, 37, 3000 + n, np.float32)
    for name in ("energy", "mean_ratio", "volume"):
        got = getattr(hs, name)(X)
        assert got.dtype == np.float32
        close(got, getattr(ref, name)(X), **F32)
    close(hs.decompose(X), ref.decompose(X), **F32)
    T = ref.decompose(X).reshape(-1, 4, 3).astype(np.float32)
    close(hs.tet_mean_ratio(T), ref.tet_mean_ratio(T), **F32)
    close(regularity_array(X), ref.regularity(X), **F32)


@pytest.mark.parametrize("n", [4, 6, 8])
@pytest.mark.parametrize("N", SIZES)
def test_centers(n, N):
    X = mixed_elements(n, N, 4000 + n + N)
    c = ref.diagonal_centers(X)
    close(hs.energy(X, center="diagonals"), ref.energy(X, c), **F64)
    close(hs.mean_ratio(X, center="diagonals"), ref.mean_ratio(X, c), **F64)
    close(hs.decompose(X, center="diagonals"), ref.decompose(X, c), **F64)
    np.testing.assert_array_equal(hs.valid(X, center="diagonals"), ref.valid(X, c))
    rng = np.random.default_rng(n + N)
    given = X[:, :n].mean(axis=1) + 0.1 * rng.standard_normal((N, 3))
    close(hs.energy(X, center=given), ref.energy(X, given), **F64)
    close(hs.mean_ratio(X, center=given), ref.mean_ratio(X, given), **F64)
    close(hs.decompose(X, center=given), ref.decompose(X, given), **F64)
    np.testing.assert_array_equal(hs.valid(X, center=given), ref.valid(X, given))
    if N:
        close(hs.energy(X[0], center=given[0]), ref.energy(X[:1], given[:1])[0], **F64)
        close(hs.mean_ratio(X[0], center="diagonals"), ref.mean_ratio(X[:1], c[:1])[0], **F64)


def test_degenerate_elements():
    """Flat elements: every tet has det 0 → energy 1, mean ratio 0, invalid.

    docs/spec.md §2.2/2.3.
    """
    for n in NS:
        X = mixed_elements(n, 4, 5000 + n)
        X[..., 2] = 0.0
        np.testing.assert_array_equal(ref.energy(X), 1.0)
        close(hs.energy(X), ref.energy(X), **F64)
        close(hs.mean_ratio(X), ref.mean_ratio(X), **F64)
        np.testing.assert_array_equal(hs.valid(X), False)
        close(hs.volume(X), 0.0, **F64)
