"""The median-dual polyhedral mesh of a tet mesh: one polyhedron per node (docs/spec.md §4.4).

This is how users get polyhedral meshes in practice: CFD codes (STAR-CCM+, Fluent,
OpenFOAM's ``polyDualMesh``) build them from tets. The dual cell of node ``i`` is the union,
over the tets ``t`` around ``i``, of the part of ``t`` nearest ``i`` in its barycentric
subdivision: the six simplices ``(x_i, m_ij, f_ijk, g_t)`` (edge midpoint, face centroid,
tet centroid). Its faces are:

* the triangles ``(m_ij, f_ijk, g_t)``, shared with the dual cell of ``j``;
* on the boundary, the triangles ``(x_i, m_ij, f_ijk)`` of each boundary face.

A sub-simplex ``(x_i, m_ij, f_ijk, g_t)`` of a positive tet is positive exactly when
``(i, j, k, l)`` is an even permutation of the tet's node order. That fixes every face's
outward direction without measuring it. The dual cells partition the tets, so their
volumes sum to the tet mesh's volume, and every face is shared by two cells or lies on the
boundary. NumPy only.
"""

from __future__ import annotations

import itertools

import numpy as np

from .model import CellBlock, Mesh
from .polyfaces import PolyFaces, offsets_from_sizes
from .topology import unique_rows_count


def _inversions(p: list[int]) -> int:
    return sum(p[a] > p[b] for a in range(len(p)) for b in range(a + 1, len(p)))


#: The 24 orderings (i, j, k, l) of a tet's local nodes and their parity (+1 even).
_ORDERINGS = np.array(list(itertools.permutations(range(4))), dtype=np.int64)
_PARITY = np.array([1 if _inversions(p) % 2 == 0 else -1 for p in _ORDERINGS.tolist()])
#: Outward faces of a positive tet (the cell table's order: opposite node 3, 0, 1, 2).
_TET_FACES = np.array([(0, 2, 1), (1, 2, 3), (2, 0, 3), (0, 1, 3)], dtype=np.int64)


def median_dual(points: np.ndarray, tets: np.ndarray) -> Mesh:
    """The median-dual polyhedral mesh of positively oriented tets ``(M, 4)`` on ``points``.

    Returns a :class:`Mesh` of ``polyhedron<k>`` blocks (cells grouped by their number of
    distinct nodes ``k``) with cell data ``"dual_of"``: the tet-mesh node each cell
    surrounds. Points: the tet mesh's nodes, then edge midpoints, face centroids and tet
    centroids.
    """
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    P, M = len(points), len(tets)
    pairs = tets[:, _ORDERINGS[:, :2]]  # (M, 24, 2): edge (i, j) of each ordering
    triples = tets[:, _ORDERINGS[:, :3]]  # (M, 24, 3): face (i, j, k)
    edges, edge_id, _ = unique_rows_count(np.sort(pairs.reshape(-1, 2), axis=1))
    faces, face_id, face_count = unique_rows_count(np.sort(triples.reshape(-1, 3), axis=1))
    E, F = len(edges), len(faces)
    mid = points[edges].mean(axis=1)
    cen = points[faces].mean(axis=1)
    bar = points[tets].mean(axis=1)
    vertices = np.vstack([points, mid, cen, bar])
    m = P + edge_id.reshape(M, 24)
    f = P + E + face_id.reshape(M, 24)
    g = np.broadcast_to((P + E + F + np.arange(M))[:, None], (M, 24))
    even = np.broadcast_to(_PARITY[None, :] > 0, (M, 24))
    interior = np.where(even[..., None], np.stack([m, f, g], -1), np.stack([m, g, f], -1))
    owner = tets[:, _ORDERINGS[:, 0]]  # (M, 24): the node i whose dual cell owns the face
    tri = [interior.reshape(-1, 3)]
    cell = [owner.ravel()]
    # Boundary faces: occurring once among the tets' faces (each counted 6 times above).
    b_tri, b_cell = _boundary_triangles(points, tets, face_count // 6, faces, edges, P, E)
    tri.append(b_tri)
    cell.append(b_cell)
    return _assemble(vertices, np.concatenate(tri), np.concatenate(cell), P)


def _boundary_triangles(points, tets, count, faces, edges, P, E):
    """The triangles ``(x_i, m_ij, f) (x_i, f, m_ik)`` of every outward boundary face
    ``(i, j, k)``, for each of its nodes, and the dual cell each belongs to."""
    outward = tets[:, _TET_FACES].reshape(-1, 3)  # (4M, 3), outward cycles
    _, inverse, counts = unique_rows_count(np.sort(outward, axis=1))
    boundary = outward[counts[inverse] == 1]
    key_f = {tuple(r): i for i, r in enumerate(faces.tolist())}
    key_e = {tuple(r): i for i, r in enumerate(edges.tolist())}
    tris, owners = [], []
    for a, b, c in boundary.tolist():
        fc = P + E + key_f[tuple(sorted((a, b, c)))]
        for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):
            mij = P + key_e[tuple(sorted((i, j)))]
            mik = P + key_e[tuple(sorted((i, k)))]
            tris += [(i, mij, fc), (i, fc, mik)]
            owners += [i, i]
    return np.array(tris, dtype=np.int64).reshape(-1, 3), np.array(owners, dtype=np.int64)


def _assemble(vertices: np.ndarray, tri: np.ndarray, owner: np.ndarray, P: int) -> Mesh:
    """Group the triangles by dual cell, cells by their number of distinct nodes."""
    order = np.argsort(owner, kind="stable")
    tri, owner = tri[order], owner[order]
    present = np.unique(owner)
    per_cell = np.bincount(owner, minlength=P)[present]
    pf = PolyFaces(offsets_from_sizes(per_cell), np.arange(0, 3 * len(tri) + 1, 3), tri.ravel())
    node_offsets, node_ids = pf.unique_nodes()
    k = np.diff(node_offsets)
    blocks, dual_of = [], []
    for size in np.unique(k):
        rows = np.flatnonzero(k == size)
        cells = np.stack([node_ids[node_offsets[r] : node_offsets[r + 1]] for r in rows])
        blocks.append(CellBlock(f"polyhedron{int(size)}", cells, pf.take(rows)))
        dual_of.append(present[rows])
    used = np.unique(tri)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    blocks = [
        CellBlock(b.type, remap[b.cells], PolyFaces(b.faces.cell_offsets, b.faces.face_offsets,
                                                     remap[b.faces.nodes]))
        for b in blocks
    ]  # fmt: skip
    return Mesh(vertices[used], blocks, cell_data={"dual_of": dual_of})
