"""VTK cell type ids <-> hepsmooth block type names.

The table types have their VTK ids here (:data:`VTK_IDS`); the polyhedral ones
(:attr:`CellType.polyhedral <hepsmooth.elements.cells.CellType.polyhedral>`) are stored
as :data:`VTK_POLYHEDRON` cells. Every other VTK cell (surface, edge and quadratic cells)
passes through a file by name, with meshio's names.
"""

from __future__ import annotations

from functools import cache

from ..elements.cells import CELL_TYPES, is_polyhedron
from .errors import MeshFileError

#: VTK's cell type id for general polyhedra (``VTK_POLYHEDRON``: cells given by a face
#: stream), which hold the polyhedral table types and the passthrough polyhedra.
VTK_POLYHEDRON = 42

#: VTK cell type id of every table type with a fixed-node VTK cell (the others are
#: :attr:`~hepsmooth.elements.cells.CellType.polyhedral`). Node orders are VTK's.
VTK_IDS: dict[str, int] = {
    "tetra": 10,  # VTK_TETRA
    "pyramid": 14,  # VTK_PYRAMID
    "wedge": 13,  # VTK_WEDGE
    "hexahedron": 12,  # VTK_HEXAHEDRON
    "penta_prism": 15,  # VTK_PENTAGONAL_PRISM
    "hexa_prism": 16,  # VTK_HEXAGONAL_PRISM
}
assert set(VTK_IDS) == {n for n, t in CELL_TYPES.items() if not t.polyhedral}, (
    "every table type is either polyhedral or has a VTK id here"
)

#: Fixed-node VTK cell type id -> name (the polyhedral types are not listed).
VTK_TO_NAME: dict[int, str] = {i: name for name, i in VTK_IDS.items()}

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
    """Block type name for a fixed-node VTK cell type id (not :data:`VTK_POLYHEDRON`:
    polyhedra have faces)."""
    if vtk_id in VTK_TO_NAME:
        return VTK_TO_NAME[vtk_id]
    # Unknown ids keep a name that maps back to the same id on write.
    return _other_vtk_types().get(int(vtk_id), f"vtk{int(vtk_id)}")


def vtk_id_of(name: str) -> int:
    """VTK cell type id of a block type name (raises :class:`MeshFileError`, a
    ``ValueError``, if unknown: a VTK file cannot hold such cells)."""
    if name in VTK_IDS:
        return VTK_IDS[name]
    if is_polyhedron(name) or (name in CELL_TYPES and CELL_TYPES[name].polyhedral):
        return VTK_POLYHEDRON
    for k, v in _other_vtk_types().items():
        if v == name:
            return k
    if name.startswith("vtk") and name[3:].isdigit():
        return int(name[3:])
    raise MeshFileError(f"cell type {name!r} has no VTK cell type id")


__all__ = ["VTK_IDS", "VTK_POLYHEDRON", "VTK_TO_NAME", "name_of_vtk_id", "vtk_id_of"]
