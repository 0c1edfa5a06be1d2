"""VTK cell type ids <-> hepsmooth block type names (the volume types' ids are in the table).

The volume cell types carry their VTK id in :data:`hepsmooth.elements.cells.CELL_TYPES`;
every other VTK cell (surface, edge and quadratic cells) passes through a file by name,
with meshio's names.
"""

from __future__ import annotations

from functools import cache

from ..elements.cells import CELL_TYPES, VTK_POLYHEDRON, is_polyhedron
from .errors import MeshFileError

#: Fixed-node VTK cell type id -> name (the heptahedron is a polyhedron, not listed).
VTK_TO_NAME: dict[int, str] = {
    t.vtk_id: t.name for t in CELL_TYPES.values() if t.vtk_id != VTK_POLYHEDRON
}

# Common non-volume VTK cells, so surface/edge cells of a mixed file pass through
# by name even if meshio's private table moves. Names are meshio's.
_OTHER_VTK_TYPES: dict[int, str] = {
    1: "vertex",
    3: "line",
    5: "triangle",
    7: "polygon",
    8: "pixel",
    9: "quad",
    11: "voxel",
    21: "line3",
    22: "triangle6",
    23: "quad8",
    24: "tetra10",
    25: "hexahedron20",
    26: "wedge15",
    27: "pyramid13",
    28: "quad9",
    29: "hexahedron27",
}


@cache
def _other_vtk_types() -> dict[int, str]:
    """VTK id -> meshio name for non-volume cells (meshio's full table when available)."""
    table = dict(_OTHER_VTK_TYPES)
    try:  # meshio's table is private; it only widens the set of names we know.
        from meshio._vtk_common import vtk_to_meshio_type
    except ImportError:  # pragma: no cover - depends on the meshio version
        return table
    for k, v in vtk_to_meshio_type.items():
        if k not in (0, VTK_POLYHEDRON) and v not in CELL_TYPES:
            table.setdefault(int(k), v)
    return table


def name_of_vtk_id(vtk_id: int) -> str:
    """Block type name for a fixed-node VTK cell type id (not 42: polyhedra have faces)."""
    if vtk_id in VTK_TO_NAME:
        return VTK_TO_NAME[vtk_id]
    # Unknown ids keep a name that maps back to the same id on write.
    return _other_vtk_types().get(int(vtk_id), f"vtk{int(vtk_id)}")


def vtk_id_of(name: str) -> int:
    """VTK cell type id of a block type name (raises :class:`MeshFileError`, a
    ``ValueError``, if unknown: a VTK file cannot hold such cells)."""
    if name in CELL_TYPES:
        return CELL_TYPES[name].vtk_id
    if is_polyhedron(name):
        return VTK_POLYHEDRON
    for k, v in _other_vtk_types().items():
        if v == name:
            return k
    if name.startswith("vtk") and name[3:].isdigit():
        return int(name[3:])
    raise MeshFileError(f"cell type {name!r} has no VTK cell type id")


__all__ = ["VTK_TO_NAME", "name_of_vtk_id", "vtk_id_of"]
