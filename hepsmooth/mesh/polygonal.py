"""Polygon runs (docs/spec.md §4.12): a mesh's triangles, quads and polygons as its cells.

A mesh without volume cells (a planar FE mesh, a surface mesh of a CAD part) is smoothed as
a *polygon run*: its first-order triangle, quad and polygon blocks are the cells, grouped
by size (triangles, quads, then the k-gons by k), each measured against a fixed unit
reference normal (``kernels.mesh.polygons``):

* **planar** meshes (every node within ``PLANAR_RTOL`` × the bounding-box diagonal of one
  plane): the plane's normal, turned so that the polygons' signed areas sum positive. A
  polygon wound the other way is inverted, and untangling turns it over.
* **surfaces**: the polygon's own unit normal (Newell's), unless a corner turns against it
  (a reflex corner), it points away from the surface around it — the normalised sum over
  its nodes of the node normals, each the area-weighted sum of the normals of the node's
  polygons — or the polygon is a sliver (``SLIVER``): then that surrounding normal, so a
  polygon folded against its neighbours is inverted, and untangled toward them. (The
  surrounding normal alone tilts toward the other side of a sharp feature edge, where it
  turned gmsh's nearly flat quad corners on a cylinder wall inverted.)

Which nodes move (:mod:`hepsmooth.mesh.polygon_roles`): a planar mesh's inner nodes move
freely within its plane (the polygon step keeps a planar polygon in it); the *rim* (edges of one
polygon) follows ``boundary``: held, sliding along the rim polylines with their kinks held,
or free. On a surface every node slides within the input surface (the sliding machinery of
volume boundaries, :class:`~hepsmooth.mesh.sliding.Slider`, with the polygons as its
surface), its feature edges (dihedral angle above ``feature_angle``) and rims kept as
curves, so the surface neither shrinks nor loses its edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .model import Mesh
from .topology import unique_rows_count

#: A mesh is planar when no node lies farther than this × its diagonal from one plane.
PLANAR_RTOL = 1e-9
#: Below this isoperimetric quotient (relative to the regular polygon's) a polygon's own
#: normal is not its reference normal: three nodes of a sliver on a sphere span a plane at
#: any angle to the surface.
SLIVER = 0.25
#: Report names of the polygons by node count (others: ``polygon<k>``).
POLYGON_NAMES = {3: "triangle", 4: "quad"}


def is_polygon_block(name: str) -> bool:
    """True for the first-order 2-D cell types a polygon run smooths (``triangle``, ``quad``,
    ``polygon``, ``polygon<k>``)."""
    return name in ("triangle", "quad", "polygon") or (
        name.startswith("polygon") and name[7:].isdigit()
    )


def polygon_name(k: int) -> str:
    """The report name of a k-gon."""
    return POLYGON_NAMES.get(k, f"polygon{k}")


@dataclass(eq=False)
class PolygonCells:
    """A polygon run's cells (module docstring), grouped by size: polygon ``p`` has nodes
    ``nodes[node_ptr[p] : node_ptr[p + 1]]`` (its cycle as in the file), global cell id
    ``global_ids[p]`` and unit reference normal ``normals[p]``. ``plane``: the unit normal of
    a planar mesh, else None."""

    node_ptr: np.ndarray
    nodes: np.ndarray
    global_ids: np.ndarray
    normals: np.ndarray
    plane: np.ndarray | None

    @property
    def num_cells(self) -> int:
        return len(self.global_ids)

    @property
    def sizes(self) -> np.ndarray:
        return np.diff(self.node_ptr)

    def by_size(self) -> dict[int, np.ndarray]:
        """``{k: node lists (M_k, k)}`` in polygon order."""
        out = {}
        for k in np.unique(self.sizes):
            rows = np.flatnonzero(self.sizes == k)
            starts = self.node_ptr[rows]
            out[int(k)] = self.nodes[starts[:, None] + np.arange(k)]
        return out

    def ranges(self, first: int) -> dict[str, tuple[int, int]]:
        """``{report name: (c0, c1)}`` of each size, the polygons starting at cell ``first``."""
        sizes = self.sizes
        out = {}
        for k in np.unique(sizes):
            where = np.flatnonzero(sizes == k)
            out[polygon_name(int(k))] = (first + int(where[0]), first + int(where[-1]) + 1)
        return out

    def edges(self) -> np.ndarray:
        """Every polygon's cycle edges ``(S, 2)`` (one row per slot, repeats kept)."""
        parts = [np.stack([f, np.roll(f, -1, axis=1)], axis=-1).reshape(-1, 2)
                 for f in self.by_size().values()]  # fmt: skip
        return np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)

    def take(self, rows: np.ndarray, node_ids: np.ndarray) -> PolygonCells:
        """The polygons ``rows`` (ascending) with their nodes renumbered to positions in
        ``node_ids`` (ascending global ids): one part of a partitioned run."""
        sizes = self.sizes[rows]
        ptr = np.zeros(len(rows) + 1, dtype=np.int64)
        np.cumsum(sizes, out=ptr[1:])
        slots = np.repeat(self.node_ptr[rows] - ptr[:-1], sizes) + np.arange(ptr[-1])
        nodes = np.searchsorted(node_ids, self.nodes[slots]).astype(np.int64)
        return PolygonCells(ptr, nodes, self.global_ids[rows], self.normals[rows], self.plane)

    def kernel_tuple(self, first_cell: int):
        """The kernels' ``PolygonTables`` record, polygon 0 at internal cell ``first_cell``."""
        from ..kernels.mesh.polygons import PolygonTables

        K = int(self.sizes.max()) if self.num_cells else 3
        return PolygonTables(
            first_cell=int(first_cell),
            ext_size=K,
            max_nodes=K,
            normals=np.ascontiguousarray(self.normals, dtype=np.float64),
            coefficients=transformation_table(K),
            edges=cycle_edges(K),
            corner=corner_table(K),
        )


