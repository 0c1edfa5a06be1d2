"""Element quality (docs/spec.md §2): known values, regularity, degenerate elements."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid, regular_tetrahedron
from hepsmooth.methods import PAPER_METHODS as PAPER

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


# --- regularity ----------------------------------------------------------------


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
