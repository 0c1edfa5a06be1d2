"""The face table: each face once, owner and neighbour, OpenFOAM's order."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.facetable import face_table
from hepsmooth.testing import gmsh_meshes as gm

from ..helpers import mixed_mesh


def _divergence_volumes(mesh, t):
    """Cell volumes summed over the table's faces, + for the owner, - for the neighbour."""
    P = mesh.points
    sizes = t.sizes()
    face = np.repeat(np.arange(t.num_faces), sizes)
    x = P[t.nodes]
    c = np.add.reduceat(x, t.offsets[:-1], axis=0) / sizes[:, None]
    nxt = np.arange(len(x)) + 1
    nxt[t.offsets[1:] - 1] = t.offsets[:-1]
    v = np.bincount(face, np.einsum("ij,ij->i", c[face], np.cross(x, x[nxt])), t.num_faces) / 6
    out = np.bincount(t.owner, v, mesh.num_cells)
    inner = t.neighbour >= 0
    return out - np.bincount(t.neighbour[inner], v[inner], mesh.num_cells)


def _sphere():
    mesh = gm.tet_sphere(0.5)
    return mesh.points, mesh.cells("tetra")


@pytest.mark.parametrize(
    "make",
    [
        lambda: hs.honeycomb(3, 2, 2),
        mixed_mesh,
        lambda: median_dual(*_sphere()),
    ],
    ids=["honeycomb", "mixed", "dual-sphere"],
)
def test_every_face_once_outward_from_its_owner(make):
    mesh = make()
    t = face_table(mesh)
    held = sum(len(nodes) for nodes, _ in mesh.faces().values())
    assert held == t.num_faces + t.num_internal
    n = t.num_internal
    assert (t.neighbour[:n] >= 0).all() and (t.neighbour[n:] == -1).all()
    assert (t.owner[:n] < t.neighbour[:n]).all()
    key = t.owner[:n] * mesh.num_cells + t.neighbour[:n]
    assert (np.diff(key) >= 0).all()  # upper-triangular (a median dual splits some faces)
    assert (np.diff(t.owner[n:]) >= 0).all()
    # outward from the owner: the faces close every cell to its own volume
    volume = mesh.cell_volumes()
    solid = ~np.isnan(volume)  # surface cells hold no volume face
    np.testing.assert_allclose(_divergence_volumes(mesh, t)[solid], volume[solid], atol=1e-12)


def test_a_face_held_three_times_is_refused():
    points = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1], [1, 1, 1]]
    cells = [[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]]
    with pytest.raises(ValueError, match="held by 3 cells"):
        face_table(hs.Mesh(points, [hs.CellBlock("tetra", cells)]))
