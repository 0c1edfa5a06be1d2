"""Table of the volume cell types hepsmooth understands (SPEC §4).

Tables only: no numba, no I/O. Node orders are VTK's (and meshio's, which uses
the same). Every face is a tuple of local node indices ordered so that, for a
positively oriented cell, its right-hand normal points *out of* the cell.

The pyramid family (``tetra`` n = 3, ``pyramid`` n = 4, ``heptahedron`` n = 6)
takes its faces from :mod:`hepsmooth.elements`: the base reversed (VTK writes a
square pyramid's base as ``(0, 3, 2, 1)``, the heptahedron's as
``(0, 5, 4, 3, 2, 1)``), then the lateral triangles ``(b_{k+1}, b_{k+2}, a)``.
The heptahedron has no VTK cell type of its own; it is stored as a
``VTK_POLYHEDRON`` (42) whose face stream is :attr:`CellType.faces`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .elements import face_table, lateral_faces

#: VTK's cell type id for general polyhedra (face-stream cells).
VTK_POLYHEDRON = 42

#: meshio block type prefix for polyhedra (``"polyhedron7"`` = 7 nodes).
POLYHEDRON_PREFIX = "polyhedron"


@dataclass(frozen=True)
class CellType:
    """One volume cell type.

    ``faces``: local node tuples, outward for a positively oriented cell.
    ``pyramid_base``: ``n`` for members of the n-gonal pyramid family (node
    order ``b_0 .. b_{n-1}, a``), ``None`` otherwise.
    """

    name: str
    num_nodes: int
    vtk_id: int
    faces: tuple[tuple[int, ...], ...]
    pyramid_base: int | None = None

    @cached_property
    def face_groups(self) -> dict[int, np.ndarray]:
        """Faces grouped by size: ``{s: (F_s, s) int64}`` (read-only), for vectorised gathers."""
        groups: dict[int, list[tuple[int, ...]]] = {}
        for f in self.faces:
            groups.setdefault(len(f), []).append(f)
        out = {}
        for s, fs in sorted(groups.items()):
            a = np.array(fs, dtype=np.int64)
            a.setflags(write=False)
            out[s] = a
        return out

    @cached_property
    def face_stream(self) -> tuple[np.ndarray, np.ndarray]:
        """All faces flattened: ``(nodes (S,) int64, sizes (F,) int64)`` (a VTK face stream)."""
        nodes = np.array([i for f in self.faces for i in f], dtype=np.int64)
        sizes = np.array([len(f) for f in self.faces], dtype=np.int64)
        nodes.setflags(write=False)
        sizes.setflags(write=False)
        return nodes, sizes


def _pyramid_faces(n: int) -> tuple[tuple[int, ...], ...]:
    """Outward faces of an n-gonal pyramid: reversed base first, then lateral faces."""
    nodes, sizes = face_table(n)
    base = nodes[n, : sizes[n]]
    # face_table's base (b_0 .. b_{n-1}) is counter-clockwise seen from the apex,
    # i.e. its normal points inward; keep b_0 first and walk the other way.
    outward_base = (int(base[0]), *(int(i) for i in base[:0:-1]))
    lateral = tuple(tuple(int(i) for i in f) for f in lateral_faces(n))
    return (outward_base, *lateral)


def _pyramid(name: str, n: int, vtk_id: int) -> CellType:
    return CellType(name, n + 1, vtk_id, _pyramid_faces(n), pyramid_base=n)


#: The volume cell types, by name.
CELL_TYPES: dict[str, CellType] = {
    t.name: t
    for t in (
        _pyramid("tetra", 3, 10),
        _pyramid("pyramid", 4, 14),
        # Positive wedge (VTK's parametric cell, positive vtkMeshQuality volume):
        # (0, 1, 2) is counter-clockwise seen from (3, 4, 5). Faces as vtkWedge::GetFace.
        CellType(
            "wedge",
            6,
            13,
            ((0, 2, 1), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)),
        ),
        CellType(
            "hexahedron",
            8,
            12,
            (
                (0, 4, 7, 3),
                (1, 2, 6, 5),
                (0, 1, 5, 4),
                (3, 7, 6, 2),
                (0, 3, 2, 1),
                (4, 5, 6, 7),
            ),
        ),
        _pyramid("heptahedron", 6, VTK_POLYHEDRON),
    )
}

#: Fixed-node VTK cell type id -> name (the heptahedron is a polyhedron, not listed).
VTK_TO_NAME: dict[int, str] = {t.vtk_id: t.name for t in CELL_TYPES.values() if t.vtk_id != 42}

# Common non-volume VTK cells, so surface/edge cells of a mixed file pass through
# by name even if meshio's private table moves. Names are meshio's.
_OTHER_VTK_TYPES: dict[int, str] = {
    1: "vertex",
    3: "line",
    5: "triangle",
    7: "polygon",
    8: "pixel",
    9: "quad",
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


def is_polyhedron(name: str) -> bool:
    """True for passthrough polyhedron block types ``"polyhedron<k>"``."""
    return name.startswith(POLYHEDRON_PREFIX)


def polyhedron_name(num_nodes: int) -> str:
    """meshio's block type for polyhedra with ``num_nodes`` distinct nodes."""
    return f"{POLYHEDRON_PREFIX}{num_nodes}"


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
    """VTK cell type id of a block type name (raises ``ValueError`` if unknown)."""
    if name in CELL_TYPES:
        return CELL_TYPES[name].vtk_id
    if is_polyhedron(name):
        return VTK_POLYHEDRON
    for k, v in _other_vtk_types().items():
        if v == name:
            return k
    if name.startswith("vtk") and name[3:].isdigit():
        return int(name[3:])
    raise ValueError(f"cell type {name!r} has no VTK cell type id")


def is_volume(name: str) -> bool:
    """True for 3D cells whose faces hepsmooth knows (the table, and polyhedra)."""
    return name in CELL_TYPES or is_polyhedron(name)
