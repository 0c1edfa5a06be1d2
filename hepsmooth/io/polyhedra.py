"""Polyhedra read from a file, split into heptahedron and passthrough blocks (VTK and meshio).

Both readers that meet polyhedra (VTK's face streams, meshio's ``polyhedronN``
cells) hand them to :func:`polyhedron_blocks`, so there is one splitter.
"""

from __future__ import annotations

import numpy as np

from ..elements.cells import polyhedron_name
from ..mesh.model import HEPTAHEDRON, CellBlock
from ..mesh.polyfaces import PolyFaces, canonical_heptahedra
from ..mesh.topology import runs


def polyhedron_blocks(
    points: np.ndarray,
    faces: PolyFaces,
    node_offsets: np.ndarray | None = None,
    node_ids: np.ndarray | None = None,
) -> list[tuple[int, int, CellBlock]]:
    """Split ``M`` polyhedra into runs: ``[(start, stop, block), ...]`` in cell order.

    Hexagonal pyramids become canonical ``"heptahedron"`` cells; the others
    ``"polyhedron<k>"`` cells with their faces. ``node_offsets``/``node_ids``: each
    cell's point ids as CSR (VTK's connectivity, kept as given); default: the
    sorted distinct ids of its faces (what meshio's writers store).
    """
    if node_offsets is None or node_ids is None:
        node_offsets, node_ids = faces.unique_nodes()
    is_hep, hep_nodes = canonical_heptahedra(points, faces)
    sizes = np.diff(node_offsets)
    keys = np.where(is_hep, -1, sizes)  # -1: heptahedron; else: a passthrough with k nodes
    out = []
    for start, stop in runs(keys):
        if keys[start] == -1:
            block = CellBlock(HEPTAHEDRON, hep_nodes[start:stop])
        else:
            k = int(sizes[start])
            cells = node_ids[node_offsets[start] : node_offsets[stop]].reshape(-1, k)
            block = CellBlock(polyhedron_name(k), cells, faces.slice(start, stop))
        out.append((start, stop, block))
    return out
