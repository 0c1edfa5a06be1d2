"""Properties of the element kernels that docs/spec.md §1-§2 and the core issue pin down."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import perturbed
from hypothesis import given, settings
from hypothesis import strategies as st

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid, regular_tetrahedron
from hepsmooth.methods import PAPER_METHODS

PAPER = PAPER_METHODS


# --- known values ------------------------------------------------------------


def test_regular_tetrahedron_energy_and_mean_ratio():
    T = regular_tetrahedron()
    assert hs.energy(T) == pytest.approx(1 / 3, rel=1e-12)
    assert hs.mean_ratio(T) == pytest.approx(1.0, rel=1e-12)
    assert hs.tet_mean_ratio(T) == pytest.approx(1.0, rel=1e-12)


def test_regular_hexagonal_pyramid_values(hexpyr):
    assert hs.mean_ratio(hexpyr) == pytest.approx(0.8585, abs=5e-5)
    assert hs.energy(hexpyr) == pytest.approx(0.6547, abs=5e-5)
    assert hs.volume(hexpyr) == pytest.approx(np.sqrt(3) / 2, rel=1e-12)


def test_best_heptahedron_height():
    heights = np.linspace(0.8, 1.0, 201)
    q = hs.mean_ratio(np.stack([regular_pyramid(6, height=h) for h in heights]))
    assert heights[np.argmax(q)] == pytest.approx(0.913, abs=1e-3)
    assert q.max() == pytest.approx(0.8618, abs=5e-5)


def test_regular_elements_are_regular():
    for n in (3, 4, 5, 6, 8):
        assert hs.is_regular(regular_pyramid(n, height=0.7), tol=1e-12)
        assert max(hs.regularity(regular_pyramid(n))) < 1e-12


def test_rectangle_with_equal_edges_is_not_regular():
    """Paper Example 11: six equal base edges, but the base is a 4 x 8 rectangle."""
    E11 = np.array([[5, 4, 5], [5, 8, 5], [1, 8, 5], [1, 4, 5], [1, 0, 5], [5, 0, 5], [4, 8, 10]])
    r = hs.regularity(E11.astype(float))
    assert r.base_edge_cv < 1e-12
    assert r.short_diagonal_cv > 0.1 or r.diagonal_ratio > 0.1
    assert not hs.is_regular(E11.astype(float))


# --- normals -------------------------------------------------------------------


def _inward(H, N):
    """``n_k · (centroid - x_q)`` for node k's face (q = a node on that face)."""
    from hepsmooth.elements.pyramids import normal_table

    tab = normal_table(6, "consistent")
    centroid = H.mean(axis=-2, keepdims=True)
    on_face = H[..., tab[:, 0], :]
    return np.einsum("...kd,...kd->...k", N, centroid - on_face)


def test_consistent_normals_point_into_convex_elements():
    from conftest import random_convex

    H = random_convex(500, seed=3)
    assert np.all(_inward(H, hs.normals(H)) > 0)


def test_paper_normals_5_to_7_point_out_of_a_regular_element(hexpyr):
    d = _inward(hexpyr, hs.normals(hexpyr, orientation="paper"))
    assert np.all(d[:4] > 0)
    assert np.all(d[4:] < 0)


def test_paper_orientation_only_for_heptahedra():
    with pytest.raises(ValueError, match="heptahedra"):
        hs.normals(regular_pyramid(4), orientation="paper")


# --- transformations -------------------------------------------------------------

coords = st.floats(-10, 10, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    noise=st.lists(coords, min_size=21, max_size=21),
    s=st.floats(0.01, 100.0),
    method=st.sampled_from((*PAPER, "decomposition")),
    orientation=st.sampled_from(("consistent", "paper")),
)
def test_scale_invariance_with_sqrt_scaling(noise, s, method, orientation):
    H = regular_pyramid(6) + 0.05 * np.reshape(noise, (7, 3))
    lhs = hs.transform(s * H, method, sigma=0.3, orientation=orientation)
    rhs = s * hs.transform(H, method, sigma=0.3, orientation=orientation)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-10 * s)


@pytest.mark.parametrize("method", PAPER)
def test_unit_scaling_is_not_scale_invariant(method):
    H = perturbed(1, seed=5)[0]
    lhs = hs.transform(3.0 * H, method, scaling="unit")
    rhs = 3.0 * hs.transform(H, method, scaling="unit")
    assert np.abs(lhs - rhs).max() > 1e-3


@pytest.mark.parametrize("method", ["face-normal", "apex", "decomposition"])
def test_sigma_zero_is_identity(method):
    H = perturbed(10)
    np.testing.assert_array_equal(hs.transform(H, method, sigma=0.0), H)


@pytest.mark.parametrize("method", ["centroid", "apex-centroid", "apex-centroid-fixed-base"])
def test_sigma_zero_moves_nodes_to_centroids(method):
    H = perturbed(10)
    assert np.abs(hs.transform(H, method, sigma=0.0) - H).max() > 1e-2


