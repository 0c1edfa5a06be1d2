"""Face lists of polyhedra in CSR form.

A polyhedron cell is a list of faces, each a cycle of point ids (VTK's face
stream, meshio's ``polyhedronN`` cells). :class:`PolyFaces` stores ``M`` of them
as three flat arrays so that reading, writing and geometry stay vectorised.
Which of them are table types (heptahedra among them) is for the one recogniser,
:mod:`hepsmooth.mesh.polytypes`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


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
        """Sorted distinct point ids of every cell as CSR ``(offsets (M+1,), ids)``.

        One combined int64 key per slot (``cell * P + node``) sorted in place: several
        times faster than ``lexsort`` over two columns or ``np.unique`` on the 10⁷ slots of
        an OpenFOAM case of 10⁶ cells."""
        P = np.int64(int(self.nodes.max()) + 1 if len(self.nodes) else 1)
        key = np.repeat(self.face_cells(), self.face_sizes()) * P + self.nodes
        key.sort()
        keep = np.ones(len(key), dtype=bool)
        keep[1:] = key[1:] != key[:-1]
        key = key[keep]
        cell = key // P
        counts = np.bincount(cell, minlength=self.num_cells)
        return offsets_from_sizes(counts), key - cell * P

    def equals(self, other: PolyFaces) -> bool:
        """Same cells, faces and node cycles (exactly, order included)."""
        return (
            np.array_equal(self.cell_offsets, other.cell_offsets)
            and np.array_equal(self.face_offsets, other.face_offsets)
            and np.array_equal(self.nodes, other.nodes)
        )