def default_parameters(k: int) -> tuple[float, float]:
    """``(λ, θ)`` of the k-gon's transformation: ``λ = 1/2``, ``θ = π/k``, but the GETMe
    book's examples' ``θ = π/4`` for triangles and ``π/6`` for quads (docs/spec.md §4.12)."""
    theta = {3: math.pi / 4.0, 4: math.pi / 6.0}.get(k, math.pi / max(k, 3))
    return 0.5, theta


def transformation_table(K: int) -> np.ndarray:
    """``(K + 1, 3)``: ``(c1, c2, c3)`` of eq. 5.26 for every k-gon up to ``K`` (rows < 3: 0)."""
    out = np.zeros((K + 1, 3))
    for k in range(3, K + 1):
        lam, theta = default_parameters(k)
        c1 = (1.0 - lam) * math.tan(theta)
        c2 = lam * (1.0 - lam) - c1 * c1
        out[k] = (c1, c2, 1.0 - 2.0 * c2)
    return out


def cycle_edges(K: int) -> np.ndarray:
    """``(K + 1, K, 2)``: row ``k``'s first ``k`` entries are the k-gon's edges
    ``(j, j + 1 mod k)``."""
    out = np.zeros((K + 1, K, 2), dtype=np.int64)
    for k in range(3, K + 1):
        j = np.arange(k)
        out[k, :k] = np.column_stack([j, (j + 1) % k])
    return out


def corner_table(K: int) -> np.ndarray:
    """``(K + 1, 2)``: ``(a, b) = (cos(2π/k) - 1, sin(2π/k))`` of the regular k-gon's corner."""
    out = np.zeros((K + 1, 2))
    for k in range(3, K + 1):
        out[k] = (math.cos(2.0 * math.pi / k) - 1.0, math.sin(2.0 * math.pi / k))
    return out


def polygon_blocks(mesh: Mesh) -> list[int]:
    """Indices of the mesh's non-empty polygon blocks."""
    return [i for i, b in enumerate(mesh.blocks) if is_polygon_block(b.type) and len(b)]


