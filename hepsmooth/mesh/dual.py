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

``merge_faces=True`` gives the dual as polyhedral converters present it (OpenFOAM's
``polyDualMesh``, STAR-CCM+, Fluent): all the pieces between the same two dual cells, the
dual of one primal edge ``i-j``, become ONE polygon face, so a solver sees one face (one
area vector) per pair of neighbouring cells:

* an interior edge gives the cycle ``f_1, g_1, f_2, g_2, ..., f_k, g_k`` of the face and
  tet centroids around it (a non-planar ``2k``-gon for ``k`` tets around the edge);
* a boundary edge gives its open fan closed through the edge midpoint:
  ``m_ij, f_B, g_1, f_2, g_2, ..., f_k, g_k, f_B'`` (``f_B``, ``f_B'``: the centroids of
  its two boundary faces);
* a boundary tet face ``(i, j, k)`` gives each of its nodes the planar quad
  ``(x_i, m_ij, f_ijk, m_ik)``; with ``merge_boundary=True`` instead one polygon
  ``m_ij, f, m_ik, f', ...`` per boundary node ``i``.

``polyDualMesh`` itself (OpenFOAM-dev ``src/conversion/polyDualMesh/polyDualMesh.C``,
``calcDual``, ``dualPatch``) differs in two ways: an interior face is the cycle of the
cell centres ``g_1 .. g_k`` only (no face centroids), and it adds edge midpoints and the
node itself only at feature edges and points: its boundary faces are the quads above when
every boundary edge is a feature edge, else one polygon of boundary face centroids per
boundary node (``merge_boundary`` keeps the edge midpoints in it). On a gmsh sphere the
cell-centre cycles gave max non-orthogonality 1-2 deg above the ``2k``-gons.

