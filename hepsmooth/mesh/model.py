"""The mesh model: points, cell blocks and the data that rides along (docs/spec.md §4).

A :class:`Mesh` is what every file format is converted to and from. Cells are
kept as consecutive :class:`CellBlock` runs in file order (like meshio), so the
global cell order, ``cell_data`` and ``cell_sets`` line up with the file.

Heptahedra are a block type of their own (``"heptahedron"``, nodes
``b_0 .. b_5, a``, positively oriented). Polyhedra that are not hexagonal
pyramids pass through as ``"polyhedron<k>"`` blocks that keep their face lists.
Any other cell type (surface cells, quadratic cells, ...) passes through by
name with its node ids untouched.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..elements.cells import CELL_TYPES, is_polyhedron, is_volume
from .collapsed import split_collapsed
from .polyfaces import PolyFaces
from .topology import fixed_volumes, singleton_rows, unique_rows_count

HEPTAHEDRON = "heptahedron"

#: Pyramid-family block type by nodes per element, for ``(N, k, 3)`` batches.
PYRAMID_FAMILY_BY_NODES = {4: "tetra", 5: "pyramid", 7: HEPTAHEDRON}


@dataclass(eq=False)
class CellBlock:
    """A run of cells of one type.

    Parameters
    ----------
    type : str
        The cell type: a name of the cell table (``"tetra"``, ``"pyramid"``, ``"wedge"``,
        ``"hexahedron"``, ``"heptahedron"``, ...), ``"polyhedron<k>"``, or any other name,
        which passes through untouched.
    cells : array_like ``(M, k)`` of integers
        Point ids in VTK/meshio node order (for polyhedra: their ``k`` distinct point
        ids); stored as C-contiguous int64.
    faces : PolyFaces, optional
        The face lists, only (and always) for ``"polyhedron<k>"`` blocks.

    Raises
    ------
    TypeError
        ``cells`` are not integers.
    ValueError
        ``cells`` is not 2-D, has the wrong number of nodes for a table type, or
        ``faces`` is missing for a polyhedron block (or given for another).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> block = hs.CellBlock("tetra", [[0, 1, 2, 3]])
    >>> len(block), block.cells.dtype
    (1, dtype('int64'))
    >>> hs.CellBlock("tetra", [[0, 1, 2]])
    Traceback (most recent call last):
        ...
    ValueError: a 'tetra' cell has 4 nodes, got cells of shape (1, 3)
    """

    type: str
    cells: np.ndarray
    faces: PolyFaces | None = None

    def __post_init__(self) -> None:
        cells = np.asarray(self.cells)
        if cells.ndim != 2:
            raise ValueError(
                f"cells of a {self.type!r} block must have shape (M, k), got {cells.shape}"
            )
        if cells.size and not np.issubdtype(cells.dtype, np.integer):
            raise TypeError(f"cells of a {self.type!r} block must be integers, got {cells.dtype}")
        self.cells = np.ascontiguousarray(cells, dtype=np.int64)
        known = CELL_TYPES.get(self.type)
        if known is not None and self.cells.shape[1] != known.num_nodes:
            raise ValueError(
                f"a {self.type!r} cell has {known.num_nodes} nodes, "
                f"got cells of shape {self.cells.shape}"
            )
        if is_polyhedron(self.type):
            if self.faces is None or self.faces.num_cells != len(self.cells):
                raise ValueError(
                    f"a {self.type!r} block needs face lists for each of its "
                    f"{len(self.cells)} cells"
                )
        elif self.faces is not None:
            raise ValueError(f"only polyhedron blocks carry face lists, not {self.type!r}")

    def __len__(self) -> int:
        return len(self.cells)

    def polyfaces(self) -> PolyFaces | None:
        """Face lists of a volume block (from the table for fixed types), else ``None``."""
        if self.faces is not None:
            return self.faces
        t = CELL_TYPES.get(self.type)
        return None if t is None else PolyFaces.from_fixed(self.cells, t.faces)


def coordinates(points: Any, copy: bool = False) -> np.ndarray:
    """``points`` as a float32 array if they are float32, else float64: the types a
    :class:`Mesh` holds (and smoothing computes in). ``copy``: always a new C array."""
    a = np.asarray(points)
    dtype = np.float32 if a.dtype == np.float32 else np.float64
    return np.array(a, dtype=dtype, order="C") if copy else a.astype(dtype, copy=False)


@dataclass(eq=False)
class Mesh:
    """A volume or surface mesh.

    Parameters
    ----------
    points : array_like ``(P, 3)`` or ``(P, 2)``
        Coordinates, float64, or float32 when given float32 (a file's float32 coordinates
        stay float32, and the mesh passes then compute in float32; anything else becomes
        float64). Planar ``(P, 2)`` points are held as ``(P, 3)`` with ``z = 0`` (a file
        read with two coordinates remembers it in ``file_info`` and is written so again).
    blocks : list of CellBlock
        Cell runs in file order.
    point_data : dict, optional
        name -> ``(P, ...)`` array.
    cell_data : dict, optional
        name -> one array per block (``(M_b, ...)``).
    field_data : dict, optional
        name -> array.
    point_sets : dict, optional
        name -> point ids.
    cell_sets : dict, optional
        name -> one array of block-local cell ids per block (sets named ``gmsh:*`` hold
        gmsh's entity information instead and pass through unchanged).
    file_info : FileInfo, optional
        How the file it was read from was written (:class:`hepsmooth.io.FileInfo`, which
        only ``hepsmooth.io`` reads), or None.

    Raises
    ------
    ValueError
        ``points`` is not ``(P, 3)`` or ``(P, 2)``, a block refers to a point id outside
        ``0 .. P-1``, or a ``cell_data`` entry does not have one array per block.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> points = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    >>> mesh = hs.Mesh(points, [hs.CellBlock("tetra", [[0, 1, 2, 3]])])
    >>> mesh
    <hepsmooth.Mesh: 4 points; cells tetra: 1>
    >>> mesh.num_cells, mesh.points.dtype, mesh.cell_types
    (1, dtype('float64'), ['tetra'])
    """

    points: np.ndarray
    blocks: list[CellBlock]
    point_data: dict[str, np.ndarray] = field(default_factory=dict)
    cell_data: dict[str, list[np.ndarray]] = field(default_factory=dict)
    field_data: dict[str, Any] = field(default_factory=dict)
    point_sets: dict[str, np.ndarray] = field(default_factory=dict)
    cell_sets: dict[str, list[Any]] = field(default_factory=dict)
    file_info: Any = None

    def __post_init__(self) -> None:
        pts = coordinates(self.points)
        if pts.ndim == 2 and pts.shape[1] == 2:  # planar points: z = 0
            pts = np.column_stack([pts, np.zeros(len(pts), dtype=pts.dtype)])
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (P, 3) or (P, 2), got {pts.shape}")
        self.points = np.ascontiguousarray(pts)
        self.blocks = list(self.blocks)
        for b in self.blocks:
            if b.cells.size and (b.cells.min() < 0 or b.cells.max() >= len(self.points)):
                raise ValueError(
                    f"{b.type!r} cells refer to point ids outside 0..{len(self.points) - 1}"
                )
        for name, arrays in self.cell_data.items():
            if len(arrays) != len(self.blocks):
                raise ValueError(
                    f"cell_data[{name!r}] has {len(arrays)} arrays for {len(self.blocks)} blocks"
                )

    # -- sizes and lookups -------------------------------------------------------------

    @property
    def num_points(self) -> int:
        return len(self.points)

    @property
    def num_cells(self) -> int:
        return sum(len(b) for b in self.blocks)

    @property
    def cell_types(self) -> list[str]:
        """Block types present, in first-appearance order."""
        return list(dict.fromkeys(b.type for b in self.blocks))

    def __repr__(self) -> str:
        counts: dict[str, int] = {}
        for b in self.blocks:
            counts[b.type] = counts.get(b.type, 0) + len(b)
        cells = ", ".join(f"{k}: {v}" for k, v in counts.items()) or "none"
        return f"<hepsmooth.Mesh: {self.num_points} points; cells {cells}>"

    def block_offsets(self) -> np.ndarray:
        """Global index of each block's first cell, and the total: ``(B+1,)`` int64."""
        return np.concatenate([[0], np.cumsum([len(b) for b in self.blocks])]).astype(np.int64)

    def _blocks_of(self, type: str) -> Iterator[tuple[int, CellBlock]]:
        for i, b in enumerate(self.blocks):
            if b.type == type:
                yield i, b

    def cells(self, type: str) -> np.ndarray:
        """Point ids of all cells of ``type``, ``(M, k)`` int64, in cell order."""
        parts = [b.cells for _, b in self._blocks_of(type)]
        if parts:
            return np.concatenate(parts) if len(parts) > 1 else parts[0]
        if type in CELL_TYPES:
            return np.zeros((0, CELL_TYPES[type].num_nodes), dtype=np.int64)
        raise ValueError(f"the mesh has no {type!r} cells; it has {self.cell_types}")

    def cell_indices(self, type: str) -> np.ndarray:
        """Global cell indices of the cells of ``type``, ``(M,)`` int64."""
        off = self.block_offsets()
        parts = [np.arange(off[i], off[i + 1]) for i, _ in self._blocks_of(type)]
        return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, dtype=np.int64)

    def cell_nodes(self, ids: np.ndarray) -> np.ndarray:
        """The distinct point ids of the cells with global indices ``ids``, sorted ``(n,)``."""
        ids = np.asarray(ids, dtype=np.int64)
        off = self.block_offsets()
        block = np.searchsorted(off, ids, side="right") - 1
        parts = [np.zeros(0, dtype=np.int64)]
        for i in np.unique(block):
            parts.append(self.blocks[i].cells[ids[block == i] - off[i]].ravel())
        return np.unique(np.concatenate(parts))

    def elements(self, type: str = HEPTAHEDRON) -> np.ndarray:
        """Node coordinates of all cells of ``type``: ``(M, k, 3)`` float64.

        For ``"heptahedron"``, ``"pyramid"`` and ``"tetra"`` this is the
        ``(N, n+1, 3)`` layout of the element API (base nodes, then the apex).
        """
        return self.points[self.cells(type)]

    def with_points(self, points: np.ndarray) -> Mesh:
        """The same mesh with new ``(P, 3)`` coordinates (topology and data shared; float32
        points stay float32, others become float64)."""
        pts = coordinates(points)
        if pts.shape != self.points.shape:
            raise ValueError(f"points must have shape {self.points.shape}, got {pts.shape}")
        return self._with(pts.copy(), self.blocks)

    def with_blocks(self, blocks: list[CellBlock]) -> Mesh:
        """The same mesh with other cell blocks of the same sizes (points and data shared)."""
        if [len(b) for b in blocks] != [len(b) for b in self.blocks]:
            raise ValueError("with_blocks needs as many blocks of as many cells as the mesh has")
        return self._with(self.points, blocks)

    def _with(self, points: np.ndarray, blocks: list[CellBlock]) -> Mesh:
        return Mesh(
            points,
            blocks,
            dict(self.point_data),
            dict(self.cell_data),
            dict(self.field_data),
            dict(self.point_sets),
            dict(self.cell_sets),
            self.file_info,
        )

    # -- geometry -------------------------------------------------------------------

    def block_volumes(self, i: int) -> np.ndarray:
        """Signed volumes of the cells of block ``i``, ``(M_i,)`` float64; NaN if not 3D.

        Divergence theorem over the outward faces, each face fanned from its node
        centroid. For pyramid-family cells this equals :func:`hepsmooth.volume`;
        VTK triangulates non-planar faces differently, so its volumes of cells
        with warped faces differ slightly.
        """
        b = self.blocks[i]
        if not is_volume(b.type):
            return np.full(len(b), np.nan)
        t = CELL_TYPES.get(b.type)
        return fixed_volumes(self.points, b.cells, t.faces if t else b.faces)

    def cell_volumes(self) -> np.ndarray:
        """Signed volume of every cell, ``(num_cells,)`` float64 (length³; see
        :meth:`block_volumes`)."""
        parts = [self.block_volumes(i) for i in range(len(self.blocks))]
        return np.concatenate(parts) if parts else np.zeros(0)

    def faces(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Faces of all volume cells, grouped by size: ``{s: (nodes (F_s, s), cell (F_s,))}``.

        ``nodes`` are outward cycles of point ids, ``cell`` the global cell index. A collapsed
        cell (repeated node ids) gives the faces of the cell it really is (docs/spec.md §4.4).
        """
        groups: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        off = self.block_offsets()
        for i, b in enumerate(self.blocks):
            if b.type in CELL_TYPES:  # fixed type: gather straight from the face table
                cell_ids = np.arange(off[i], off[i + 1], dtype=np.int64)
                keep, found = split_collapsed(b.type, b.cells)
                parts = [(b.type, b.cells[keep], cell_ids[keep])]
                parts += [(t, cells, cell_ids[rows]) for t, (rows, cells) in found.items()]
                for t, cells, ids in parts:  # collapsed cells: the faces of what they are
                    for s, local in CELL_TYPES[t].face_groups.items():
                        nodes = cells[:, local].reshape(-1, s)
                        groups.setdefault(s, []).append((nodes, np.repeat(ids, len(local))))
            elif b.faces is not None:
                pf = b.faces
                sizes = pf.face_sizes()
                fcell = pf.face_cells() + off[i]
                for s in np.unique(sizes):
                    sel = np.flatnonzero(sizes == s)
                    nodes = pf.nodes[pf.face_offsets[sel, None] + np.arange(s)]
                    groups.setdefault(int(s), []).append((nodes, fcell[sel]))
        return {
            s: (np.concatenate([g[0] for g in gs]), np.concatenate([g[1] for g in gs]))
            for s, gs in sorted(groups.items())
        }

    def face_counts(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Distinct faces and their cell counts: ``{s: (sorted nodes (D_s, s), count (D_s,))}``.

        In a conforming mesh every count is 1 (boundary) or 2 (interior).
        """
        out = {}
        for s, (nodes, _) in self.faces().items():
            rows, _, counts = unique_rows_count(np.sort(nodes, axis=1))
            out[s] = (rows, counts)
        return out

    def boundary_faces(self, faces: dict | None = None) -> dict[int, np.ndarray]:
        """Faces that belong to exactly one volume cell: ``{s: (F_s, s)}`` outward node cycles
        (``faces``: :meth:`faces` if the caller already has them)."""
        out = {}
        for s, (nodes, _) in (self.faces() if faces is None else faces).items():
            out[s] = nodes[singleton_rows(np.sort(nodes, axis=1))]
        return out

    def boundary_nodes(self) -> np.ndarray:
        """Sorted point ids on faces that belong to exactly one volume cell, ``(B,)`` int64.

        The default fixed set of mesh smoothing (docs/spec.md §4).
        """
        parts = [f.ravel() for f in self.boundary_faces().values()]
        return np.unique(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)

    # -- conversions ----------------------------------------------------------------

    @classmethod
    def from_elements(cls, X: np.ndarray) -> Mesh:
        """A mesh of unconnected cells from an ``(N, k, 3)`` batch (k = 4, 5 or 7).

        Node order as in the element API (base, then apex), which is VTK's for
        tetra (k = 4) and pyramid (k = 5). Every element gets its own ``k`` points.
        """
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 3 or X.shape[2] != 3 or X.shape[1] not in PYRAMID_FAMILY_BY_NODES:
            raise ValueError(
                f"elements must have shape (N, k, 3) with k in {sorted(PYRAMID_FAMILY_BY_NODES)}"
                f" (tetra, pyramid, heptahedron), got {X.shape}"
            )
        n, k = X.shape[:2]
        cells = np.arange(n * k, dtype=np.int64).reshape(n, k)
        return cls(X.reshape(-1, 3), [CellBlock(PYRAMID_FAMILY_BY_NODES[k], cells)])


__all__ = ["HEPTAHEDRON", "CellBlock", "Mesh"]
