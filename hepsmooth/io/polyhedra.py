"""Polyhedra read from a file, split into heptahedron and passthrough blocks (VTK and meshio).

Both readers that meet polyhedra (VTK's face streams, meshio's ``polyhedronN``
cells) hand them to :func:`polyhedron_blocks`, so there is one splitter; which polyhedra
are heptahedra the one recogniser says (:func:`hepsmooth.mesh.polytypes.recognise_polyhedra`).
"""

from __future__ import annotations

import numpy as np

from ..elements.cells import TYPE_NAMES, polyhedron_name
from ..mesh.model import CellBlock
from ..mesh.polyfaces import PolyFaces
from ..mesh.polytypes import recognise_polyhedra
from ..mesh.topology import runs

#: The table types a reader makes blocks of their own of (canonical node order, positively
#: oriented). The other polyhedral type, the pentagonal pyramid, and table types written as
#: polyhedra pass through as ``polyhedron<k>`` blocks with their faces; the kernels' arrays
#: recognise them (:func:`~hepsmooth.mesh.polytypes.split_polyhedra`).
READ_AS_TYPES = ("heptahedron",)


def polyhedron_blocks(
    points: np.ndarray,
    faces: PolyFaces,
    node_offsets: np.ndarray | None = None,
    node_ids: np.ndarray | None = None,
) -> list[tuple[int, int, CellBlock]]:
    """Split ``M`` polyhedra into runs: ``[(start, stop, block), ...]`` in cell order.

    Hexagonal pyramids become canonical ``"heptahedron"`` cells (:data:`READ_AS_TYPES`);
    the others ``"polyhedron<k>"`` cells with their faces. ``node_offsets``/``node_ids``: each
    cell's point ids as CSR (VTK's connectivity, kept as given); default: the
    sorted distinct ids of its faces (what meshio's writers store).
    """
    if node_offsets is None or node_ids is None:
        node_offsets, node_ids = faces.unique_nodes()
    sizes = np.diff(node_offsets)
    keys = sizes.copy()  # k: a passthrough polyhedron with k nodes; -1 - t: table type t
    found = recognise_polyhedra(points, faces, READ_AS_TYPES)
    table_nodes = {}
    for name, (rows, nodes) in found.items():
        keys[rows] = -1 - TYPE_NAMES.index(name)
        table_nodes[name] = np.zeros((faces.num_cells, nodes.shape[1]), dtype=np.int64)
        table_nodes[name][rows] = nodes
    out = []
    for start, stop in runs(keys):
        if keys[start] < 0:
            name = TYPE_NAMES[-1 - int(keys[start])]
            block = CellBlock(name, table_nodes[name][start:stop])
        else:
            k = int(sizes[start])
            cells = node_ids[node_offsets[start] : node_offsets[stop]].reshape(-1, k)
            block = CellBlock(polyhedron_name(k), cells, faces.slice(start, stop))
        out.append((start, stop, block))
    return out
