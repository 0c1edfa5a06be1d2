"""Face normals of the n-gonal pyramids (docs/spec.md §1.1): consistent and paper orientation."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.testing.samples import random_convex


def _inward(H, N):
    """``n_k · (centroid - x_q)`` for node k's face (q = a node on that face)."""
    from hepsmooth.elements.pyramids import normal_table

    tab = normal_table(6, "consistent")
    centroid = H.mean(axis=-2, keepdims=True)
    on_face = H[..., tab[:, 0], :]
    return np.einsum("...kd,...kd->...k", N, centroid - on_face)


def test_consistent_normals_point_into_convex_elements():
    H = random_convex(500, seed=3)
    assert np.all(_inward(H, hs.normals(H)) > 0)


def test_paper_normals_5_to_7_point_out_of_a_regular_element(hexpyr):
    d = _inward(hexpyr, hs.normals(hexpyr, orientation="paper"))
    assert np.all(d[:4] > 0)
    assert np.all(d[4:] < 0)


def test_paper_orientation_only_for_heptahedra():
    with pytest.raises(ValueError, match="heptahedra"):
        hs.normals(regular_pyramid(4), orientation="paper")
