"""Heptahedron recognition from face lists (hepsmooth.mesh.polyfaces)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.mesh.polyfaces import PolyFaces, canonical_heptahedra

from ..helpers import (
    heptahedron_faces,
    pentagonal_bipyramid,
    rotation_canonical,
    shuffled_face_lists,
)


@pytest.mark.parametrize("mirror", [False, True])
def test_canonical_heptahedra_any_face_order(mirror):
    rng = np.random.default_rng(3)
    n = 60
    X = regular_pyramid(6, 1.0, 0.9) + 0.15 * rng.standard_normal((n, 7, 3))
    if mirror:  # a mirrored element: the given order is negatively oriented
        X[..., 0] *= -1
    points = X.reshape(-1, 3)
    nodes = np.arange(7 * n).reshape(n, 7)
    lists = shuffled_face_lists(rng, nodes, reverse_all=False)
    pf = PolyFaces.from_lists(lists)
    ok, got = canonical_heptahedra(points, pf)
    assert ok.all()
    assert (hs.volume(points[got]) > 0).all()
    for i in range(n):
        hexagon = next(f for f in lists[i] if len(f) == 6)
        assert got[i, 0] == hexagon[0]  # no rotation: b0 is the hexagon's first node
        assert got[i, 6] == nodes[i, 6]
        cycle = list(got[i, :6])
        assert rotation_canonical(cycle) in {
            rotation_canonical(list(hexagon)),
            rotation_canonical(list(hexagon[::-1])),
        }
    # The faces of the canonical cells use the same node set as the input.
    assert all(set(got[i]) == set(nodes[i]) for i in range(n))


def test_non_pyramids_are_not_heptahedra():
    pts, faces = pentagonal_bipyramid()
    # A hexagon plus six triangles that do not close around it.
    bad = [[0, 1, 2, 3, 4, 5], [0, 1, 6], [1, 2, 6], [2, 3, 6], [3, 4, 6], [4, 5, 6], [5, 3, 6]]
    cube = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
    pf = PolyFaces.from_lists([faces, bad, cube])
    allpts = np.vstack([pts, np.random.default_rng(0).random((1, 3))])
    ok, nodes = canonical_heptahedra(allpts, pf)
    assert not ok.any() and (nodes == -1).all()


def test_written_layout_fast_path_agrees_with_the_general_search():
    """Cells in the layout hepsmooth writes take a fast path; it must give the same cells."""
    rng = np.random.default_rng(5)
    n = 40
    X = regular_pyramid(6, 1.0, 0.9) + 0.15 * rng.standard_normal((n, 7, 3))
    points = X.reshape(-1, 3)
    nodes = np.arange(7 * n).reshape(n, 7)
    written = PolyFaces.from_lists(heptahedron_faces(nodes))  # hepsmooth's layout
    ok_fast, fast = canonical_heptahedra(points, written)
    # the same cells with the triangles listed in another order go the general way
    lists = [[f[0], *f[:0:-1]] for f in heptahedron_faces(nodes)]
    ok_slow, slow = canonical_heptahedra(points, PolyFaces.from_lists(lists))
    assert ok_fast.all() and ok_slow.all()
    np.testing.assert_array_equal(fast, slow)
    np.testing.assert_array_equal(fast, nodes)  # positive input comes back as it was
