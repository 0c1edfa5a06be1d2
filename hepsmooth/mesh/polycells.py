"""Kernel tables of general polyhedra: face lists that are no table type (docs/spec.md §4.6).

A polyhedron that is not a tet, pyramid, wedge, hexahedron, heptahedron or prism in
disguise (:mod:`hepsmooth.mesh.polytypes`) has its own face structure, so the mesh
kernels cannot take its tables as compile-time constants the way they take a cell
type's. Instead, :func:`poly_tables` builds, vectorised over all such cells, one set of
run-time CSR tables that the kernels read (layout: ``kernels.mesh.polyhedra``):

* the decomposition of docs/spec.md §4.6: a virtual node at the centroid of every face
  with more than three nodes and one at the cell's vertex centroid ``g``; a polygon
  gives the tets ``(p_{i+1}, p_i, f, g)``, a triangle ``(p_0, p_2, p_1, g)``;
* the corner tets ``(v, p, s, t)`` at every vertex with exactly three edges (``p``/``s``
  its predecessor/successor in one face, ``t`` the third neighbour);
* the edges (for GETMe's scaling) and the tets per node (GETMe's mean of images).

A cell whose faces do not close consistently (every directed edge once, its reverse
once) is rejected and its nodes held. A cell listed with inward faces (negative
volume) is walked backwards in these tables only; the mesh keeps its face lists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..elements.cells import CELL_TYPES
from .polyfaces import PolyFaces, offsets_from_sizes, ragged_take

#: Quality normalisation of general polyhedra: the mean decomposition-tet mean ratio of
#: the cube under this decomposition (the hexahedron's ``q_max``), so a cube scores 1.
Q_REF = float(CELL_TYPES["hexahedron"].q_max)

_I = np.int64


@dataclass(frozen=True, eq=False)
class PolyCells:
    """General polyhedra of a mesh, ready for the kernels.

    ``nodes`` (CSR ``node_ptr (M+1,)``, ``nodes``): each cell's distinct point ids in its
    block's node order; ``global_ids (M,)``: the cells' indices among all the mesh's cells;
    ``tables``: the kernels' ``POLY`` tables in ``PolyTables`` order, without the first cell
    and with the two sizes as one pair (``kernel_tuple`` makes the record); ``rejected``:
    global ids of the polyhedra whose faces do not close.
    """

    node_ptr: np.ndarray
    nodes: np.ndarray
    global_ids: np.ndarray
    tables: tuple
    rejected: np.ndarray

    @property
    def num_cells(self) -> int:
        return len(self.global_ids)

    def kernel_tuple(self, first_cell: int):
        """The kernels' ``POLY`` record (``kernels.mesh.polyhedra.PolyTables``), its cells
        starting at internal cell ``first_cell``."""
        from ..kernels.mesh.polyhedra import PolyTables

        (ext, kmax), cface, fptr, floc, fvirt, cg, cptr, corners, eptr, edges, iptr, images = (
            self.tables
        )
        return PolyTables(
            first_cell=int(first_cell),
            ext_size=int(ext),
            max_nodes=int(kmax),
            cell_faces=cface,
            face_ptr=fptr,
            face_nodes=floc,
            face_virtual=fvirt,
            centroid=cg,
            corner_ptr=cptr,
            corners=corners,
            edge_ptr=eptr,
            edges=edges,
            image_ptr=iptr,
            images=images,
            q_ref=Q_REF,
        )

    def subset(self, keep: np.ndarray) -> PolyCells:
        """The cells where ``keep (M,)`` is true, their tables cut out (nothing recomputed)."""
        rows = np.flatnonzero(keep)
        ext_k, cface, fptr, floc, fvirt, cg, cptr, corners, eptr, edges, iptr, images = self.tables
        cface2, face_ids = ragged_take(cface, np.arange(len(fvirt), dtype=_I), rows)
        fptr2, floc2 = ragged_take(fptr, floc, face_ids)
        cptr2, corner_ids = ragged_take(cptr, np.arange(len(corners), dtype=_I), rows)
        eptr2, edge_ids = ragged_take(eptr, np.arange(len(edges), dtype=_I), rows)
        iptr2, images2 = ragged_take(iptr, images, rows)
        node_ptr, nodes = ragged_take(self.node_ptr, self.nodes, rows)
        tables = (ext_k, cface2, fptr2, floc2, fvirt[face_ids], cg[rows], cptr2,
                  corners[corner_ids], eptr2, edges[edge_ids], iptr2, images2)  # fmt: skip
        return PolyCells(node_ptr, nodes, self.global_ids[rows], tables, self.rejected)

    def edges(self) -> np.ndarray:
        """Every cell's edges as point-id pairs, ``(E, 2)``."""
        edge_ptr, edges = self.tables[8], self.tables[9]
        cell = np.repeat(np.arange(self.num_cells), np.diff(edge_ptr))
        return self.nodes[self.node_ptr[cell][:, None] + edges]


