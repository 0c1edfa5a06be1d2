"""Bipyramids at element level (``family="bipyramid"``, docs/bipyramids.md).

The NumPy reference (hepsmooth.testing.reference_bipyramid) is pinned to values derived by
hand first; then the API is compared with it on random batches, the errors for bad input
are checked, the paper's Theorem 2.1 bound is tested for every family, and ``smooth`` is
shown to regularize noisy bipyramids (n = 3..7) to the measured limits.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import FAMILIES, regular_bipyramid, regular_pyramid
from hepsmooth.elements.families import family_tables
from hepsmooth.elements.pyramids import bipyramid_decomposition, bipyramid_edges
from hepsmooth.methods import PAPER_METHODS
from hepsmooth.testing import reference_bipyramid as ref
from hepsmooth.testing.samples import mixed_elements, noisy_bipyramids, random_valid

from ..helpers import close

NS = (3, 4, 5, 6, 7, 8)
SIZES = (0, 1, 37)
F64 = {"rtol": 1e-12, "atol": 1e-12}
F32 = {"rtol": 1e-4, "atol": 1e-4}
BI = {"family": "bipyramid"}


def regularity_array(X):
    return np.stack([np.asarray(c, dtype=np.float64) for c in hs.regularity(X, **BI)], axis=-1)


def mixed(n, N, seed, dtype=np.float64):
    return mixed_elements(n, N, seed, dtype, family="bipyramid")


# --- tables and the reference against values derived by hand ---------------------------------


@pytest.mark.parametrize("n", NS)
def test_tables(n):
    d = bipyramid_decomposition(n)
    assert d.tets.shape == (2 * n, 4)
    assert d.virtual_sizes.tolist() == [n]
    assert d.images.tolist() == [4] * n + [n, n]  # base nodes in 4 tets, each apex in n
    edges = bipyramid_edges(n)
    assert edges.shape == (3 * n, 2)
    assert len({tuple(sorted(e)) for e in edges.tolist()}) == 3 * n
    fam = family_tables("bipyramid", n + 2)
    assert (fam.n, fam.apexes, fam.nodes, fam.corners.shape) == (n, 2, n + 2, (0, 4))
    assert family_tables("pyramid", n + 1).n == n
    assert FAMILIES == ("pyramid", "bipyramid")


def test_reference_regular_octahedron():
    """Octahedron of circumradius R (height R): every BDAMe tet is trirectangular with legs R.

    By hand, for legs 1: volume 1/6, edges 1, 1, 1, √2, √2, √2, so the mean ratio
    12 (3V)^(2/3) / Σ l² = 12 · 2^(-2/3) / 9; the circumcentre is (1/2, 1/2, 1/2), R_T = √3/2,
    the largest facet distance 1/2, so the energy is 1/√3. Volume: 8 tets of R³/6 = 4R³/3.
    """
    R = 2.0
    O = regular_bipyramid(4, R, R)[None]
    assert ref.volume(O)[0] == pytest.approx(4.0 / 3.0 * R**3, rel=1e-14)
    assert ref.mean_ratio(O)[0] == pytest.approx(4.0 / 3.0 * 2.0 ** (-2.0 / 3.0), rel=1e-14)
    assert ref.energy(O)[0] == pytest.approx(1.0 / np.sqrt(3.0), rel=1e-14)
    assert ref.valid(O)[0]
    np.testing.assert_allclose(ref.regularity(O), 0.0, atol=1e-15)
    L = np.linalg.norm(O[0, bipyramid_edges(4)[:, 0]] - O[0, bipyramid_edges(4)[:, 1]], axis=1)
    np.testing.assert_allclose(L, R * np.sqrt(2.0), rtol=1e-15)  # all 12 edges equal


@pytest.mark.parametrize("n", NS)
def test_reference_regular_bipyramids(n):
    R, h = 1.5, 0.7
    P = regular_bipyramid(n, R, h)[None]
    area = 0.5 * n * R**2 * np.sin(2.0 * np.pi / n)
    assert ref.volume(P)[0] == pytest.approx(2.0 * area * h / 3.0, rel=1e-13)
    np.testing.assert_allclose(ref.regularity(P), 0.0, atol=1e-14)
    assert ref.valid(P)[0]
    # the mirror image (apexes swapped) is inverted
    assert ref.volume(P[:, [*range(n), n + 1, n]])[0] < 0
    assert not ref.valid(P[:, [*range(n), n + 1, n]])[0]


def test_reference_normalize():
    X = mixed(5, 6, 1)
    Y = 3.0 * X[:, ::-1] + 1.0
    Z = ref.normalize(Y, X)
    np.testing.assert_allclose(Z.mean(axis=1), X.mean(axis=1), atol=1e-12)
    np.testing.assert_allclose(ref._centroid_and_size(Z)[1], ref._centroid_and_size(X)[1])
    np.testing.assert_array_equal(ref.smooth_step(X, 0.3, relaxation=0.0), X)


# --- the API against the reference ---------------------------------------------------------


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("N", SIZES)
def test_api_matches_reference(n, N):
    X = mixed(n, N, 100 * n + N)
    got_tets = hs.decompose(X, **BI)
    assert got_tets.shape == (N, 2 * n, 4, 3)
    close(got_tets, ref.decompose(X), **F64)
    close(hs.energy(X, **BI), ref.energy(X), **F64)
    close(hs.mean_ratio(X, **BI), ref.mean_ratio(X), **F64)
    close(hs.volume(X, **BI), ref.volume(X), **F64)
    np.testing.assert_array_equal(hs.valid(X, **BI), ref.valid(X))
    got, expected = regularity_array(X), ref.regularity(X)
    assert got.shape == (N, 6)
    close(got[:, :4], expected[:, :4], **F64)
    close(got[:, 4:], expected[:, 4:], 1e-10)  # the plane normal is an eigenvector
    for sigma in (0.0, 0.5, 2.0):
        got = hs.transform(X, sigma=sigma, **BI)
        assert got.shape == X.shape
        close(got, ref.decomposition_transform(X, sigma), **F64)
    given = X[:, :n].mean(axis=1) + 0.1 * np.random.default_rng(n).standard_normal((N, 3))
    close(hs.energy(X, center=given, **BI), ref.energy(X, given), **F64)
    close(hs.mean_ratio(X, center=given, **BI), ref.mean_ratio(X, given), **F64)
    close(hs.decompose(X, center=given, **BI), ref.decompose(X, given), **F64)
    np.testing.assert_array_equal(hs.valid(X, center=given, **BI), ref.valid(X, given))


@pytest.mark.parametrize("n", NS)
def test_smooth_steps_match_reference(n):
    X = mixed(n, 37, 200 + n)
    for kwargs in ({}, {"relaxation": 0.6}, {"normalize": False}):
        Y = X.copy()
        for _ in range(3):
            Y = ref.smooth_step(Y, 2.0, **kwargs)
        # untangle="off": the reference iterates the transformation only (the untangling
        # of tangled inputs is checked in test_untangle.py)
        got = hs.smooth(X, max_iter=3, tol=0.0, **kwargs, **BI, untangle="off")
        close(got, Y, 1e-10)


@pytest.mark.parametrize("n", NS)
def test_single_element(n):
    X = mixed(n, 3, 300 + n)
    x = X[1]
    assert hs.transform(x, **BI).shape == (n + 2, 3)
    close(hs.transform(x, **BI), ref.decomposition_transform(X, 2.0)[1], **F64)
    assert hs.smooth(x, max_iter=2, **BI).shape == (n + 2, 3)
    assert hs.decompose(x, **BI).shape == (2 * n, 4, 3)
    assert isinstance(hs.energy(x, **BI), float)
    close(hs.energy(x, **BI), ref.energy(X)[1], **F64)
    close(hs.mean_ratio(x, **BI), ref.mean_ratio(X)[1], **F64)
    close(hs.volume(x, **BI), ref.volume(X)[1], **F64)
    assert hs.valid(x, **BI) == ref.valid(X)[1]
    assert isinstance(hs.is_regular(x, **BI), bool)
    got = np.array([float(c) for c in hs.regularity(x, **BI)])
    close(got[:4], ref.regularity(X)[1, :4], **F64)


@pytest.mark.parametrize("n", NS)
def test_float32(n):
    X = mixed(n, 37, 400 + n, np.float32)
    for name in ("energy", "mean_ratio", "volume"):
        got = getattr(hs, name)(X, **BI)
        assert got.dtype == np.float32
        close(got, getattr(ref, name)(X), **F32)
    close(hs.decompose(X, **BI), ref.decompose(X), **F32)
    close(regularity_array(X), ref.regularity(X), **F32)
    got = hs.transform(X, sigma=0.5, **BI)
    assert got.dtype == np.float32
    close(got, ref.decomposition_transform(X, 0.5), **F32)
    Y = hs.smooth(X, max_iter=2, tol=0.0, **BI, untangle="off")
    assert Y.dtype == np.float32
    close(Y, ref.smooth_step(ref.smooth_step(X, 2.0), 2.0), 1e-3)


def test_degenerate_bipyramids_give_defined_values():
    X = mixed(6, 4, 5)
    X[..., 2] = 0.0  # flat: every tet has zero volume
    np.testing.assert_array_equal(hs.energy(X, **BI), 1.0)
    np.testing.assert_array_equal(hs.mean_ratio(X, **BI), 0.0)
    np.testing.assert_array_equal(hs.valid(X, **BI), False)
    close(hs.volume(X, **BI), 0.0, **F64)


# --- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize("nodes", [4, 67])
def test_wrong_node_count_names_the_family(nodes):
    X = np.zeros((2, nodes, 3))
    for f in (hs.transform, hs.smooth, hs.energy, hs.mean_ratio, hs.valid, hs.volume):
        with pytest.raises(ValueError, match=r"bipyramid.*\(N, n\+2, 3\)"):
            f(X, **BI)
    with pytest.raises(ValueError, match="between 5 and 66 nodes"):
        hs.regularity(X, **BI)
    with pytest.raises(ValueError, match="between 4 and 65 nodes"):
        hs.energy(np.zeros((2, 66, 3)))  # the pyramid range is unchanged


def test_unknown_family():
    with pytest.raises(ValueError, match="family must be one of"):
        hs.energy(regular_bipyramid(4), family="octahedron")


@pytest.mark.parametrize("method", PAPER_METHODS)
def test_paper_methods_are_for_pyramids_only(method):
    X = regular_bipyramid(5)
    for f in (hs.transform, hs.smooth):
        with pytest.raises(ValueError, match=r'pyramids only.*method="decomposition"'):
            f(X, method, **BI)


def test_pyramid_only_options():
    X = regular_bipyramid(4)
    for f in (hs.normals, hs.face_centroids):
        with pytest.raises(ValueError, match="pyramids only"):
            f(X, **BI)
    for f in (hs.energy, hs.mean_ratio, hs.valid, hs.decompose):
        with pytest.raises(ValueError, match=r"diagonals.*pyramids only"):
            f(X, center="diagonals", **BI)


def test_pyramids_are_the_default():
    X = mixed_elements(6, 20, 9)
    np.testing.assert_array_equal(hs.energy(X), hs.energy(X, family="pyramid"))
    np.testing.assert_array_equal(hs.smooth(X), hs.smooth(X, family="pyramid"))
    np.testing.assert_array_equal(hs.transform(X), hs.transform(X, family="pyramid"))


PUBLIC = (hs.transform, hs.smooth, hs.energy, hs.mean_ratio, hs.valid, hs.volume, hs.decompose,
          hs.regularity, hs.is_regular, hs.normals, hs.face_centroids)  # fmt: skip


@pytest.mark.parametrize("fn", PUBLIC, ids=lambda f: f.__name__)
def test_cell_is_the_deprecated_old_name_of_family(fn):
    """``cell=`` was the keyword until issue 23: the same result, with a DeprecationWarning."""
    assert "family" in inspect.signature(fn).parameters
    bipyramids = fn not in (hs.normals, hs.face_centroids)  # defined for pyramids only
    X = mixed_elements(5, 8, 3, family="bipyramid") if bipyramids else mixed_elements(5, 8, 3)
    name = "bipyramid" if bipyramids else "pyramid"
    with pytest.warns(DeprecationWarning, match=r"cell=.*deprecated.*family="):
        old = fn(X, cell=name)
    np.testing.assert_array_equal(np.asarray(old), np.asarray(fn(X, family=name)))
    with pytest.raises(TypeError, match="old name cell="):
        fn(X, cell=name, family=name)


# --- paper Theorem 2.1: 0 < f < 1, for every family ----------------------------------------------


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("n", NS)
def test_energy_bound_of_theorem_2_1(family, n):
    X = random_valid(300, n=n, family=family, seed=n)
    assert hs.valid(X, family=family).all()
    f = hs.energy(X, family=family)
    assert (f > 0.0).all() and (f < 1.0).all()
    S = hs.smooth(X[:50], max_iter=50, family=family)
    f = hs.energy(S, family=family)
    assert (f > 0.0).all() and (f < 1.0).all()
    regular = regular_pyramid(n) if family == "pyramid" else regular_bipyramid(n)
    assert 0.0 < hs.energy(regular, family=family) < 1.0


# --- smooth regularizes -------------------------------------------------------------------------


@pytest.mark.parametrize("n", [3, 4, 5, 6, 7])
def test_smooth_regularizes_noisy_bipyramids(n):
    H = noisy_bipyramids(200, n=n, noise=0.2, seed=n)
    S, info = hs.smooth(H, return_info=True, **BI)
    assert info.converged.mean() >= 0.99
    np.testing.assert_array_equal(hs.is_regular(S, **BI), info.converged)
    assert hs.valid(S[info.converged], **BI).all()
    S = S[info.converged]
    c = S[:, :n].mean(axis=1)
    radius = np.linalg.norm(S[:, :n] - c[:, None], axis=2).mean(axis=1)
    top = np.linalg.norm(S[:, n] - c, axis=1) / radius
    bottom = np.linalg.norm(S[:, n + 1] - c, axis=1) / radius
    np.testing.assert_allclose(top, bottom, rtol=1e-5)  # symmetric
    # the closed form of docs/bipyramids.md (apex and base moves in proportion)
    np.testing.assert_allclose(top, np.sin(2 * np.pi / n) ** (-1 / 3), rtol=1e-5)
    if n == 4:  # the regular octahedron: apex height = circumradius, all 12 edges equal
        np.testing.assert_allclose(top, 1.0, rtol=1e-5)
        L = np.linalg.norm(S[:, bipyramid_edges(4)[:, 0]] - S[:, bipyramid_edges(4)[:, 1]], axis=2)
        np.testing.assert_allclose(L / L.mean(axis=1, keepdims=True), 1.0, rtol=1e-5)


def test_eight_base_nodes_fold_into_the_star():
    """Measured, as for pyramids: for n = 8 the base winds twice around a square."""
    H = noisy_bipyramids(30, n=8, noise=0.05, seed=8)
    S, info = hs.smooth(H, return_info=True, max_iter=3000, **BI)
    assert not info.converged.any()
    r = hs.regularity(S, **BI)
    assert r.base_edge_cv.max() < 1e-6 and r.lateral_edge_cv.max() < 1e-6
    star = np.cos(2 * np.pi / 8) / np.cos(np.pi / 8)
    np.testing.assert_allclose(r.diagonal_ratio, 1 - star, atol=1e-6)


def test_regular_bipyramids_are_frozen():
    H = np.stack([regular_bipyramid(n) for n in (5,)] * 3)
    S, info = hs.smooth(H, return_info=True, **BI)
    np.testing.assert_array_equal(S, H)
    np.testing.assert_array_equal(info.iterations, 0)
