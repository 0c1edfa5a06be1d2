"""Face lists of polyhedra in CSR form, and recognition of heptahedra among them.

A polyhedron cell is a list of faces, each a cycle of point ids (VTK's face
stream, meshio's ``polyhedronN`` cells). :class:`PolyFaces` stores ``M`` of them
as three flat arrays so that reading, writing and geometry stay vectorised.
:func:`canonical_heptahedra` finds the hexagonal pyramids among them and puts
their nodes in hepsmooth's canonical, positively oriented order (docs/spec.md §1, §4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

HEX_BASE = 6  # base nodes of a heptahedron


def ragged_take(
    offsets: np.ndarray, values: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``rows`` of a CSR array: returns ``(new_offsets (len(rows)+1,), new_values)``.

    Row ``r`` of the input is ``values[offsets[r]:offsets[r + 1]]``.
    """
    rows = np.asarray(rows, dtype=np.int64)
    starts = offsets[rows]
    lengths = offsets[rows + 1] - starts
    new_offsets = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(lengths, out=new_offsets[1:])
    # Position of every output value in ``values``: its row's start plus its rank in the row.
    pos = np.repeat(starts - new_offsets[:-1], lengths) + np.arange(new_offsets[-1])
    return new_offsets, values[pos]


def offsets_from_sizes(sizes: np.ndarray) -> np.ndarray:
    """CSR offsets ``(len(sizes)+1,)`` int64 from row sizes."""
    out = np.zeros(len(sizes) + 1, dtype=np.int64)
    np.cumsum(sizes, out=out[1:])
    return out


