"""Boundary layers: stacks of thin wedges and hexahedra grown from the boundary (spec §4.10).

A *column* starts at a wedge or hexahedron with a face on the boundary (a wedge: one of
its triangles; a hexahedron: any face) whose *height* — the distance of the opposite
face's centroid from the plane of that face (:func:`wall_distance`) — is below
:data:`WALL_ASPECT` times the mean edge of the boundary face. It goes on through the
opposite face into the next wedge or hexahedron as long as that cell is thin across the
face pair it enters through (below :data:`MAX_ASPECT`). A column that reaches the
boundary again, or meets a column coming the other way (thin cells from wall to wall:
an extruded block), is no boundary layer. Level ``k`` of a column is its ``k``-th cell
from the wall. The *layer surfaces* are the faces a column leaves its cells through,
oriented away from the wall: smoothing lets the layer nodes slide on them, so that
every node keeps its distance from the wall while it moves along its layer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .collapsed import split_collapsed
from .model import Mesh

#: A layer cell is at most this thin: height / mean edge of the face it enters through.
#: Measured on gmsh's 12-layer wedge extrusion (first 0.001, growth 1.3, triangles of
#: size 0.1): 0.01 at the wall, 0.27 at the twelfth layer; a cube is 1.
MAX_ASPECT = 0.5
#: A column's first cell, at the wall, is at most this thin. The plate's first layer:
#: 0.009-0.013; distorted isotropic hexahedra reached 0.145 at the side wall of a gmsh
#: cylinder whose top was sheared by 20 % (and grew false "layers" with 0.5 alone).
WALL_ASPECT = 0.1
#: ... or up to this thin next to a column's first cell (:func:`_grown_starts`).
WALL_GROWN = 0.2
#: Opposite face pairs (node cycles in VTK order) across which a column may run.
FACE_PAIRS = {
    "wedge": (((0, 1, 2), (3, 4, 5)),),
    "hexahedron": (
        ((0, 1, 2, 3), (4, 5, 6, 7)),
        ((0, 1, 5, 4), (3, 2, 6, 7)),
        ((0, 3, 7, 4), (1, 2, 6, 5)),
    ),
}


@dataclass(frozen=True)
class Layers:
    """The boundary layers of a mesh (:func:`find_layers`).

    ``level (C,)``: per global cell its level from the wall (1, 2, ...), 0 outside every
    column; ``cells (L,)``, ``column (L,)``, ``depth (L,)``: the layer cells, the column
    each is in (0 .. ``columns - 1``) and its level; ``bottom``/``top``: per face size
    ``s``, ``(rows (n,), cycles (n, s))`` of the faces each layer cell enters and leaves
    its column through (rows index ``cells``; node ``i`` of a top face is joined to node
    ``i`` of its bottom face by a column edge); ``surfaces``: the layer surfaces (the
    ``top`` faces, oriented away from the wall), one array ``(F, s)`` per face size.
    """

    level: np.ndarray
    cells: np.ndarray
    column: np.ndarray
    depth: np.ndarray
    bottom: dict[int, tuple[np.ndarray, np.ndarray]]
    top: dict[int, tuple[np.ndarray, np.ndarray]]
    columns: int
    surfaces: list[np.ndarray]
    loose: np.ndarray  # nodes of inverted cells, on no layer surface (find_layers' broken)

    @property
    def count(self) -> int:
        """The deepest level (0: no layers)."""
        return int(self.depth.max()) if len(self.depth) else 0

    @property
    def nodes(self) -> np.ndarray:
        """The nodes off the wall of every layer cell (those on a layer surface)."""
        if not self.top:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate([f.ravel() for f in self.surfaces]))

    def heights(self, P: np.ndarray) -> np.ndarray:
        """``(columns, count)``: each layer cell's height at the points ``P`` (the distance
        between the centroids of its bottom and top faces; NaN past a column's end)."""
        H = np.full((self.columns, self.count), np.nan)
        for s, (rows, bottom) in self.bottom.items():
            top = self.top[s][1]  # the same rows: a cell's two faces have one size
            h = wall_distance(P, bottom, top)
            H[self.column[rows], self.depth[rows] - 1] = h
        return H

    def report(self, P: np.ndarray) -> dict[str, Any]:
        """``columns``, ``count``, the first layer's heights (median, min, max) and the
        growth per level (median over the columns of height(k) / height(k - 1))."""
        H = self.heights(P)
        with np.errstate(invalid="ignore", divide="ignore"):
            growth = [float(np.nanmedian(H[:, k] / H[:, k - 1])) for k in range(1, self.count)]
        first = H[:, 0] if self.count else np.zeros(0)
        return {"columns": self.columns, "count": self.count,
                "first_height": [float(np.median(first)), float(first.min()),
                                 float(first.max())] if len(first) else [],
                "growth": growth}  # fmt: skip