def _empty() -> tuple:
    z1 = np.zeros(1, dtype=_I)
    z0 = np.zeros(0, dtype=_I)
    tables = ((0, 0), z1, z1, z0, z0, z0, z1, np.zeros((0, 4), _I), z1, np.zeros((0, 2), _I),
              z1, z0)  # fmt: skip
    return z1, z0, z0, tables, z0


def poly_cells(parts: list[tuple[np.ndarray, PolyFaces, np.ndarray]], points) -> PolyCells:
    """The tables of the polyhedra ``parts = [(cells (M, k), faces, global ids (M,))]``."""
    built = [_block(cells, faces, ids, points) for cells, faces, ids in parts if len(cells)]
    built = [b for b in built if b is not None]
    rejected = np.concatenate([b.pop("rejected") for b in built]) if built else np.zeros(0, _I)
    built = [b for b in built if len(b["ids"])]
    if not built:
        empty = _empty()
        return PolyCells(empty[0], empty[1], empty[2], empty[3], rejected)
    return _concatenate(built, rejected)


def _block(cells: np.ndarray, faces: PolyFaces, ids: np.ndarray, points) -> dict:
    """Tables of one block's polyhedra (all ``k`` nodes), local node indices."""
    M, k = cells.shape
    e = _entries(cells, faces)
    ok = _closed(M, k, e.cell, e.loc, e.loc[e.next])
    ok[e.face_cell[e.fsize < 3]] = False
    keep = np.flatnonzero(ok)
    out = {"rejected": ids[~ok], "ids": ids[keep]}
    if not len(keep):
        return out
    if len(keep) < M:  # rare: the entries of the kept cells only
        faces, cells = faces.take(keep), cells[keep]
        e = _entries(cells, faces)
    # Walk the cells listed inward backwards.
    flip = _volumes(points, cells, e.fsize, e.cell, faces.nodes, e.next) < 0.0
    loc = e.loc[np.where(flip[e.cell], e.start + (e.size - e.pos) % e.size, e.start + e.pos)]
    prv = e.start + (e.pos - 1) % e.size
    out.update(_tables(len(keep), k, e.fsize, e.face_cell, e.cell, loc, loc[e.next], loc[prv]))
    out.update(cells=cells, k=k)
    return out


@dataclass(frozen=True)
class _Entries:
    """Per face entry (one node of one face cycle): its cell, local node index, position in
    its face, the face's start and size, and the entry after it in the cycle."""

    fsize: np.ndarray
    face_cell: np.ndarray
    cell: np.ndarray
    loc: np.ndarray
    start: np.ndarray
    pos: np.ndarray
    size: np.ndarray
    next: np.ndarray


def _entries(cells: np.ndarray, faces: PolyFaces) -> _Entries:
    fsize, face_cell = faces.face_sizes(), faces.face_cells()
    cell = np.repeat(face_cell, fsize)
    start = np.repeat(faces.face_offsets[:-1], fsize)
    pos = np.arange(len(cell)) - start
    size = np.repeat(fsize, fsize)
    loc = _local_index(cells, cell, faces.nodes)
    return _Entries(fsize, face_cell, cell, loc, start, pos, size, start + (pos + 1) % size)


def _local_index(cells: np.ndarray, entry_cell: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Position of every face entry's point id in its cell's node list (``-1`` if absent)."""
    M = len(cells)
    order = np.argsort(cells, axis=1, kind="stable")
    srt = np.take_along_axis(cells, order, axis=1)
    span = np.int64(max(int(cells.max(initial=0)), int(nodes.max(initial=0))) + 1)
    flat = (np.arange(M, dtype=_I)[:, None] * span + srt).ravel()
    key = entry_cell * span + nodes
    at = np.minimum(np.searchsorted(flat, key), len(flat) - 1)
    return np.where(flat[at] == key, order.ravel()[at], -1).astype(_I)


def _closed(M: int, k: int, cell: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cells whose faces close consistently: every directed edge once, its reverse once."""
    ok = np.ones(M, dtype=bool)
    bad_entry = (a < 0) | (b < 0) | (a == b)
    ok[cell[bad_entry]] = False
    kk = np.int64(k) * k
    key = np.sort(cell * kk + a * k + b)  # sorting beats np.unique/np.isin here (measured)
    ok[key[1:][key[1:] == key[:-1]] // kk] = False  # a directed edge twice
    rev = cell * kk + b * k + a
    at = np.minimum(np.searchsorted(key, rev), len(key) - 1)
    ok[cell[key[at] != rev]] = False  # an edge without its reverse
    used = np.zeros(M * k, dtype=bool)
    used[(cell * k + a)[~bad_entry]] = True
    ok &= used.reshape(M, k).all(axis=1)  # every node on some face
    return ok


def _volumes(points, cells, fsize, cell, nodes, nxt) -> np.ndarray:
    """Signed volume of every cell from its faces as listed (``nodes``: the entries' point
    ids, ``nxt``: each entry's successor): the divergence theorem over fans from the face
    centroids, about the cell's first node (any point gives the volume of a closed surface;
    a node of the cell keeps the cancellation small far from the origin)."""
    P = np.asarray(points, dtype=np.float64)
    g = P[cells[:, 0]][cell]
    a = P[nodes] - g
    b = a[nxt]
    face = np.repeat(np.arange(len(fsize)), fsize)
    fc = [np.bincount(face, weights=a[:, d], minlength=len(fsize))[face] / np.repeat(fsize, fsize)
          for d in range(3)]  # fmt: skip
    # (a x b) . fc, written out: np.cross on (S, 3) took most of this function's time
    det = (a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]) * fc[0]
    det += (a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]) * fc[1]
    det += (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) * fc[2]
    return np.bincount(cell, weights=det, minlength=len(cells)) / 6.0