@dataclass(frozen=True, eq=False)
class PolyFaces:
    """Faces of ``M`` polyhedra.

    Cell ``c`` owns faces ``cell_offsets[c] .. cell_offsets[c+1]-1``; face ``f`` is
    the node cycle ``nodes[face_offsets[f]:face_offsets[f+1]]`` (point ids).
    Shapes: ``cell_offsets (M+1,)``, ``face_offsets (F+1,)``, ``nodes (S,)``, all int64.
    """

    cell_offsets: np.ndarray
    face_offsets: np.ndarray
    nodes: np.ndarray

    def __post_init__(self) -> None:
        for name in ("cell_offsets", "face_offsets", "nodes"):
            object.__setattr__(
                self, name, np.ascontiguousarray(getattr(self, name), dtype=np.int64)
            )
        if len(self.cell_offsets) < 1 or len(self.face_offsets) < 1:
            raise ValueError("PolyFaces offsets need at least one entry (the leading 0)")
        if self.cell_offsets[-1] != self.num_faces or self.face_offsets[-1] != len(self.nodes):
            raise ValueError(
                "inconsistent PolyFaces: offsets do not end at the number of faces / nodes"
            )

    @property
    def num_cells(self) -> int:
        return len(self.cell_offsets) - 1

    @property
    def num_faces(self) -> int:
        return len(self.face_offsets) - 1

    def __len__(self) -> int:
        return self.num_cells

    def face_sizes(self) -> np.ndarray:
        """Nodes per face, ``(F,)``."""
        return np.diff(self.face_offsets)

    def faces_per_cell(self) -> np.ndarray:
        """Faces per cell, ``(M,)``."""
        return np.diff(self.cell_offsets)

    def face_cells(self) -> np.ndarray:
        """Owning cell of every face, ``(F,)``."""
        return np.repeat(np.arange(self.num_cells), self.faces_per_cell())

    def take(self, cells: np.ndarray) -> PolyFaces:
        """The faces of the cells ``cells`` (indices), in that order."""
        cell_offsets, face_ids = ragged_take(
            self.cell_offsets, np.arange(self.num_faces, dtype=np.int64), cells
        )
        face_offsets, nodes = ragged_take(self.face_offsets, self.nodes, face_ids)
        return PolyFaces(cell_offsets, face_offsets, nodes)

    def slice(self, start: int, stop: int) -> PolyFaces:
        """The faces of cells ``start .. stop-1``."""
        return self.take(np.arange(start, stop, dtype=np.int64))

    @staticmethod
    def concatenate(parts: Sequence[PolyFaces]) -> PolyFaces:
        """Cells of ``parts`` one after the other."""
        if not parts:
            return PolyFaces(np.zeros(1), np.zeros(1), np.zeros(0))
        cell_sizes = np.concatenate([p.faces_per_cell() for p in parts])
        face_sizes = np.concatenate([p.face_sizes() for p in parts])
        nodes = np.concatenate([p.nodes for p in parts])
        return PolyFaces(offsets_from_sizes(cell_sizes), offsets_from_sizes(face_sizes), nodes)

    @staticmethod
    def from_fixed(cells: np.ndarray, faces: Sequence[Sequence[int]]) -> PolyFaces:
        """Face lists of ``M`` cells of one type: ``cells (M, k)``, local ``faces`` tuples."""
        cells = np.asarray(cells, dtype=np.int64)
        stream = np.array([i for f in faces for i in f], dtype=np.int64)
        sizes = np.array([len(f) for f in faces], dtype=np.int64)
        m = len(cells)
        return PolyFaces(
            np.arange(m + 1, dtype=np.int64) * len(faces),
            offsets_from_sizes(np.tile(sizes, m)),
            cells[:, stream].ravel(),
        )

    @staticmethod
    def from_lists(cells: Sequence[Sequence[Sequence[int]]]) -> PolyFaces:
        """From meshio's polyhedron cells: one list of faces (node id sequences) per cell.

        meshio keeps polyhedra as nested Python lists, so this walks them once.
        """
        faces = [np.asarray(f, dtype=np.int64).ravel() for c in cells for f in c]
        cell_sizes = np.fromiter((len(c) for c in cells), dtype=np.int64, count=len(cells))
        face_sizes = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
        nodes = np.concatenate(faces) if faces else np.zeros(0, dtype=np.int64)
        return PolyFaces(offsets_from_sizes(cell_sizes), offsets_from_sizes(face_sizes), nodes)

    def to_lists(self) -> list[list[np.ndarray]]:
        """meshio's polyhedron cells: per cell, a list of ``(s,)`` int64 face arrays."""
        faces = np.split(self.nodes, self.face_offsets[1:-1])
        co = self.cell_offsets
        return [faces[co[c] : co[c + 1]] for c in range(self.num_cells)]

    def unique_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Sorted distinct point ids of every cell as CSR ``(offsets (M+1,), ids)``."""
        node_cell = np.repeat(self.face_cells(), self.face_sizes())
        order = np.lexsort((self.nodes, node_cell))
        c, n = node_cell[order], self.nodes[order]
        keep = np.ones(len(n), dtype=bool)
        keep[1:] = (c[1:] != c[:-1]) | (n[1:] != n[:-1])
        counts = np.bincount(c[keep], minlength=self.num_cells)
        return offsets_from_sizes(counts), n[keep]

    def equals(self, other: PolyFaces) -> bool:
        """Same cells, faces and node cycles (exactly, order included)."""
        return (
            np.array_equal(self.cell_offsets, other.cell_offsets)
            and np.array_equal(self.face_offsets, other.face_offsets)
            and np.array_equal(self.nodes, other.nodes)
        )


def _hexagon_candidates(faces: PolyFaces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells with one hexagon and six triangles (candidates for :func:`_pyramid_topology`).

    Returns ``(cells (C,), hexagon (C, 6), triangles (C, 6, 3))``: point ids as given.
    """
    nf = faces.faces_per_cell()
    sizes = faces.face_sizes()
    cand = np.flatnonzero(nf == HEX_BASE + 1)
    fids = faces.cell_offsets[cand, None] + np.arange(HEX_BASE + 1)  # (C, 7) face ids
    s = sizes[fids]
    ok = ((s == HEX_BASE).sum(axis=1) == 1) & ((s == 3).sum(axis=1) == HEX_BASE)
    cand, fids, s = cand[ok], fids[ok], s[ok]
    # The six triangles first (in their order), the hexagon last: a stable sort on
    # "is hexagon", by arithmetic (a per-row argsort was 30 % of this function).
    hex_pos = np.argmax(s == HEX_BASE, axis=1)[:, None]
    tri = np.arange(HEX_BASE)[None, :]
    order = np.concatenate([tri + (tri >= hex_pos), hex_pos], axis=1)
    fids = np.take_along_axis(fids, order, axis=1)
    starts = faces.face_offsets[fids]
    hexagon = faces.nodes[starts[:, HEX_BASE, None] + np.arange(HEX_BASE)]
    tris = faces.nodes[starts[:, :HEX_BASE, None] + np.arange(3)]
    return cand, hexagon, tris


