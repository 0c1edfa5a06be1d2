"""The face table of a volume mesh: each distinct face once, with its owner and neighbour.

What finite-volume codes store (OpenFOAM's ``faces``/``owner``/``neighbour``) and what
their quality checks walk (docs/spec.md §9.1). Built from :meth:`Mesh.faces` with NumPy
only: faces are matched by their sorted node sets, size by size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Mesh
from .polyfaces import offsets_from_sizes, ragged_take
from .topology import unique_rows_count


@dataclass(frozen=True, eq=False)
class FaceTable:
    """Every distinct face of a mesh's volume cells once, in OpenFOAM's order.

    Face ``f`` is the node cycle ``nodes[offsets[f]:offsets[f+1]]`` (point ids), oriented
    outward from ``owner[f]``. Internal faces (``neighbour[f] >= 0``) come first, sorted
    by ``(owner, neighbour)`` with ``owner < neighbour`` (OpenFOAM's upper-triangular
    order); boundary faces (``neighbour[f] == -1``) follow, sorted by owner. Cells are
    global cell indices of the mesh (its block order).

    Shapes: ``offsets (F+1,)``, ``nodes (S,)``, ``owner (F,)``, ``neighbour (F,)``, int64.
    """

    offsets: np.ndarray
    nodes: np.ndarray
    owner: np.ndarray
    neighbour: np.ndarray

    @property
    def num_faces(self) -> int:
        return len(self.owner)

    @property
    def num_internal(self) -> int:
        """Internal faces: they are ``0 .. num_internal - 1``."""
        return int(np.count_nonzero(self.neighbour >= 0))

    def sizes(self) -> np.ndarray:
        """Nodes per face, ``(F,)``."""
        return np.diff(self.offsets)

    def face(self, f: int) -> np.ndarray:
        """The node cycle of face ``f``."""
        return self.nodes[self.offsets[f] : self.offsets[f + 1]]


def face_table(mesh: Mesh) -> FaceTable:
    """The :class:`FaceTable` of the volume cells of ``mesh``.

    A face held by two cells is internal; its cycle is the owner's (the lower cell
    index), outward from it. A face held once is a boundary face.

    Raises
    ------
    ValueError
        A face is held by more than two cells (the mesh is not a manifold there).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.mesh.facetable import face_table
    >>> t = face_table(hs.honeycomb(2, 1, 1))
    >>> t.num_faces, t.num_internal
    (49, 25)
    """
    cycles, owners, neighbours = [], [], []
    for nodes, cell in mesh.faces().values():
        _, inverse, counts = unique_rows_count(np.sort(nodes, axis=1))
        if (counts > 2).any():
            g = int(np.flatnonzero(counts > 2)[0])
            where = np.flatnonzero(inverse == g)
            raise ValueError(
                f"a face with nodes {sorted(nodes[where[0]].tolist())} is held by "
                f"{len(where)} cells ({cell[where].tolist()}); a face belongs to at most two"
            )
        # Order the occurrences by (face group, cell): the first of a group is its owner.
        order = np.lexsort((cell, inverse))
        first = np.ones(len(order), dtype=bool)
        first[1:] = inverse[order[1:]] != inverse[order[:-1]]
        lead = order[first]
        nb = np.full(len(lead), -1, dtype=np.int64)
        pair = np.flatnonzero(counts[inverse[lead]] == 2)
        nb[pair] = cell[order[np.flatnonzero(first)[pair] + 1]]
        cycles.append(nodes[lead])
        owners.append(cell[lead])
        neighbours.append(nb)
    if not cycles:
        z = np.zeros(0, dtype=np.int64)
        return FaceTable(np.zeros(1, dtype=np.int64), z, z, z)
    owner = np.concatenate(owners)
    neighbour = np.concatenate(neighbours)
    sizes = np.concatenate([np.full(len(c), c.shape[1], dtype=np.int64) for c in cycles])
    flat = np.concatenate([c.ravel() for c in cycles])
    start = offsets_from_sizes(sizes)
    boundary = neighbour < 0
    # Internal faces by (owner, neighbour), then boundary faces by owner (ties: input order).
    key = np.where(boundary, np.iinfo(np.int64).max, neighbour)
    order = np.lexsort((np.arange(len(owner)), key, owner, boundary))
    offsets, nodes = ragged_take(start, flat, order)
    return FaceTable(offsets, nodes, owner[order], neighbour[order])


__all__ = ["FaceTable", "face_table"]