Fanned from its node centroid (as :meth:`Mesh.cell_volumes` and the solver metrics do), a
merged face is one surface for both cells, and the boundary quads lie in the tet faces, so
the cells still partition the tets' volume; a merged boundary polygon leaves out a small
cap at every node of a curved boundary. VTK fans a warped face differently (its
``vtkPolyhedron`` volumes of merged cells differ from these by up to 23 %).
"""

from __future__ import annotations

import itertools

import numpy as np

from .model import CellBlock, Mesh
from .polyfaces import PolyFaces, offsets_from_sizes, ragged_take
from .topology import unique_rows_count


def _inversions(p: list[int]) -> int:
    return sum(p[a] > p[b] for a in range(len(p)) for b in range(a + 1, len(p)))


#: The 24 orderings (i, j, k, l) of a tet's local nodes and their parity (+1 even).
_ORDERINGS = np.array(list(itertools.permutations(range(4))), dtype=np.int64)
_PARITY = np.array([1 if _inversions(p) % 2 == 0 else -1 for p in _ORDERINGS.tolist()])
#: Outward faces of a positive tet (the cell table's order: opposite node 3, 0, 1, 2).
_TET_FACES = np.array([(0, 2, 1), (1, 2, 3), (2, 0, 3), (0, 1, 3)], dtype=np.int64)


def median_dual(points: np.ndarray, tets: np.ndarray, merge_faces: bool = False,
                merge_boundary: bool = False) -> Mesh:  # fmt: skip
    """The median-dual polyhedral mesh of positively oriented tets ``(M, 4)`` on ``points``.

    Parameters
    ----------
    points : (P, 3) float array
        The tet mesh's nodes.
    tets : (M, 4) int array
        Positively oriented tets.
    merge_faces : bool
        False (default): every planar piece ``(m_ij, f_ijk, g_t)`` is its own face (a
        "faceted" dual). True: one polygon per pair of neighbouring cells (the dual of
        each primal edge), as polyhedral converters present a dual (the module docstring
        says where OpenFOAM's ``polyDualMesh`` differs).
    merge_boundary : bool
        With ``merge_faces``: also merge each boundary node's quads into one polygon
        ``m_ij, f, m_ik, ...`` around it (like ``polyDualMesh`` without feature edges, it
        drops the node itself). Planar where the boundary is; on a curved boundary it cuts
        a cap off at every boundary node, so the cells' volumes sum to less than the
        tets' (0.6 % on gmsh's h = 0.15 unit sphere). Needs a closed boundary surface
        (``ValueError`` otherwise, and without ``merge_faces``).

    Returns
    -------
    Mesh
        ``polyhedron<k>`` blocks (cells grouped by their number of distinct nodes ``k``)
        with cell data ``"dual_of"``: the tet-mesh node each cell surrounds. Points: those
        of the tet mesh's nodes, edge midpoints, face centroids and tet centroids that the
        faces use, in that order.
    """
    points = np.asarray(points, dtype=np.float64)
    tets = np.asarray(tets, dtype=np.int64)
    if merge_boundary and not merge_faces:
        raise ValueError("merge_boundary=True needs merge_faces=True")
    if merge_faces:
        return _merged_dual(points, tets, merge_boundary)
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
    tri = np.concatenate(tri)
    sizes = np.full(len(tri), 3, dtype=np.int64)
    return _assemble(vertices, tri.ravel(), sizes, np.concatenate(cell), P)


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


def _merged_dual(points: np.ndarray, tets: np.ndarray, merge_boundary: bool) -> Mesh:
    """``median_dual(..., merge_faces=True)``: one polygon per primal edge (module docstring)."""
    P = len(points)
    # Within tet t, the part of the dual face of edge (a, b), a < b, runs f_abc -> g_t -> f_abd
    # seen from a's cell when (a, b, c, d) is an even ordering of t (the faceted dual's
    # triangles (m, f_abc, g) and (m, g, f_abd)): one "link" per tet and edge.
    lo = tets[:, _ORDERINGS[:, 0]] < tets[:, _ORDERINGS[:, 1]]
    t_id, o_id = np.nonzero(lo & (_PARITY[None, :] > 0))  # 6 per tet
    a, b, c, d = (tets[t_id, _ORDERINGS[o_id, q]] for q in range(4))
    edges, link_edge, _ = unique_rows_count(np.stack([a, b], 1))
    tri_key = np.sort(np.concatenate([np.stack([a, b, c], 1), np.stack([a, b, d], 1)]), axis=1)
    faces, face_of, _ = unique_rows_count(tri_key)
    L, E, F = len(a), len(edges), len(faces)
    start, end = face_of[:L], face_of[L:]
    E_off, F_off, G_off = P, P + E, P + E + F  # vertex ids: nodes, midpoints, centroids
    chain, per_edge, is_open = _chains(link_edge, start, end, E)
    # Per edge: f_1, g_1, ..., f_k, g_k; an open fan also m_ij first and its end face last.
    k = per_edge
    sizes = 2 * k + 2 * is_open
    off = offsets_from_sizes(sizes)
    nodes = np.empty(off[-1], dtype=np.int64)
    row = np.repeat(np.arange(E), k)
    rank = np.arange(L) - np.repeat(offsets_from_sizes(k)[:-1], k)
    links = chain[row, rank]
    at = off[row] + is_open[row] + 2 * rank
    nodes[at] = F_off + start[links]
    nodes[at + 1] = G_off + t_id[links]
    ob = np.flatnonzero(is_open)
    nodes[off[ob]] = E_off + ob
    nodes[off[ob + 1] - 1] = F_off + end[chain[ob, k[ob] - 1]]
    # Each face twice: for the smaller node's cell as walked, for the other one reversed.
    rev = nodes[::-1][_reversed_rows(off)]
    face_nodes, face_sizes = [nodes, rev], [sizes, sizes]
    face_cell = [edges[:, 0], edges[:, 1]]
    # Boundary: the quad (x_i, m_ij, f, m_ik) of every node i of every outward boundary face.
    outward = tets[:, _TET_FACES].reshape(-1, 3)
    _, inverse, counts = unique_rows_count(np.sort(outward, axis=1))
    bnd = outward[counts[inverse] == 1]
    if len(bnd):
        fb = F_off + _row_index(faces, np.sort(bnd, axis=1))
        quads = []
        for r in range(3):
            i, j, k3 = bnd[:, r], bnd[:, (r + 1) % 3], bnd[:, (r + 2) % 3]
            mij = E_off + _row_index(edges, np.sort(np.stack([i, j], 1), axis=1))
            mik = E_off + _row_index(edges, np.sort(np.stack([i, k3], 1), axis=1))
            quads.append(np.stack([i, mij, fb, mik], 1))
        quads = np.concatenate(quads)
        if merge_boundary:
            nodes, sizes, cell = _boundary_polygons(quads)
        else:
            nodes, sizes, cell = quads.ravel(), np.full(len(quads), 4, np.int64), quads[:, 0]
        face_nodes.append(nodes)
        face_sizes.append(sizes)
        face_cell.append(cell)
    mid = points[edges].mean(axis=1)
    cen = points[faces].mean(axis=1)
    bar = points[tets].mean(axis=1)
    vertices = np.vstack([points, mid, cen, bar])
    return _assemble(vertices, np.concatenate(face_nodes), np.concatenate(face_sizes),
                     np.concatenate(face_cell), P)  # fmt: skip


def _boundary_polygons(quads: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quads ``(x_i, m_ij, f, m_ik) (Q, 4)`` of each boundary node ``i`` merged into the
    one polygon ``m_ij, f, m_ik, f', ...`` around it (``x_i`` dropped): returns the node
    stream, the polygon sizes and the node ``i`` of each."""
    node, g = np.unique(quads[:, 0], return_inverse=True)
    _, mids = np.unique(quads[:, [1, 3]], return_inverse=True)
    mids = mids.reshape(-1, 2)
    chain, k, is_open = _chains(g, mids[:, 0], mids[:, 1], len(node))
    if is_open.any():  # a boundary with a rim (not a closed surface): no cycle to merge
        raise ValueError("merge_boundary needs a closed boundary surface around every node")
    off = offsets_from_sizes(2 * k)
    out = np.empty(off[-1], dtype=np.int64)
    row = np.repeat(np.arange(len(node)), k)
    rank = np.arange(len(quads)) - np.repeat(offsets_from_sizes(k)[:-1], k)
    q = chain[row, rank]
    out[off[row] + 2 * rank] = quads[q, 1]
    out[off[row] + 2 * rank + 1] = quads[q, 2]
    return out, 2 * k, node