def _pyramid_topology(hexagon: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which candidates are hexagonal pyramids, and their apex: ``(ok (C,), apex (C,))``.

    A hexagonal pyramid: six distinct hexagon nodes; every triangle holds one node
    off the hexagon (the same apex for all six) and two hexagon nodes adjacent in
    its cycle; and the six triangles use all six hexagon edges.
    """
    c = len(hexagon)
    distinct = (np.diff(np.sort(hexagon, axis=1), axis=1) != 0).all(axis=1)
    match = tris[:, :, :, None] == hexagon[:, None, None, :]  # (C, 6, 3, 6)
    on_hex = match.any(axis=3)  # (C, 6, 3)
    one_off = (on_hex.sum(axis=2) == 2).all(axis=1)
    off = np.argmin(on_hex, axis=2)  # the triangle's node off the hexagon
    apexes = np.take_along_axis(tris, off[:, :, None], axis=2)[:, :, 0]  # (C, 6)
    same_apex = (apexes == apexes[:, :1]).all(axis=1)
    # Positions in the hexagon cycle of each triangle's two hexagon nodes.
    pos = np.argmax(match, axis=3)  # (C, 6, 3); junk where the node is off the hexagon
    pos = np.where(on_hex, pos, -1)
    pos = np.sort(pos, axis=2)[:, :, 1:]  # (C, 6, 2): the two hexagon positions, p < q
    p, q = pos[:, :, 0], pos[:, :, 1]
    edge = np.where(q - p == 1, p, np.where((p == 0) & (q == HEX_BASE - 1), q, -1))
    all_edges = (np.sort(edge, axis=1) == np.arange(HEX_BASE)).all(axis=1)
    ok = distinct & one_off & same_apex & all_edges
    return ok, apexes[:, 0] if c else np.zeros(0, dtype=np.int64)


def _written_layout(hexagon: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Candidates whose faces are exactly as hepsmooth (``cells.CELL_TYPES``) writes them.

    Hexagon ``(b0, b5, b4, b3, b2, b1)`` (outward), triangle ``k`` = ``(b_{k+1}, b_{k+2}, a)``,
    seven distinct nodes. Returns ``(match (C,), base (C, 6))``. Recognising this
    layout directly skips the general topology search, which was 40 % of reading
    a file of 10^6 cells.
    """
    base = hexagon[:, [0, 5, 4, 3, 2, 1]]
    apex = tris[:, 0, 2]
    k = np.arange(HEX_BASE)
    expected = np.stack(
        [base[:, (k + 1) % HEX_BASE], base[:, (k + 2) % HEX_BASE], np.repeat(apex[:, None], 6, 1)],
        axis=2,
    )
    nodes = np.sort(np.concatenate([base, apex[:, None]], axis=1), axis=1)
    match = (tris == expected).all(axis=(1, 2)) & (np.diff(nodes, axis=1) != 0).all(axis=1)
    return match, base


def canonical_heptahedra(points: np.ndarray, faces: PolyFaces) -> tuple[np.ndarray, np.ndarray]:
    """Recognise hexagonal pyramids among polyhedra and order their nodes canonically.

    ``points``: ``(P, 3)`` coordinates; ``faces``: ``M`` polyhedra. Returns
    ``(is_heptahedron (M,) bool, nodes (M, 7) int64)``: for heptahedra the base
    ``b_0 .. b_5`` is the hexagon's cycle as given (any face may come first, any
    rotation or direction), the apex is node 6, and where the signed volume
    (:func:`pyramid_volumes`, equal to :func:`hepsmooth.volume`) is negative the base
    is walked the other way from the same ``b_0`` so the cell is positively
    oriented. Rows of other polyhedra are ``-1``. Vectorised over cells, NumPy only
    (reading a file compiles no kernel).
    """
    m = faces.num_cells
    is_hep = np.zeros(m, dtype=bool)
    nodes = np.full((m, HEX_BASE + 1), -1, dtype=np.int64)
    cand, hexagon, tris = _hexagon_candidates(faces)
    if len(cand) == 0:
        return is_hep, nodes
    fast, base = _written_layout(hexagon, tris)
    ok, apex = np.ones(len(cand), dtype=bool), tris[:, 0, 2].copy()
    hexagon = np.where(fast[:, None], base, hexagon)
    slow = np.flatnonzero(~fast)
    if len(slow):
        ok[slow], apex[slow] = _pyramid_topology(hexagon[slow], tris[slow])
    cand, hexagon, apex = cand[ok], hexagon[ok], apex[ok]
    if len(cand) == 0:
        return is_hep, nodes
    hep = np.concatenate([hexagon, apex[:, None]], axis=1)
    negative = pyramid_volumes(points[hep]) < 0.0
    # Reverse the cycle but keep b_0: (b0, b5, b4, b3, b2, b1).
    hep[negative, 1:HEX_BASE] = hep[negative, HEX_BASE - 1 : 0 : -1]
    is_hep[cand] = True
    nodes[cand] = hep
    return is_hep, nodes


def pyramid_volumes(X: np.ndarray) -> np.ndarray:
    """Signed volumes ``(N,)`` of n-gonal pyramids ``X (N, n+1, 3)``: the sum of the BDAMe
    tets ``(b_i, b_{i+1}, c, a)``, ``c`` the base vertex centroid (docs/spec.md §2.1).

    ``Σ_i det[b_i - c, b_{i+1} - c, a - c] = (Σ_i u_i × u_{i+1}) · (a - c)`` with
    ``u_i = b_i - c``, accumulated one base edge at a time over contiguous ``(N,)``
    columns (5x faster than ``np.cross`` on the ``(N, n, 3)`` array, measured).
    """
    n = X.shape[1] - 1
    c = X[:, :n].mean(axis=1)
    u = [np.ascontiguousarray(X[:, i] - c) for i in range(n)]
    area = np.zeros_like(c)  # Σ u_i × u_{i+1}
    for i in range(n):
        p, q = u[i], u[(i + 1) % n]
        area[:, 0] += p[:, 1] * q[:, 2] - p[:, 2] * q[:, 1]
        area[:, 1] += p[:, 2] * q[:, 0] - p[:, 0] * q[:, 2]
        area[:, 2] += p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    return np.einsum("ij,ij->i", area, X[:, n] - c) / 6.0
