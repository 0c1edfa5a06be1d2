"""Splitting a mesh into pieces and putting pieces back together (partitioned files).

:func:`rcb` partitions the cells by recursive coordinate bisection of their centroids
(balanced piece sizes, compact pieces, no graph library needed). :func:`piece` cuts one
piece out as a mesh of its own (the points it uses, renumbered) with the global ids of
its points and cells, which :func:`merge` uses to rebuild the whole mesh exactly: points
shared between pieces become one point again and cells return to their order.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .model import CellBlock, Mesh


class Piece(NamedTuple):
    """One piece: its own ``mesh`` and the global ids of its points ``(P_i,)`` and cells
    ``(C_i,)`` in the whole mesh."""

    mesh: Mesh
    node_ids: np.ndarray
    cell_ids: np.ndarray


def cell_centroids(mesh: Mesh) -> np.ndarray:
    """Vertex centroid of every cell, ``(C, 3)``, in the mesh's cell order."""
    parts = [mesh.points[b.cells].mean(axis=1) for b in mesh.blocks if len(b)]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def rcb(points: np.ndarray, parts: int) -> np.ndarray:
    """Recursive coordinate bisection: a part id in ``0 .. parts-1`` per point ``(C,)``.

    Each step splits a set along its longest extent at the rank that gives the two sides
    numbers of parts in proportion (``parts`` need not be a power of two).
    """
    if parts < 1:
        raise ValueError(f"parts must be >= 1, got {parts}")
    out = np.zeros(len(points), dtype=np.int64)
    stack = [(np.arange(len(points)), 0, parts)]
    while stack:
        ids, first, k = stack.pop()
        if k == 1 or len(ids) == 0:
            out[ids] = first
            continue
        X = points[ids]
        axis = int(np.argmax(X.max(axis=0) - X.min(axis=0))) if len(ids) else 0
        order = ids[np.argsort(X[:, axis], kind="stable")]
        left = k // 2
        cut = round(len(ids) * left / k)
        stack.append((order[:cut], first, left))
        stack.append((order[cut:], first + left, k - left))
    return out


def piece(mesh: Mesh, part: np.ndarray, p: int) -> Piece:
    """The cells with ``part == p`` (``part``: one id per cell) as a mesh of their own."""
    offsets = mesh.block_offsets()
    blocks, cell_ids, keep_rows = [], [], []
    for i in range(len(mesh.blocks)):
        rows = np.flatnonzero(part[offsets[i] : offsets[i + 1]] == p)
        keep_rows.append(rows)
        if len(rows):
            cell_ids.append(offsets[i] + rows)
    used = [mesh.blocks[i].cells[rows].ravel() for i, rows in enumerate(keep_rows)]
    nodes = np.unique(np.concatenate(used)) if used else np.zeros(0, dtype=np.int64)
    for i, rows in enumerate(keep_rows):
        if not len(rows):
            continue
        b = mesh.blocks[i]
        faces = None
        if b.faces is not None:
            f = b.faces.take(rows)
            faces = type(f)(f.cell_offsets, f.face_offsets, np.searchsorted(nodes, f.nodes))
        blocks.append(CellBlock(b.type, np.searchsorted(nodes, b.cells[rows]), faces))
    present = [i for i, rows in enumerate(keep_rows) if len(rows)]
    sub = Mesh(
        mesh.points[nodes],
        blocks,
        {k: v[nodes] for k, v in mesh.point_data.items()},
        {k: [v[i][keep_rows[i]] for i in present] for k, v in mesh.cell_data.items()},
        dict(mesh.field_data),
        file_info=mesh.file_info,
    )
    ids = np.concatenate(cell_ids) if cell_ids else np.zeros(0, dtype=np.int64)
    return Piece(sub, nodes, ids)


def merge(pieces: list[Piece]) -> Mesh:
    """The whole mesh again: points by their global ids, cells in global order (runs of one
    type and node count become blocks), point and cell data reassembled. Vectorised per
    (type, node count) group."""
    from .polyfaces import PolyFaces

    num_points = 1 + max((int(p.node_ids.max()) for p in pieces if len(p.node_ids)), default=-1)
    points = np.zeros((num_points, 3))
    point_data: dict[str, np.ndarray] = {}
    groups: dict[tuple[str, int], list] = {}  # (type, k) -> [(gids, nodes, faces, data)]
    for p in pieces:
        points[p.node_ids] = p.mesh.points
        for name, values in p.mesh.point_data.items():
            if name not in point_data:
                point_data[name] = np.zeros((num_points, *values.shape[1:]), values.dtype)
            point_data[name][p.node_ids] = values
        start = 0
        for i, b in enumerate(p.mesh.blocks):
            gids = p.cell_ids[start : start + len(b)]
            start += len(b)
            faces = None
            if b.faces is not None:
                faces = PolyFaces(
                    b.faces.cell_offsets, b.faces.face_offsets, p.node_ids[b.faces.nodes]
                )
            data = {k: v[i] for k, v in p.mesh.cell_data.items()}
            groups.setdefault((b.type, b.cells.shape[1]), []).append(
                (gids, p.node_ids[b.cells], faces, data)
            )
    keys = list(groups)
    merged = [_concatenate_group(groups[k]) for k in keys]
    gid = np.concatenate([m[0] for m in merged]) if merged else np.zeros(0, dtype=np.int64)
    group = (
        np.concatenate([np.full(len(m[0]), g) for g, m in enumerate(merged)]) if merged else gid
    )
    local = np.concatenate([np.arange(len(m[0])) for m in merged]) if merged else gid
    order = np.argsort(gid, kind="stable")
    group, local = group[order], local[order]
    cuts = np.flatnonzero(np.diff(group)) + 1
    blocks, cell_data = [], {}
    for run in np.split(np.arange(len(order)), cuts):
        if not len(run):
            continue
        g = int(group[run[0]])
        rows = local[run]
        _, nodes, faces, data = merged[g]
        blocks.append(
            CellBlock(keys[g][0], nodes[rows], None if faces is None else faces.take(rows))
        )
        for name, values in data.items():
            cell_data.setdefault(name, []).append(values[rows])
    field = dict(pieces[0].mesh.field_data) if pieces else {}
    return Mesh(points, blocks, point_data, cell_data, field)


def _concatenate_group(parts: list) -> tuple:
    """One group's segments as ``(gids, nodes, faces, data)`` arrays."""
    from .polyfaces import PolyFaces

    gids = np.concatenate([p[0] for p in parts])
    nodes = np.concatenate([p[1] for p in parts])
    faces = None if parts[0][2] is None else PolyFaces.concatenate([p[2] for p in parts])
    data = {k: np.concatenate([p[3][k] for p in parts]) for k in parts[0][3]}
    return gids, nodes, faces, data
