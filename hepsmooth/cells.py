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
from functools import cache, cached_property

import numpy as np

from .elements import (
    Decomposition,
    face_table,
    lateral_faces,
    make_decomposition,
    pyramid_decomposition,
)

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


# --- decompositions for mesh smoothing and mesh quality (SPEC §1.4, §4) -------------------

#: Cell types the mesh smoother and ``cell_quality`` handle, in kernel table order.
SMOOTH_TYPES: tuple[str, ...] = ("tetra", "pyramid", "wedge", "hexahedron", "heptahedron")


@cache
def cell_edges(name: str) -> np.ndarray:
    """The distinct edges of a cell type, ``(E, 2)`` int64 local node pairs ``(i < j)``.

    Taken from the face cycles: tetra 6, pyramid 8, wedge 9, hexahedron 12,
    heptahedron 12 edges. Used for the mean edge length of GETMe's scaling step
    and for the smart Laplacian's neighbours.
    """
    pairs = set()
    for f in CELL_TYPES[name].faces:
        for a, b in zip(f, f[1:] + f[:1], strict=True):
            pairs.add((min(a, b), max(a, b)))
    edges = np.array(sorted(pairs), dtype=np.int64)
    edges.setflags(write=False)
    return edges


def _centroid_decomposition(cell: CellType) -> Decomposition:
    """Face-centroid + cell-centroid tets of a cell with polygonal faces (SPEC §1.4).

    Virtual nodes: the centroid ``f`` of every face with more than three nodes (in
    face order), then the cell's vertex centroid ``g`` (last). A face with centroid
    ``f`` gives one tet per edge, ``(p_{i+1}, p_i, f, g)``; a triangle gives the
    single tet ``(its nodes reversed, g)``. Faces are outward, so walking them
    backwards is counter-clockwise seen from inside and every tet of a positively
    oriented convex cell is positive. Hexahedron: 6 × 4 = 24 tets; wedge:
    3 × 4 + 2 = 14.
    """
    k = cell.num_nodes
    polygons = [f for f in cell.faces if len(f) > 3]
    virtual = [list(f) for f in polygons] + [list(range(k))]
    g = k + len(polygons)
    tets = []
    for f in cell.faces:
        if len(f) == 3:
            tets.append((f[0], f[2], f[1], g))
            continue
        fc = k + polygons.index(f)
        for a, b in zip(f, f[1:] + f[:1], strict=True):
            tets.append((b, a, fc, g))
    return make_decomposition(k, virtual, np.array(tets), max_virtual=len(virtual))


@cache
def cell_decomposition(name: str) -> Decomposition:
    """The regularizing decomposition of a cell type into tets (SPEC §1.4, §4).

    ``tetra``: itself (classic GETMe). ``pyramid``, ``heptahedron``: BDAMe
    (:func:`hepsmooth.elements.pyramid_decomposition`, virtual node = base
    centroid). ``wedge``, ``hexahedron``: face centroids + cell centroid
    (:func:`_centroid_decomposition`). Node ``k + v`` of the tets is virtual node
    ``v``; every decomposition's virtual nodes are centroids of real nodes only.
    """
    cell = CELL_TYPES[name]
    if cell.pyramid_base is not None:
        return pyramid_decomposition(cell.pyramid_base)
    return _centroid_decomposition(cell)


#: Height / triangle edge of the best-shaped wedge (right prism over an equilateral
#: triangle) under its decomposition: the maximiser of the mean ratio (see ``Q_MAX``).
WEDGE_BEST_HEIGHT = 0.8148399311985062

#: The mean ratio of the best-shaped cell of each type under its decomposition
#: (:func:`cell_decomposition`; SPEC §4): normalized quality is ``q / Q_MAX[type]``.
#: Computed once, numerically: BFGS over all node coordinates (scipy, gradient
#: tolerance 1e-12) from the regular shape and five random perturbations of it
#: found no better cell than the symmetric ones below, whose one free parameter
#: was then refined with ``scipy.optimize.minimize_scalar`` (``tests/test_meshsmooth.py``
#: recomputes all of it).
#:
#: * tetra: the regular tetrahedron, 1.
#: * pyramid: the square pyramid with all eight edges equal (height = base
#:   circumradius).
#: * wedge: the right prism over an equilateral triangle with height
#:   ``WEDGE_BEST_HEIGHT`` × edge (the two end tets (triangle, centroid) are flat,
#:   hence the low value).
#: * hexahedron: the cube, 0.8 exactly.
#: * heptahedron: the regular hexagonal pyramid with height ≈ 0.9129 × base
#:   circumradius (SPEC §2.3's 0.8618 at 0.913; the optimum is √(5/6) to 1e-9).
Q_MAX: dict[str, float] = {
    "tetra": 1.0,
    "pyramid": 0.839947366596582,
    "wedge": 0.6884567008362525,
    "hexahedron": 0.8,
    "heptahedron": 0.8617738760127535,
}


def best_cell(name: str, edge: float = 1.0) -> np.ndarray:
    """The best-shaped cell of a type (quality ``Q_MAX[name]``), ``(k, 3)``, positive.

    Sizes: tetra, pyramid, wedge and hexahedron have edge ``edge`` (the wedge's
    triangle edge); the heptahedron has base circumradius ``edge``.
    """
    from .elements import regular_pyramid, regular_tetrahedron

    if name == "tetra":
        return regular_tetrahedron() * edge
    if name == "pyramid":
        r = edge / np.sqrt(2.0)
        return regular_pyramid(4, circumradius=r, height=r)
    if name == "heptahedron":
        return regular_pyramid(6, circumradius=edge, height=np.sqrt(5.0 / 6.0) * edge)
    if name == "wedge":
        t = 2.0 * np.pi * np.arange(3) / 3.0
        tri = np.column_stack([np.cos(t), np.sin(t), np.zeros(3)]) * (edge / np.sqrt(3.0))
        top = tri + np.array([0.0, 0.0, WEDGE_BEST_HEIGHT * edge])
        return np.vstack([tri, top])
    if name == "hexahedron":
        # VTK order: bottom 0-3 counter-clockwise seen from the top 4-7.
        bits = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
        return np.vstack([np.column_stack([bits, np.full(4, z)]) for z in (0.0, 1.0)]) * edge
    raise ValueError(f"no decomposition for cell type {name!r}; known: {SMOOTH_TYPES}")