def wall_distance(P: np.ndarray, bottom: np.ndarray, top: np.ndarray) -> np.ndarray:
    """``(n,)`` heights of the cells between the faces ``bottom``/``top`` ``(n, s)``: the
    distance of the top face's centroid from the bottom face's plane (its centroid and
    unit Newell normal), so that a layer node sliding along its layer leaves it as it is."""
    x = P[bottom]
    normal = _newell(P, bottom)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    unit = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    return np.abs(np.einsum("ij,ij->i", P[top].mean(axis=1) - x.mean(axis=1), unit))


def layer_line(before: dict[str, Any], after: dict[str, Any] | None, mode: str) -> str:
    """One line of what the boundary layers were (and became): ``Layers.report`` dicts."""
    if not before["count"]:
        return "no boundary layers found"
    med, lo, hi = before["first_height"]
    g = np.median(before["growth"]) if before["growth"] else float("nan")
    text = (f"{before['count']} boundary layers over {before['columns']} columns: first height "
            f"{med:.4g} (min {lo:.4g}, max {hi:.4g}), growth {g:.3g}")  # fmt: skip
    if after is not None:
        med2, lo2, hi2 = after["first_height"]
        g2 = np.median(after["growth"]) if after["growth"] else float("nan")
        text += f" -> {med2:.4g} (min {lo2:.4g}, max {hi2:.4g}), growth {g2:.3g}"
    how = {"slide": "their nodes slid on their layer surfaces", "hold": "their nodes held"}
    return text + (f"; {how[mode]}" if mode in how else "")


#: Face keys are sorted node ids padded to this length with -1 (triangles and quads).
_KEY = 4


