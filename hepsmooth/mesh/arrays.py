"""Flat arrays of a mixed mesh for the mesh kernels (``kernels.mesh``), built with NumPy.

The cells of the types in the cell table (``elements.cells.TYPE_NAMES``) take
part; they are regrouped by type (in order of their index in the mesh) and their node
lists concatenated. A collapsed cell (repeated node ids) takes part as the type it
really is (:mod:`hepsmooth.mesh.collapsed`): a hexahedron ``(0, 1, 2, 2, 4, 5, 6, 6)``
becomes the wedge ``(0, 1, 2, 4, 5, 6)`` here, while the mesh keeps its node list.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..elements.cells import CELL_TYPES, TYPE_NAMES
from ..errors import InputError
from ..kernels.mesh import NO_FRAMES, Frames, Topology  # plain NamedTuples: no numba
from .collapsed import split_collapsed
from .model import Mesh
from .polycells import PolyCells, poly_cells
from .polygonal import PolygonCells, polygon_blocks, polygon_cells
from .polytypes import split_polyhedra

_EMPTY = np.zeros(0, dtype=np.int64)

#: Kernel type index of the general polyhedra (after the table types) and every index's name.
POLY_TYPE = len(TYPE_NAMES)
#: Most table types a mesh may have for the mixed passes to be compiled for its types only:
#: for 2 types (the sample's) they compile in 7.8 s, for all 7 in 13 s (measured before the
#: eighth, penta_pyramid), so a mesh of more types gets the all-type passes, shared by all.
EXACT_TYPES = 2
#: Kernel type index of the polygons of a polygon run (docs/spec.md §4.12), after the
#: polyhedra: a run has polyhedra or polygons, never both.
POLYGON_TYPE = POLY_TYPE + 1
KERNEL_TYPE_NAMES = (*TYPE_NAMES, "polyhedron", "polygon")
#: The kernel families that carry run-time tables in ``topo.poly`` (not table types).
FAMILY_TYPES = (POLY_TYPE, POLYGON_TYPE)


def _csr(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(ptr (n+1,), order)``: positions of each key value, ascending (a stable sort)."""
    order = np.argsort(keys, kind="stable").astype(np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=ptr[1:])
    return ptr, order