def _tables(M, k, fsize, face_cell, entry_cell, loc, nxt, prv) -> dict:
    """Decomposition, corner, edge and image tables of ``M`` cells (entries already oriented)."""
    polygon = fsize > 3
    # Virtual nodes: polygon faces get k, k+1, ... in face order; the cell centroid last.
    rank = np.cumsum(polygon) - 1
    first_rank = np.zeros(M, dtype=_I)
    n_poly = np.bincount(face_cell, weights=polygon, minlength=M).astype(_I)
    first_rank[1:] = np.cumsum(n_poly)[:-1]
    fvirt = np.where(polygon, k + rank - first_rank[face_cell], -1).astype(_I)
    cg = (k + n_poly).astype(_I)
    # Tets per node: 2 per polygon containing it (its two edges there), 1 per triangle.
    per_entry = np.where(np.repeat(polygon, fsize), 2, 1)
    images = np.bincount(entry_cell * k + loc, weights=per_entry, minlength=M * k).astype(_I)
    corners = _corners(M, k, entry_cell, loc, nxt, prv)
    edges = _distinct(entry_cell * (k * k) + np.minimum(loc, nxt) * k + np.maximum(loc, nxt))
    e_cell, rest = np.divmod(edges, k * k)
    return {
        "fsize": fsize,
        "face_cell": face_cell,
        "loc": loc,
        "fvirt": fvirt,
        "cg": cg,
        "images": images,
        "corners": corners,
        "edges": (e_cell, np.column_stack(np.divmod(rest, k)).astype(_I)),
        "ext": int(cg.max()) + 1,
    }


def _corners(M, k, entry_cell, loc, nxt, prv) -> tuple[np.ndarray, np.ndarray]:
    """``(cell (C,), rows (C, 4))``: corner tets at the vertices on exactly three faces."""
    vertex = entry_cell * k + loc
    faces_at = np.bincount(vertex, minlength=M * k)
    nb_sum = np.bincount(vertex, weights=nxt + prv, minlength=M * k)
    order = np.argsort(vertex, kind="stable")
    starts = np.ones(len(order), dtype=bool)
    starts[1:] = vertex[order[1:]] != vertex[order[:-1]]
    first = order[starts]  # each vertex's first entry
    first = first[faces_at[vertex[first]] == 3]
    v = vertex[first]
    p, s = prv[first], nxt[first]
    t = (nb_sum[v] / 2).astype(_I) - p - s
    rows = np.column_stack([loc[first], p, s, t]).astype(_I)
    return entry_cell[first], rows


def _distinct(keys: np.ndarray) -> np.ndarray:
    """The distinct values of ``keys``, ascending."""
    keys = np.sort(keys)
    keep = np.ones(len(keys), dtype=bool)
    keep[1:] = keys[1:] != keys[:-1]
    return keys[keep]


def _concatenate(built: list[dict], rejected: np.ndarray) -> PolyCells:
    """One ``PolyCells`` from the per-block tables (their entries are local to each cell, so
    only the offsets are rebuilt)."""

    def per_cell(key) -> np.ndarray:  # how many rows of table ``key`` each cell owns
        return np.concatenate([np.bincount(key(b), minlength=len(b["ids"])) for b in built])

    node_sizes = np.concatenate([np.full(len(b["ids"]), b["k"], _I) for b in built])
    nodes = np.concatenate([b["cells"].ravel() for b in built])
    face_sizes = np.concatenate([b["fsize"] for b in built])
    faces_per = per_cell(lambda b: b["face_cell"])
    corner_cells = per_cell(lambda b: b["corners"][0])
    edge_cells = per_cell(lambda b: b["edges"][0])
    tables = (
        (max(b["ext"] for b in built), max(b["k"] for b in built)),
        offsets_from_sizes(faces_per),
        offsets_from_sizes(face_sizes),
        np.concatenate([b["loc"] for b in built]),
        np.concatenate([b["fvirt"] for b in built]),
        np.concatenate([b["cg"] for b in built]),
        offsets_from_sizes(corner_cells),
        np.concatenate([b["corners"][1] for b in built]).reshape(-1, 4),
        offsets_from_sizes(edge_cells),
        np.concatenate([b["edges"][1] for b in built]).reshape(-1, 2),
        offsets_from_sizes(node_sizes),
        np.concatenate([b["images"] for b in built]),
    )
    tables = tuple(np.ascontiguousarray(t) if isinstance(t, np.ndarray) else t for t in tables)
    ids = np.concatenate([b["ids"] for b in built])
    return PolyCells(offsets_from_sizes(node_sizes), nodes, ids, tables, rejected)