@dataclass
class _Sides:
    """Every (cell, face pair, side) of the wedges and hexahedra, one *entry* each."""

    cell: np.ndarray  # (E,) global cell id
    partner: np.ndarray  # (E,) the entry of the same cell and pair on the other side
    faces: np.ndarray  # (E, 4) node cycles, -1 after a triangle's three
    size: np.ndarray  # (E,) nodes of the face

    def aspect(self, P: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Of the entries ``e``: the partner face's distance from this face
        (:func:`wall_distance`) over this face's mean edge (inf for a collapsed face)."""
        out = np.empty(len(e))
        for s in np.unique(self.size[e]):
            r = np.flatnonzero(self.size[e] == s)
            f, g = self.faces[e[r], :s], self.faces[self.partner[e[r]], :s]
            h = wall_distance(P, f, g)
            edge = np.linalg.norm(P[f] - P[np.roll(f, -1, axis=1)], axis=2).mean(axis=1)
            out[r] = np.divide(h, edge, out=np.full_like(h, np.inf), where=edge > 0)
        return out


def _sides(mesh: Mesh) -> _Sides:
    parts: dict[str, list[np.ndarray]] = {k: [] for k in _Sides.__dataclass_fields__}
    count = 0
    off = mesh.block_offsets()
    for i, b in enumerate(mesh.blocks):
        if b.type not in FACE_PAIRS or not len(b.cells):
            continue
        keep, _ = split_collapsed(b.type, b.cells)  # collapsed cells are other types
        ids = np.arange(off[i], off[i + 1], dtype=np.int64)[keep]
        conn, m = b.cells[keep], int(keep.sum())
        for pair in FACE_PAIRS[b.type]:
            for side in (0, 1):
                f = conn[:, list(pair[side])]
                other = count + (m if side == 0 else -m)
                count += m
                parts["cell"].append(ids)
                parts["partner"].append(np.arange(other, other + m))
                parts["faces"].append(
                    np.pad(f, ((0, 0), (0, _KEY - f.shape[1])), constant_values=-1)
                )
                parts["size"].append(np.full(m, f.shape[1]))
    if not count:
        empty = np.zeros(0, np.int64)
        return _Sides(empty, empty, np.zeros((0, _KEY), np.int64), empty)
    return _Sides(**{k: np.concatenate(v) for k, v in parts.items()})


def _keys(faces: np.ndarray) -> np.ndarray:
    """``(n, 4)``: the sorted node ids of each face ``(n, k <= 4)``, padded with -1."""
    return np.sort(np.pad(faces, ((0, 0), (0, _KEY - faces.shape[1])), constant_values=-1), 1)


def _groups(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(order, group)``: an order of the rows of ``keys`` in which equal rows are
    adjacent, and the group number of each row in that order."""
    order = np.lexsort(keys.T[::-1])
    k = keys[order]
    new = np.r_[True, (k[1:] != k[:-1]).any(axis=1)] if len(k) else np.zeros(0, bool)
    return order, np.cumsum(new) - 1


def _mates(keys: np.ndarray) -> np.ndarray:
    """``(E,)``: the other entry with the same key where exactly two have it, else -1."""
    mate = np.full(len(keys), -1, dtype=np.int64)
    order, group = _groups(keys)
    count = np.bincount(group)
    pair = np.flatnonzero((group[:-1] == group[1:]) & (count[group[:-1]] == 2))
    mate[order[pair]], mate[order[pair + 1]] = order[pair + 1], order[pair]
    return mate


def _on_boundary(keys: np.ndarray, boundary: list[np.ndarray]) -> np.ndarray:
    """``(E,)``: whether each key is one of the ``boundary`` faces (arrays ``(F, s)``)."""
    every = np.concatenate([keys, *(_keys(f) for f in boundary if f.shape[1] <= _KEY)])
    order, group = _groups(every)
    tag = np.r_[np.zeros(len(keys), bool), np.ones(len(every) - len(keys), bool)][order]
    has = np.zeros(group[-1] + 1 if len(group) else 0, dtype=bool)
    has[group[tag]] = True
    out = np.zeros(len(every), dtype=bool)
    out[order] = has[group]
    return out[: len(keys)]


def _newell(P: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(n, 3)`` Newell normals (twice the area vectors) of the cycles ``faces (n, s)``."""
    x = P[faces]
    return np.cross(x, np.roll(x, -1, axis=1)).sum(axis=1)


def _away_from(P: np.ndarray, faces: np.ndarray, wall_side: np.ndarray) -> np.ndarray:
    """``faces (n, s)`` as cycles whose normals point away from their ``wall_side`` faces."""
    up = P[faces].mean(axis=1) - P[wall_side].mean(axis=1)
    flip = np.einsum("ij,ij->i", _newell(P, faces), up) < 0
    out = faces.copy()
    out[flip] = out[flip, ::-1]
    return out


def _grown_starts(S: _Sides, start: np.ndarray, aspect: np.ndarray, n: int) -> np.ndarray:
    """``(len(start),)`` bool: the wall entries that start a column: thinner than
    :data:`WALL_ASPECT`, or thinner than :data:`WALL_GROWN` and sharing a wall node with a
    start (repeatedly). Noise of 0.3 of a layer's own height took some first cells of a
    gmsh pipe's layer (aspect 0.075) over 0.1; their neighbours still start columns."""
    ok = aspect < WALL_ASPECT
    maybe = np.flatnonzero((aspect < WALL_GROWN) & ~ok)
    faces = S.faces[start[maybe]]
    while len(maybe):
        marked = np.zeros(n + 1, dtype=bool)  # index -1 (a triangle's padding): never marked
        marked[S.faces[start[ok]].ravel()] = True
        marked[-1] = False
        joins = marked[faces].any(axis=1)
        if not joins.any():
            break
        ok[maybe[joins]] = True
        maybe, faces = maybe[~joins], faces[~joins]
    return ok


def find_layers(
    mesh: Mesh, boundary: list[np.ndarray] | None = None, broken: np.ndarray | None = None
) -> Layers:
    """The boundary-layer columns of ``mesh`` (module docstring); ``boundary``: its boundary
    faces (arrays ``(F, s)``) if already known (a piece of a mesh: those no other piece
    has); ``broken (C,)``: cells (inverted ones) whose nodes are left off the layer
    surfaces (``loose``), free to be untangled. All columns grow one level at a time; a
    cell two columns reach at once goes to the one whose wall face is thinner."""
    S = _sides(mesh)
    level = np.zeros(mesh.num_cells, dtype=np.int64)
    keys = _keys(S.faces)
    mate = _mates(keys)
    if boundary is None:
        boundary = list(mesh.boundary_faces().values())
    wall = _on_boundary(keys, boundary) if len(keys) else mate > 0
    P = mesh.points
    start = np.flatnonzero(wall)
    aspect = S.aspect(P, start)
    thin = _grown_starts(S, start, aspect, mesh.num_points)
    start, aspect = start[thin], aspect[thin]
    start = start[np.argsort(aspect, kind="stable")]
    _, first = np.unique(S.cell[start], return_index=True)  # a cell's thinnest wall face
    current = start[np.sort(first)]
    column = np.arange(len(current))
    entries, columns, depths, through = [], [], [], []
    entry_of = np.full(mesh.num_cells, -1, dtype=np.int64)  # a layer cell's entry
    column_of = np.full(mesh.num_cells, -1, dtype=np.int64)
    k = 0
    while len(current):
        k += 1
        _, first = np.unique(S.cell[current], return_index=True)  # one column per cell
        keep = np.sort(first)
        current, column = current[keep], column[keep]
        level[S.cell[current]] = k
        entry_of[S.cell[current]], column_of[S.cell[current]] = current, column
        entries.append(current)
        columns.append(column)
        depths.append(np.full(len(current), k))
        nxt = mate[S.partner[current]]
        through.append(column[wall[S.partner[current]]])  # left through the boundary
        ok = nxt >= 0
        taken = np.zeros(len(nxt), dtype=bool)
        taken[ok] = level[S.cell[nxt[ok]]] > 0
        head_on = np.flatnonzero(taken)  # met a column coming the other way: wall to wall
        head_on = head_on[S.partner[entry_of[S.cell[nxt[head_on]]]] == nxt[head_on]]
        through += [column[head_on], column_of[S.cell[nxt[head_on]]]]
        ok &= ~taken
        ok[ok] = S.aspect(P, nxt[ok]) < MAX_ASPECT
        current, column = nxt[ok], column[ok]
    e = np.concatenate(entries) if entries else np.zeros(0, np.int64)
    col = np.concatenate(columns) if columns else np.zeros(0, np.int64)
    depth = np.concatenate(depths) if depths else np.zeros(0, np.int64)
    if through:  # a column from wall to wall is a structured block, not a layer on a wall
        span = np.isin(col, np.concatenate(through))
        level[S.cell[e[span]]] = 0
        e, col, depth = e[~span], col[~span], depth[~span]
    used = np.unique(col)  # renumber: columns whose start was a duplicate are gone
    col = np.searchsorted(used, col)
    rows = np.arange(len(e))
    loose = np.zeros(mesh.num_points, dtype=bool)
    if broken is not None and broken.any():
        off = mesh.block_offsets()
        for i, b in enumerate(mesh.blocks):
            if b.type in FACE_PAIRS or b.faces is None:  # fixed types; polyhedra: their ids
                loose[b.cells[broken[off[i] : off[i + 1]]].ravel()] = True
    bottom, top, surfaces = {}, {}, []
    for s in np.unique(S.size[e]) if len(e) else []:
        r = rows[S.size[e] == s]
        f, g = S.faces[e[r], :s], S.faces[S.partner[e[r]], :s]
        bottom[int(s)], top[int(s)] = (r, f), (r, g)
        on = ~loose[g].any(axis=1)  # faces with a loose node are no sliding surface
        surfaces.append(_away_from(mesh.points, g[on], f[on]))
    return Layers(level, S.cell[e], col, depth, bottom, top, len(used), surfaces,
                  np.flatnonzero(loose))  # fmt: skip


#: Jacobi passes of the layer-thickness averaging (:func:`restore_heights`): on gmsh's
#: 12-layer plate with node noise of 0.3 × the shortest edge, 40 passes brought the
#: first-layer heights back within 1.3 % of the design everywhere and the median growth
#: of each level within 1.1 % (20 passes: 3.5 % and 2.2 %; docs/decisions.md).
HEIGHT_PASSES = 40


def node_columns(L: Layers, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(down (P,), level (P,), normal (P, 3))``: per node of a layer surface the node
    below it on its column edge (-1 elsewhere), its level, and the unit wall normal of its
    column (the area-weighted normal of the wall faces around the column's foot, pointing
    into the layers)."""
    n = len(P)
    down = np.full(n, -1, dtype=np.int64)
    level = np.zeros(n, dtype=np.int64)
    wall = np.zeros((n, 3))
    for s, (rows, bottom) in L.bottom.items():
        top = L.top[s][1]
        down[top.ravel()] = bottom.ravel()
        level[top.ravel()] = np.repeat(L.depth[rows], s)
        first = L.depth[rows] == 1
        area = _newell(P, bottom[first])
        up = P[top[first]].mean(axis=1) - P[bottom[first]].mean(axis=1)
        area *= np.sign(np.einsum("ij,ij->i", area, up))[:, None]
        np.add.at(wall, bottom[first].ravel(), np.repeat(area, s, axis=0))
    norm = np.linalg.norm(wall, axis=1, keepdims=True)
    normal = np.divide(wall, norm, out=np.zeros_like(wall), where=norm > 0)
    for k in range(1, L.count + 1):  # every column node takes its foot's normal
        at = np.flatnonzero(level == k)
        normal[at] = normal[down[at]]
    return down, level, normal


def restore_heights(
    P: np.ndarray, L: Layers, held: np.ndarray, passes: int = HEIGHT_PASSES
) -> np.ndarray:
    """``P`` with the column edges averaged along each layer (spec §4.10).

    A layer node's column edge is its offset from the node below it: its *thickness*
    along the column's wall normal and its *lean* across it. ``passes`` Jacobi passes
    replace both by the mean of the node's own and its neighbours' on its layer surface
    (held nodes keep theirs, and their neighbours see it); the nodes are then rebuilt from
    the wall up: the new node below, plus the averaged lean (in the node's tangent plane),
    plus the averaged thickness along the normal. Noise across the column edges goes;
    what is equal along a layer (the design's heights, growth and straight columns) stays,
    up to rounding.
    """
    down, level, normal = node_columns(L, P)
    nodes = np.flatnonzero(down >= 0)
    offset = np.zeros((len(P), 3))
    offset[nodes] = P[nodes] - P[down[nodes]]
    t = np.einsum("ij,ij->i", offset, normal)
    lean = offset - t[:, None] * normal
    edges = np.concatenate([np.stack([f, np.roll(f, -1, axis=1)], -1).reshape(-1, 2)
                            for f in L.surfaces])  # fmt: skip
    a, b = np.concatenate([edges[:, 0], edges[:, 1]]), np.concatenate([edges[:, 1], edges[:, 0]])
    degree = np.bincount(a, minlength=len(P)).astype(np.float64)
    move = np.zeros(len(P), dtype=bool)
    move[nodes] = ~held[nodes]
    for _ in range(passes):
        t = np.where(move, (t + np.bincount(a, t[b], len(P))) / (1.0 + degree), t)
        for d in range(3):
            acc = np.bincount(a, lean[b, d], len(P))
            lean[:, d] = np.where(move, (lean[:, d] + acc) / (1.0 + degree), lean[:, d])
    out = np.array(P, dtype=np.float64)
    for k in range(1, L.count + 1):
        at = np.flatnonzero((level == k) & move)
        n = normal[at]
        along = lean[at] - np.einsum("ij,ij->i", lean[at], n)[:, None] * n
        out[at] = out[down[at]] + along + t[at, None] * n
    return out.astype(P.dtype, copy=False)