def polygon_cells(mesh: Mesh) -> PolygonCells:
    """The polygons of ``mesh`` (module docstring), grouped by size, with their normals."""
    offsets = mesh.block_offsets()
    by_k: dict[int, tuple[list, list]] = {}
    for i in polygon_blocks(mesh):
        b = mesh.blocks[i]
        acc = by_k.setdefault(b.cells.shape[1], ([], []))
        acc[0].append(b.cells)
        acc[1].append(np.arange(offsets[i], offsets[i + 1], dtype=np.int64))
    cells, ids = [], []
    for k in sorted(by_k):
        cells.append(np.concatenate(by_k[k][0]))
        ids.append(np.concatenate(by_k[k][1]))
    sizes = np.concatenate([np.full(len(c), c.shape[1]) for c in cells]) if cells else []
    node_ptr = np.zeros(len(sizes) + 1, dtype=np.int64)
    np.cumsum(sizes, out=node_ptr[1:])
    nodes = np.concatenate([c.ravel() for c in cells]).astype(np.int64) if cells else node_ptr[:0]
    gids = np.concatenate(ids) if ids else node_ptr[:0]
    normals, plane = reference_normals(np.asarray(mesh.points, dtype=np.float64), cells)
    return PolygonCells(node_ptr, nodes, gids, normals, plane)