@dataclass(eq=False)
class MeshArrays:
    """A mesh's supported cells as flat arrays (see ``kernels.mesh`` for the layout).

    ``type_ranges[t] = (c0, c1)``: internal cells of type index ``t`` (``POLY_TYPE``: the
    general polyhedra, last); ``global_ids (C,)``: each internal cell's index among all the
    mesh's cells; ``poly``: the general polyhedra's tables (``mesh.polycells``); ``frames``:
    the cells' target maps (``kernels.mesh.Frames``, :mod:`hepsmooth.mesh.targets`; none for
    the regular target).
    """

    num_points: int
    cptr: np.ndarray
    cnodes: np.ndarray
    ctype: np.ndarray
    slot_cell: np.ndarray
    ns_ptr: np.ndarray
    ns_slot: np.ndarray
    type_ranges: dict[int, tuple[int, int]]
    global_ids: np.ndarray
    poly: PolyCells
    frames: Frames = NO_FRAMES
    polygons: PolygonCells | None = None
    """A polygon run's polygons (``POLYGON_TYPE``, docs/spec.md §4.12), None otherwise."""

    def with_frames(self, frames: Frames) -> MeshArrays:
        """The same arrays with the target maps ``frames`` (the derived neighbour tables
        shared, not rebuilt)."""
        out = replace(self, frames=frames)
        for name in ("edge_pairs", "neighbours"):
            if name in self.__dict__:
                out.__dict__[name] = self.__dict__[name]
        return out

    @property
    def num_cells(self) -> int:
        return len(self.ctype)

    @property
    def kernel_types(self) -> tuple[int, ...]:
        """The type indices the passes over cells of any type are compiled for (``mesh.passes``),
        ascending, ``POLY_TYPE`` last when there are general polyhedra: the table types
        present, or every table type when more than ``EXACT_TYPES`` are (one compilation
        then serves every hybrid mesh). Never without a table type: type 0 stands in when
        there is none (the kernels need one)."""
        table = [t for t in sorted(self.type_ranges) if t not in FAMILY_TYPES]
        if len(table) > EXACT_TYPES:
            table = list(range(len(TYPE_NAMES)))
        table = table or [0]
        return (*table, *(t for t in FAMILY_TYPES if t in self.type_ranges))

    @cached_property
    def topo(self) -> Topology:
        """The kernels' ``topo`` record (``kernels.mesh.Topology``). Its ``ctype`` numbers the
        types present (``kernel_types``) from 0 (the general polyhedra last); ``poly``: the
        polyhedra's tables (``kernels.mesh.polyhedra.PolyTables``), ``None`` without
        polyhedra."""
        local = np.searchsorted(np.array(self.kernel_types, dtype=np.int64), self.ctype)
        poly = None
        if POLY_TYPE in self.type_ranges:
            poly = self.poly.kernel_tuple(self.type_ranges[POLY_TYPE][0])
        elif POLYGON_TYPE in self.type_ranges:
            poly = self.polygons.kernel_tuple(self.type_ranges[POLYGON_TYPE][0])
        return Topology(
            cptr=self.cptr,
            cnodes=self.cnodes,
            ctype=local,
            ns_ptr=self.ns_ptr,
            ns_slot=self.ns_slot,
            slot_cell=self.slot_cell,
            poly=poly,
            frames=self.frames,
        )

    @property
    def ranges_by_name(self) -> dict[str, tuple[int, int]]:
        """``type_ranges`` keyed by type name (``"polyhedron"``: the general polyhedra; a
        polygon run's polygons by size, ``"triangle"``, ``"quad"``, ``"polygon<k>"``)."""
        out = {}
        for t, r in self.type_ranges.items():
            if t == POLYGON_TYPE:
                out.update(self.polygons.ranges(r[0]))
            else:
                out[KERNEL_TYPE_NAMES[t]] = r
        return out

    @property
    def max_cell_nodes(self) -> int:
        """Most real nodes of any cell (the sequential pass's scratch sizes)."""
        return int(np.diff(self.cptr).max()) if self.num_cells else 0

    @cached_property
    def edge_pairs(self) -> np.ndarray:
        """The distinct edges ``(E, 2)`` of all cells, ``i < j``, sorted (built on demand)."""
        parts = [self.poly.edges()]
        if self.polygons is not None:
            parts.append(self.polygons.edges())
        for t, (c0, c1) in self.type_ranges.items():
            if t in FAMILY_TYPES:
                continue
            cells = self.cnodes[self.cptr[c0] : self.cptr[c1]].reshape(c1 - c0, -1)
            parts.append(cells[:, CELL_TYPES[TYPE_NAMES[t]].edges].reshape(-1, 2))
        if not parts:
            return np.zeros((0, 2), dtype=np.int64)
        # Distinct edges via one int64 key per pair: ~10x faster than np.unique(axis=0).
        e = np.sort(np.concatenate(parts), axis=1)
        n = max(self.num_points, 1)
        keys = np.unique(e[:, 0] * np.int64(n) + e[:, 1])
        return np.column_stack(np.divmod(keys, n)).astype(np.int64)

    @cached_property
    def neighbours(self) -> tuple[np.ndarray, np.ndarray]:
        """Edge neighbours of every node as CSR ``(nn_ptr (P+1,), nn_idx)``, ascending."""
        e = self.edge_pairs
        both = np.concatenate([e, e[:, ::-1]])
        both = both[np.lexsort((both[:, 1], both[:, 0]))]
        ptr = np.zeros(self.num_points + 1, dtype=np.int64)
        np.cumsum(np.bincount(both[:, 0], minlength=self.num_points), out=ptr[1:])
        return ptr, np.ascontiguousarray(both[:, 1])

    @cached_property
    def max_node_cells(self) -> int:
        return int(np.diff(self.ns_ptr).max()) if self.num_points else 0

    def subset(self, cells: np.ndarray) -> tuple[MeshArrays, np.ndarray]:
        """The internal cells ``cells`` (ascending) as arrays of their own, their nodes
        renumbered: ``(arrays, node_ids)`` with ``node_ids[local] = global`` (ascending, so
        local order is global order). A partitioned run gives each part one of these."""
        cells = np.asarray(cells, dtype=np.int64)
        sizes = np.diff(self.cptr)[cells]
        starts = self.cptr[cells]
        pos = np.repeat(starts - np.cumsum(np.r_[0, sizes[:-1]]), sizes) + np.arange(sizes.sum())
        glob = self.cnodes[pos]
        node_ids = np.unique(glob)
        cnodes = np.searchsorted(node_ids, glob).astype(np.int64)
        cptr = np.zeros(len(cells) + 1, dtype=np.int64)
        np.cumsum(sizes, out=cptr[1:])
        ctype = self.ctype[cells]
        ranges = {}
        for t in np.unique(ctype):
            where = np.flatnonzero(ctype == t)
            ranges[int(t)] = (int(where[0]), int(where[-1]) + 1)
        poly = self.poly
        if POLY_TYPE in self.type_ranges:
            c0, c1 = self.type_ranges[POLY_TYPE]
            keep = np.zeros(c1 - c0, dtype=bool)
            keep[cells[(cells >= c0) & (cells < c1)] - c0] = True
            poly = poly.subset(keep)
            poly = PolyCells(poly.node_ptr, np.searchsorted(node_ids, poly.nodes), poly.global_ids,
                             poly.tables, poly.rejected)  # fmt: skip
        polygons = self.polygons
        if polygons is not None:  # a polygon run's cells are all polygons, from cell 0
            polygons = polygons.take(cells, node_ids)
        ns_ptr, ns_slot = _csr(cnodes, len(node_ids))
        slot_cell = np.repeat(np.arange(len(cells), dtype=np.int64), sizes)
        F = self.frames
        if len(F.forward):  # each cell keeps its target (its map is about its own first node)
            F = Frames(
                np.ascontiguousarray(F.forward[cells]), np.ascontiguousarray(F.inverse[cells])
            )
        sub = MeshArrays(len(node_ids), cptr, cnodes, ctype, slot_cell, ns_ptr, ns_slot, ranges,
                         self.global_ids[cells], poly, F, polygons)  # fmt: skip
        return sub, node_ids

    def cells_touching(self, nodes: np.ndarray) -> np.ndarray:
        """Mask ``(C,)`` of cells with at least one node in ``nodes (P,) bool``."""
        if not len(self.cnodes):
            return np.zeros(0, dtype=bool)
        return np.logical_or.reduceat(nodes[self.cnodes], self.cptr[:-1])