def _chains(group: np.ndarray, start: np.ndarray, end: np.ndarray, G: int):
    """Order the links ``start -> end`` (``(L,)`` keys, each start once per group) of every
    group ``0 .. G-1`` into a chain: returns ``chain (G, kmax)`` (link ids, -1 padded),
    links per group ``(G,)`` and whether the chain is open (bool ``(G,)``; a closed one
    starts at an arbitrary link)."""
    L = len(group)
    span = int(max(start.max(), end.max())) + 1
    key = group * span + start
    order = np.argsort(key)
    want = group * span + end
    pos = np.minimum(np.searchsorted(key[order], want), L - 1)
    found = key[order[pos]] == want
    nxt = np.where(found, order[pos], -1)  # -1: the chain ends (a boundary face)
    has_prev = np.zeros(L, dtype=bool)
    has_prev[nxt[found]] = True
    k = np.bincount(group, minlength=G)
    first = np.full(G, -1, dtype=np.int64)
    first[group[::-1]] = np.arange(L)[::-1]  # any link of each group
    open_start = np.flatnonzero(~has_prev)  # an open chain starts where nothing leads
    first[group[open_start]] = open_start
    is_open = np.zeros(G, dtype=bool)
    is_open[group[open_start]] = True
    # Walk all chains together, one step per round (at most the longest chain).
    chain = np.full((G, int(k.max())), -1, dtype=np.int64)
    cur = first
    for step in range(int(k.max())):
        live = step < k
        chain[live, step] = cur[live]
        cur = np.where(live, nxt[np.maximum(cur, 0)], -1)
    return chain, k, is_open


def _reversed_rows(off: np.ndarray) -> np.ndarray:
    """Positions in the reversed stream (``stream[::-1]``) that give every CSR row
    (``off (R+1,)``) reversed, the rows in their order."""
    n = off[-1]
    sizes = np.diff(off)
    # Row r reversed is stream[off[r+1]-1 .. off[r]], i.e. reversed-stream positions
    # n - off[r+1] .. n - off[r] - 1 in order.
    return np.repeat(n - off[1:], sizes) + np.arange(n) - np.repeat(off[:-1], sizes)


def _row_index(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Index in ``table (D, s)`` (distinct rows, sorted as ``unique_rows_count`` gives them)
    of every row of ``rows (R, s)``, all of which occur in it."""
    _, inverse, _ = unique_rows_count(np.concatenate([table, rows]))
    where = np.empty(len(table), dtype=np.int64)
    where[inverse[: len(table)]] = np.arange(len(table))
    return where[inverse[len(table) :]]


def _assemble(vertices, nodes, sizes, owner, P: int) -> Mesh:
    """Group the faces (node stream ``nodes``, ``sizes (F,)``, owning dual cell ``owner
    (F,)``) by dual cell, the cells by their number of distinct nodes."""
    face_off = offsets_from_sizes(sizes)
    order = np.argsort(owner, kind="stable")
    owner = owner[order]
    _, nodes = ragged_take(face_off, nodes, order)
    sizes = sizes[order]
    present = np.unique(owner)
    per_cell = np.bincount(owner, minlength=P)[present]
    pf = PolyFaces(offsets_from_sizes(per_cell), offsets_from_sizes(sizes), nodes)
    node_offsets, node_ids = pf.unique_nodes()
    k = np.diff(node_offsets)
    blocks, dual_of = [], []
    for size in np.unique(k):
        rows = np.flatnonzero(k == size)
        cells = np.stack([node_ids[node_offsets[r] : node_offsets[r + 1]] for r in rows])
        blocks.append(CellBlock(f"polyhedron{int(size)}", cells, pf.take(rows)))
        dual_of.append(present[rows])
    used = np.unique(nodes)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    blocks = [
        CellBlock(b.type, remap[b.cells], PolyFaces(b.faces.cell_offsets, b.faces.face_offsets,
                                                     remap[b.faces.nodes]))
        for b in blocks
    ]  # fmt: skip
    return Mesh(vertices[used], blocks, cell_data={"dual_of": dual_of})
