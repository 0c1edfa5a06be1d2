"""The GETMe transformations (docs/spec.md §1.2-§1.4): invariances, fixed points, sigma."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.methods import PAPER_METHODS as PAPER
from hepsmooth.testing.samples import noisy_pyramids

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
    H = noisy_pyramids(1, seed=5)[0]
    lhs = hs.transform(3.0 * H, method, scaling="unit")
    rhs = 3.0 * hs.transform(H, method, scaling="unit")
    assert np.abs(lhs - rhs).max() > 1e-3


@pytest.mark.parametrize("method", ["face-normal", "apex", "decomposition"])
def test_sigma_zero_is_identity(method):
    H = noisy_pyramids(10)
    np.testing.assert_array_equal(hs.transform(H, method, sigma=0.0), H)


@pytest.mark.parametrize("method", ["centroid", "apex-centroid", "apex-centroid-fixed-base"])
def test_sigma_zero_moves_nodes_to_centroids(method):
    H = noisy_pyramids(10)
    assert np.abs(hs.transform(H, method, sigma=0.0) - H).max() > 1e-2


@pytest.mark.parametrize("method", PAPER)
def test_centroid_not_preserved(method):
    """Paper §4.2: none of the five transformations keeps the vertex centroid."""
    H = noisy_pyramids(20, seed=2)
    moved = np.linalg.norm(hs.transform(H, method).mean(axis=1) - H.mean(axis=1), axis=1)
    assert np.all(moved > 1e-4)


def test_fixed_base_transform_is_idempotent_for_fixed_base():
    """docs/spec.md §1.4: (5) on a planar regular base equalises the lateral edges in one step."""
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


def test_collapsed_face_node_does_not_move(hexpyr):
    H = hexpyr.copy()
    H[2] = H[1]  # face 0 = (b1, b2, a) has zero area
    T = hs.transform(H, "face-normal")
    np.testing.assert_array_equal(T[0], H[0])