def mesh_arrays(mesh: Mesh, poly: PolyCells | None = None) -> MeshArrays:
    """Flatten the cells of ``mesh`` the kernels evaluate: the table types (``TYPE_NAMES``),
    then the general polyhedra (``POLY_TYPE``; ``poly``: their tables when already built,
    e.g. a ``PolyCells.subset``)."""
    per_type, general = cells_by_type(mesh, want_general=poly is None)
    if poly is None:
        poly = poly_cells(general, mesh.points)
    blocks, types, gids, sizes, ranges = [], [], [], [], {}
    c = 0
    for t in sorted(per_type):
        ids = np.concatenate(per_type[t][1])
        order = np.argsort(ids, kind="stable")  # collapsed cells join in mesh order
        cells = np.concatenate(per_type[t][0])[order]
        ranges[t] = (c, c + len(cells))
        c += len(cells)
        blocks.append(cells.ravel())
        gids.append(ids[order])
        sizes.append(np.full(len(cells), cell_size(t), dtype=np.int64))
    if poly.num_cells:
        ranges[POLY_TYPE] = (c, c + poly.num_cells)
        c += poly.num_cells
        blocks.append(poly.nodes)
        gids.append(poly.global_ids)
        sizes.append(np.diff(poly.node_ptr))
    for t, (lo, hi) in ranges.items():
        types.append(np.full(hi - lo, t, dtype=np.int64))
    sizes = np.concatenate(sizes) if sizes else _EMPTY
    cptr = np.zeros(c + 1, dtype=np.int64)
    np.cumsum(sizes, out=cptr[1:])
    cnodes = np.concatenate(blocks).astype(np.int64) if blocks else _EMPTY
    ctype = np.concatenate(types) if types else _EMPTY
    slot_cell = np.repeat(np.arange(c, dtype=np.int64), sizes)
    ns_ptr, ns_slot = _csr(cnodes, mesh.num_points)
    return MeshArrays(
        mesh.num_points,
        cptr,
        np.ascontiguousarray(cnodes),
        ctype,
        slot_cell,
        ns_ptr,
        ns_slot,
        ranges,
        np.concatenate(gids) if gids else _EMPTY,
        poly,
    )