@pytest.mark.parametrize("method", PAPER)
def test_centroid_not_preserved(method):
    """Paper §4.2: none of the five transformations keeps the vertex centroid."""
    H = perturbed(20, seed=2)
    moved = np.linalg.norm(hs.transform(H, method).mean(axis=1) - H.mean(axis=1), axis=1)
    assert np.all(moved > 1e-4)


def test_fixed_base_transform_is_idempotent_for_fixed_base():
    """docs/spec.md §1.4: (5) on a planar regular base makes all lateral edges equal in one step."""
    H = regular_pyramid(6)
    H[6] = (0.3, -0.2, 1.4)
    T = hs.transform(H, "apex-centroid-fixed-base")
    np.testing.assert_array_equal(T[:6], H[:6])
    assert hs.regularity(T).lateral_edge_cv < 1e-12
    np.testing.assert_allclose(hs.transform(T, "apex-centroid-fixed-base"), T, atol=1e-15)


def test_apex_transform_without_normalization_has_no_fixed_point(hexpyr):
    """docs/spec.md §1.4: the apex moves by σ|ν_6| per step, away from the base (consistent)."""
    H = hexpyr.copy()
    step = []
    for _ in range(5):
        T = hs.transform(H, "apex", sigma=0.1)
        step.append(T[6, 2] - H[6, 2])
        H = T
    nu = np.sqrt(np.linalg.norm(hs.normals(hexpyr)[6]))
    np.testing.assert_allclose(step, 0.1 * nu, rtol=1e-12)


# --- input handling ----------------------------------------------------------------


def test_input_never_modified_and_out_may_alias():
    H = perturbed(50)
    before = H.copy()
    T = hs.transform(H, "decomposition", sigma=0.5)
    np.testing.assert_array_equal(H, before)
    res = hs.transform(H, "decomposition", sigma=0.5, out=H)
    assert res is H
    np.testing.assert_array_equal(H, T)


@pytest.mark.parametrize("method", [*PAPER, "decomposition"])
def test_float32_in_float32_out(method):
    H = perturbed(100)
    T32 = hs.transform(H.astype(np.float32), method)
    assert T32.dtype == np.float32
    np.testing.assert_allclose(T32, hs.transform(H, method), rtol=1e-4, atol=1e-5)
    assert hs.energy(H.astype(np.float32)).dtype == np.float32


def test_empty_and_single_batches(hexpyr):
    empty = np.zeros((0, 7, 3))
    assert hs.transform(empty).shape == (0, 7, 3)
    assert hs.energy(empty).shape == (0,)
    assert isinstance(hs.energy(hexpyr), float)
    assert hs.transform(hexpyr).shape == (7, 3)
    assert hs.decompose(hexpyr).shape == (6, 4, 3)


@pytest.mark.parametrize(
    ("bad", "exc", "words"),
    [
        (np.zeros((5, 7)), ValueError, "shape"),
        (np.zeros((5, 7, 2)), ValueError, "shape"),
        (np.zeros((5, 3, 3)), ValueError, "nodes"),
        (np.zeros((2, 7, 3), dtype=np.int64), TypeError, "int64"),
        (np.zeros((2, 7, 3), dtype=object), TypeError, "object"),
        (np.full((2, 7, 3), np.nan), ValueError, "finite"),
        ("abc", TypeError, "H must be"),
    ],
)
def test_bad_arrays_give_clear_errors(bad, exc, words):
    for f in (hs.transform, hs.energy, hs.mean_ratio, hs.regularity, hs.smooth):
        with pytest.raises(exc, match=words):
            f(bad)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"method": "nope"}, "method must be one of"),
        ({"orientation": "up"}, "orientation must be one of"),
        ({"scaling": "log"}, "scaling must be one of"),
        ({"sigma": -1.0}, "sigma must be"),
        ({"sigma": float("nan")}, "sigma must be"),
        ({"out": np.zeros((7, 3), dtype=np.float32)}, "out must have"),
    ],
)
def test_bad_options_give_clear_errors(hexpyr, kwargs, words):
    with pytest.raises((ValueError, TypeError), match=words):
        hs.transform(hexpyr, **kwargs)


def test_bad_center():
    H = perturbed(3)
    with pytest.raises(ValueError, match="center must be"):
        hs.energy(H, center=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="even number"):
        hs.energy(regular_pyramid(5), center="diagonals")


# --- degenerate elements never leak NaN --------------------------------------------


def test_degenerate_elements_give_defined_values(hexpyr):
    flat = hexpyr.copy()
    flat[6] = 0.0  # apex in the base plane: every BDAMe tet has zero volume
    point = np.zeros((7, 3))  # everything collapsed
    for H in (flat, point):
        assert hs.energy(H) == 1.0
        assert hs.mean_ratio(H) == 0.0
        assert not hs.valid(H)
        for method in (*PAPER, "decomposition"):
            assert np.all(np.isfinite(hs.transform(H, method)))
        assert all(np.isfinite(x) or x == np.inf for x in hs.regularity(H))


def test_collapsed_face_node_does_not_move(hexpyr):
    H = hexpyr.copy()
    H[2] = H[1]  # face 0 = (b1, b2, a) has zero area
    T = hs.transform(H, "face-normal")
    np.testing.assert_array_equal(T[0], H[0])
