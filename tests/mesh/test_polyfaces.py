"""Polyhedron recognition from face lists (hepsmooth.mesh.polytypes): the readers' heptahedra
and the vectorised face walk against the one-cell walk."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.elements import regular_pyramid
from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.polyfaces import PolyFaces
from hepsmooth.mesh.polytypes import matches, recognise_polyhedra

from ..helpers import (
    heptahedron_faces,
    pentagonal_bipyramid,
    rotation_canonical,
    shuffled_face_lists,
)


def canonical_heptahedra(points, faces):
    """``(is_heptahedron (M,), nodes (M, 7))`` from the recogniser, ``-1`` rows elsewhere."""
    ok = np.zeros(faces.num_cells, dtype=bool)
    nodes = np.full((faces.num_cells, 7), -1, dtype=np.int64)
    for name, (rows, found) in recognise_polyhedra(points, faces, ("heptahedron",)).items():
        assert name == "heptahedron"
        ok[rows], nodes[rows] = True, found
    return ok, nodes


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


@pytest.mark.parametrize("name", list(CELL_TYPES))
def test_the_vectorised_walk_is_the_face_walk(name):
    """recognise_polyhedra gives, cell by cell, the first match of the one-cell face walk
    (``matches``), mirrored where left-handed: faces shuffled, rotated, reversed, cells
    mirrored, and polyhedra that are not the type (a face swapped for a neighbour's)."""
    t = CELL_TYPES[name]
    rng = np.random.default_rng(len(name))
    n = 64
    X = t.best(1.0) + 0.2 * rng.standard_normal((n, t.num_nodes, 3))
    X[::3, :, 0] *= -1  # left-handed in the table's node order
    points = X.reshape(-1, 3)
    nodes = np.arange(t.num_nodes * n).reshape(n, -1)
    lists = []
    for i in range(n):
        faces = [nodes[i][list(f)] for f in t.faces]
        if i % 4:  # every fourth cell as hepsmooth writes it (the fast path)
            faces = [np.roll(f, rng.integers(len(f))) for f in faces]
            faces = [f[::-1] if rng.random() < 0.5 else f for f in faces]
            faces = [faces[j] for j in rng.permutation(len(faces))]
        if i % 7 == 5:  # no longer the type: one face's node replaced by another cell's
            faces[0] = faces[0].copy()
            faces[0][0] = nodes[(i + 1) % n][0]
        lists.append(faces)
    pf = PolyFaces.from_lists(lists)
    found = recognise_polyhedra(points, pf, (name,))
    rows, got = found.get(name, (np.zeros(0, dtype=np.int64), None))
    expect_rows, expect = [], []
    for c in range(n):
        ids = np.unique(np.concatenate(lists[c]))
        local = tuple(tuple(int(np.searchsorted(ids, v)) for v in f) for f in lists[c])
        hit = next(matches(local, (name,)), None)
        if hit is not None:
            expect_rows.append(c)
            expect.append(ids[list(hit[1])])
    assert list(rows) == expect_rows and len(expect_rows) >= n // 2
    expect = np.array(expect)
    mesh = hs.Mesh(points, [hs.CellBlock(name, expect)])
    left = mesh.block_volumes(0) < 0
    expect[left] = expect[left][:, CELL_TYPES[name].mirror]
    np.testing.assert_array_equal(got, expect)
    assert (hs.Mesh(points, [hs.CellBlock(name, got)]).block_volumes(0) > 0).all()