def kernel_arrays(mesh: Mesh, surface_only: bool = False) -> MeshArrays:
    """The arrays a run or a quality report works on: the volume cells' (:func:`mesh_arrays`),
    or for a mesh without any but with polygons, or with ``surface_only``, its polygon run's
    (:func:`polygon_arrays`)."""
    if surface_only:
        if not polygon_blocks(mesh):
            raise InputError(
                "surface_only: the mesh has no triangle, quad or polygon cells to smooth"
                f" (it has {', '.join(mesh.cell_types) or 'no cells'})"
            )
        return polygon_arrays(mesh, polygon_cells(mesh))
    A = mesh_arrays(mesh)
    if A.num_cells == 0 and not len(A.poly.rejected) and polygon_blocks(mesh):
        return polygon_arrays(mesh, polygon_cells(mesh))
    return A


def polygon_arrays(mesh: Mesh, polygons: PolygonCells) -> MeshArrays:
    """The arrays of a polygon run (docs/spec.md §4.12): the polygons ``polygons``
    (``mesh.polygonal.polygon_cells``) as the only cells, type ``POLYGON_TYPE``."""
    C = polygons.num_cells
    cnodes = np.ascontiguousarray(polygons.nodes, dtype=np.int64)
    ns_ptr, ns_slot = _csr(cnodes, mesh.num_points)
    empty = poly_cells([], mesh.points)
    return MeshArrays(
        mesh.num_points,
        polygons.node_ptr,
        cnodes,
        np.full(C, POLYGON_TYPE, dtype=np.int64),
        np.repeat(np.arange(C, dtype=np.int64), polygons.sizes),
        ns_ptr,
        ns_slot,
        {POLYGON_TYPE: (0, C)} if C else {},
        polygons.global_ids,
        empty,
        polygons=polygons,
    )


def cells_by_type(mesh: Mesh, want_general: bool = True) -> tuple[dict, list]:
    """``({type index: (node lists, global ids)}, general polyhedra)``: the table-type cells,
    collapsed cells and polyhedra that are table types under the type they really are; the
    other polyhedra as ``[(node lists (M, k), faces, global ids)]`` per block (not gathered
    unless ``want_general``: a caller with their tables built already skips the copy)."""
    offsets = mesh.block_offsets()
    per_type: dict[int, tuple[list[np.ndarray], list[np.ndarray]]] = {}
    general = []

    def add(name: str, cells: np.ndarray, ids: np.ndarray) -> None:
        acc = per_type.setdefault(TYPE_NAMES.index(name), ([], []))
        acc[0].append(cells)
        acc[1].append(ids)

    for i, b in enumerate(mesh.blocks):
        if not len(b) or (b.type not in CELL_TYPES and b.faces is None):
            continue
        ids = np.arange(offsets[i], offsets[i + 1], dtype=np.int64)
        if b.type not in CELL_TYPES:  # a polyhedron block: its cells that are table types
            taken = np.zeros(len(b), dtype=bool)
            for name, (rows, cells) in split_polyhedra(mesh.points, b.cells, b.faces).items():
                add(name, cells, ids[rows])
                taken[rows] = True
            rest = np.flatnonzero(~taken)
            if len(rest) and want_general:
                general.append((b.cells[rest], b.faces.take(rest), ids[rest]))
            continue
        keep, found = split_collapsed(b.type, b.cells)
        if keep.any():
            add(b.type, b.cells[keep], ids[keep])
        for name, (rows, cells) in found.items():
            add(name, cells, ids[rows])
    return per_type, general


def cell_size(t: int) -> int:
    """Number of real nodes of table type index ``t``."""
    return CELL_TYPES[TYPE_NAMES[t]].num_nodes