def newell_normals(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """``(M, 3)`` Newell normals of polygons ``cells (M, k)``: twice their vector area."""
    X = points[cells]
    return np.cross(X, np.roll(X, -1, axis=1)).sum(axis=1)


def unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` over their length (zero rows stay zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def reference_normals(points: np.ndarray, cells: list[np.ndarray]) -> tuple[np.ndarray, Any]:
    """``(normals (M, 3), plane normal or None)`` of the polygons ``cells`` (a list of
    ``(M_k, k)`` arrays, in order): module docstring."""
    if not cells:
        return np.zeros((0, 3)), None
    area = np.concatenate([newell_normals(points, c) for c in cells])
    used = np.unique(np.concatenate([c.ravel() for c in cells]))
    X = points[used]
    centre = X.mean(axis=0)
    _, _, vt = np.linalg.svd(X - centre, full_matrices=False)
    axis = vt[-1]
    diagonal = float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))
    if float(np.abs((X - centre) @ axis).max()) <= PLANAR_RTOL * max(diagonal, 1e-300):
        plane = axis if float((area @ axis).sum()) >= 0.0 else -axis
        return np.tile(plane, (len(area), 1)), plane
    node_normal = np.zeros_like(points)
    for c, a in zip(cells, np.split(area, np.cumsum([len(c) for c in cells])[:-1]), strict=True):
        np.add.at(node_normal, c.ravel(), np.repeat(a, c.shape[1], axis=0))
    node_normal = unit(node_normal)
    around = np.concatenate([node_normal[c].sum(axis=1) for c in cells])
    weak = np.linalg.norm(around, axis=1) <= 1e-12  # nodes whose normals cancel: its own
    around[weak] = area[weak]
    around, own = unit(around), unit(area)
    trusted = ((own * around).sum(axis=1) > 0.0) & (isoperimetric(points, cells, area) >= SLIVER)
    trusted &= np.concatenate([_all_corners_positive(points, c, n) for c, n in
                               zip(cells, np.split(own, np.cumsum([len(c) for c in cells])[:-1]),
                                   strict=True)])  # fmt: skip
    return np.where(trusted[:, None], own, around), None


def _all_corners_positive(points: np.ndarray, f: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``(M,)``: whether every corner of the polygons ``f (M, k)`` turns positively about
    the normals ``n (M, 3)`` (a polygon with a reflex corner about its own normal takes the
    surrounding one: its own is no better a side than its fold)."""
    X = points[f]
    u = np.roll(X, -1, axis=1) - X
    v = np.roll(X, 1, axis=1) - X
    return (np.einsum("mkc,mc->mk", np.cross(u, v), n) > 0.0).all(axis=1)


def isoperimetric(points: np.ndarray, cells: list[np.ndarray], area: np.ndarray) -> np.ndarray:
    """``(M,)``: each polygon's area / perimeter², over the regular k-gon's (1 for it);
    ``area``: the polygons' Newell normals ``(M, 3)`` (twice their vector area), in order."""
    out, start = [], 0
    for f in cells:
        k = f.shape[1]
        X = points[f]
        a = 0.5 * np.linalg.norm(area[start : start + len(f)], axis=1)
        perimeter = np.linalg.norm(X[:, np.r_[1:k, 0]] - X, axis=2).sum(axis=1)
        regular = k / (4.0 * math.tan(math.pi / k))
        out.append(a / np.maximum(perimeter, 1e-300) ** 2 / regular)
        start += len(f)
    return np.concatenate(out) if out else np.zeros(0)


def area_and_volume(points: np.ndarray, cells: PolygonCells) -> tuple[float, float | None]:
    """``(total area, enclosed volume)`` of the polygons at ``points``; the volume (divergence
    theorem over the polygons' fans) only for a closed surface (no rim), else None."""
    area = 0.0
    volume = 0.0
    for f in cells.by_size().values():
        X = np.asarray(points, dtype=np.float64)[f]
        area += 0.5 * float(np.linalg.norm(newell_normals(points, f), axis=1).sum())
        for j in range(1, f.shape[1] - 1):  # the fan from node 0: x0 · (xj × xj+1) / 6
            volume += float(np.einsum("ij,ij->i", X[:, 0], np.cross(X[:, j], X[:, j + 1])).sum())
    closed = cells.plane is None and not len(rim_edges(cells))
    return area, volume / 6.0 if closed else None


def surface_changes(before: np.ndarray, after: np.ndarray, cells: PolygonCells) -> dict:
    """``MeshInfo`` fields of a polygon run: ``area_change`` (total area after / before - 1)
    and, for a closed surface, ``volume_change`` (the enclosed volume's)."""
    a0, v0 = area_and_volume(before, cells)
    a1, v1 = area_and_volume(after, cells)
    out: dict[str, float] = {"area_change": a1 / a0 - 1.0 if a0 > 0 else 0.0}
    if v0 is not None and v1 is not None and v0 != 0.0:
        out["volume_change"] = v1 / v0 - 1.0
    return out


def keep_enclosed_volume(
    P: np.ndarray, cells: PolygonCells, nodes: np.ndarray, normals: np.ndarray, volume: float
) -> np.ndarray | None:
    """``P`` with the nodes ``nodes`` moved by one distance ``d`` along their unit
    ``normals (len(nodes), 3)`` so that the closed surface encloses ``volume`` again
    (``preserve_volume`` of a polygon run, docs/spec.md §4.12): ``V(d)`` is a cubic, solved by
    the secant method from ``d = 0`` (a step of ``ΔV / area`` first). None: not closed."""

    def enclosed(d: float) -> float:
        Q = np.array(P, dtype=np.float64)
        Q[nodes] += d * normals
        return area_and_volume(Q, cells)[1]

    area, v0 = area_and_volume(P, cells)
    if v0 is None or area <= 0.0:
        return None
    d0, f0 = 0.0, v0 - volume
    d1 = -f0 / area
    for _ in range(20):
        f1 = enclosed(d1) - volume
        if abs(f1) <= 1e-14 * abs(volume) or f1 == f0:
            break
        d0, d1, f0 = d1, d1 - f1 * (d1 - d0) / (f1 - f0), f1
    Q = np.array(P, dtype=np.float64)
    Q[nodes] += d1 * normals
    return Q.astype(np.asarray(P).dtype, copy=False)


def rim_edges(cells: PolygonCells) -> np.ndarray:
    """The edges ``(R, 2)`` of exactly one polygon (the rims of an open surface or a plate)."""
    e = np.sort(cells.edges(), axis=1)
    rows, _, counts = unique_rows_count(e)
    return rows[counts == 1]


__all__ = ["PolygonCells", "is_polygon_block", "polygon_cells"]
