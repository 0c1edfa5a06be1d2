"""The table of volume cell types: one :class:`CellType` entry per type (docs/spec.md §4, §7).

Tables only: no numba, no I/O. Everything hepsmooth knows about a cell type is in
its entry or derived from it: node count, outward faces, edges, corners, the
regularizing decomposition into tets, the best-shaped cell and its mean ratio (the
quality normalisation), whether files hold it as a polyhedron. The mesh kernels, the
mesh arrays, the readers and writers and the NumPy reference all read this table, so a
new cell type is one new entry (``docs/adding-a-cell-type.md``). File formats' own
names and ids for the types (VTK's cell type ids) are in :mod:`hepsmooth.io`.

Node orders are VTK's (and meshio's, which uses the same). Every face is a tuple
of local node indices ordered so that, for a positively oriented cell, its
right-hand normal points *out of* the cell.

The pyramid family (``tetra`` n = 3, ``pyramid`` n = 4, ``penta_pyramid`` n = 5,
``heptahedron`` n = 6) takes its faces from :mod:`hepsmooth.elements.pyramids`: the base
reversed (VTK writes a square pyramid's base as ``(0, 3, 2, 1)``, the heptahedron's as
``(0, 5, 4, 3, 2, 1)``), then the lateral triangles ``(b_{k+1}, b_{k+2}, a)``.
The heptahedron and the pentagonal pyramid have no fixed-node cell type in VTK (or any
other format); they are :attr:`CellType.polyhedral`: files store them as polyhedra
whose face stream is :attr:`CellType.faces`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .pyramids import (
    Decomposition,
    face_table,
    lateral_faces,
    make_decomposition,
    pyramid_corners,
    pyramid_decomposition,
    regular_pyramid,
    regular_tetrahedron,
)

#: meshio block type prefix for polyhedra (``"polyhedron7"`` = 7 nodes).
POLYHEDRON_PREFIX = "polyhedron"


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class CellType:
    """One volume cell type: the declared facts; the rest is derived from them.

    ``faces``: local node tuples, outward for a positively oriented cell.
    ``mirror_order``: for types outside the pyramid family, the node permutation that
    reverses a cell's orientation (see :attr:`mirror`).
    ``q_max``: the mean ratio of the best-shaped cell under :attr:`decomposition`
    (normalized quality is ``q / q_max``). ``best(edge)``: that cell, ``(k, 3)``,
    positively oriented. ``pyramid_base``: ``n`` for members of the n-gonal pyramid
    family (node order ``b_0 .. b_{n-1}, a``; BDAMe decomposition), ``None`` for
    the others (face-centroid + cell-centroid decomposition). ``regular(edge)``: the
    cell whose corners the corner quality measures against (:attr:`corner_targets`),
    all edges ``edge`` long; ``None``: ``best``. ``polyhedral``: no file format has a
    fixed-node cell for the type, so files store it as a polyhedron (its face stream,
    :attr:`face_stream`). ``plural``: the type's name in prose (:func:`describe`).
    """

    name: str
    num_nodes: int
    faces: tuple[tuple[int, ...], ...]
    q_max: float
    best: Callable[[float], np.ndarray]
    pyramid_base: int | None = None
    mirror_order: tuple[int, ...] | None = None
    regular: Callable[[float], np.ndarray] | None = None
    polyhedral: bool = False
    plural: str = ""

    @cached_property
    def mirror(self) -> np.ndarray:
        """The node permutation that turns a left-handed cell into a right-handed one.

        ``cells[:, mirror]`` reverses the orientation and keeps the shape. Pyramid family:
        the base walked the other way from ``b_0``; others: ``mirror_order`` of the entry.
        """
        if self.pyramid_base is not None:
            n = self.pyramid_base
            order = [0, *range(n - 1, 0, -1), n]
        else:
            assert self.mirror_order is not None, f"{self.name}: no mirror_order"
            order = list(self.mirror_order)
        return _readonly(np.array(order, dtype=np.int64))

    def mirrored(self, cells: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """``cells (M, k)`` with the rows ``rows`` (a bool mask or indices; default all) in
        the mirrored node order (:attr:`mirror`): the one way hepsmooth turns left-handed
        cells of this type right-handed. A new array; ``cells`` is not modified."""
        if rows is None:
            return cells[:, self.mirror]
        out = cells.copy()
        out[rows] = cells[rows][:, self.mirror]
        return out

    @cached_property
    def face_groups(self) -> dict[int, np.ndarray]:
        """Faces grouped by size: ``{s: (F_s, s) int64}`` (read-only), for vectorised gathers."""
        groups: dict[int, list[tuple[int, ...]]] = {}
        for f in self.faces:
            groups.setdefault(len(f), []).append(f)
        return {s: _readonly(np.array(fs, dtype=np.int64)) for s, fs in sorted(groups.items())}

    @cached_property
    def face_stream(self) -> tuple[np.ndarray, np.ndarray]:
        """All faces flattened: ``(nodes (S,) int64, sizes (F,) int64)`` (a VTK face stream)."""
        nodes = np.array([i for f in self.faces for i in f], dtype=np.int64)
        sizes = np.array([len(f) for f in self.faces], dtype=np.int64)
        return _readonly(nodes), _readonly(sizes)

    @cached_property
    def edges(self) -> np.ndarray:
        """The distinct edges, ``(E, 2)`` int64 local node pairs ``(i < j)``, sorted.

        Taken from the face cycles: tetra 6, pyramid 8, wedge 9, hexahedron 12,
        heptahedron 12 edges. GETMe's scaling step uses their mean length, the smart
        Laplacian their neighbours.
        """
        pairs = set()
        for f in self.faces:
            for a, b in zip(f, f[1:] + f[:1], strict=True):
                pairs.add((min(a, b), max(a, b)))
        return _readonly(np.array(sorted(pairs), dtype=np.int64))

    @cached_property
    def corners(self) -> np.ndarray:
        """Corner tetrahedra ``(c, a, b, d)``: every node ``c`` with exactly three edge
        neighbours, ordered so that ``det[a - c, b - c, d - c] > 0`` on the best cell.

        ``(C, 4)`` int64: hexahedron and wedge all nodes, square pyramid its 4 base
        nodes (VTK/Verdict's corners), tetra its 4 nodes, heptahedron its 6 base nodes.
        """
        X = self.best(1.0)
        rows = []
        for c in range(self.num_nodes):
            nb = sorted({int(j) for e in self.edges for j in e if c in e} - {c})
            if len(nb) != 3:
                continue
            a, b, d = nb
            if np.linalg.det(np.array([X[a] - X[c], X[b] - X[c], X[d] - X[c]])) < 0:
                a, b = b, a
            rows.append((c, a, b, d))
        return _readonly(np.array(rows, dtype=np.int64).reshape(-1, 4))

    @cached_property
    def jacobian_corners(self) -> np.ndarray:
        """The corners a valid cell must have positive, beyond its decomposition tets.

        ``(C, 4)`` int64 rows ``(c, a, b, d)``: all :attr:`corners` of a hexahedron or
        wedge (VTK/Verdict's scaled-Jacobian corners), the square pyramid's 4 base
        corners, none for the tetra (its own tet) and the n-gonal pyramids with n >= 5
        (:func:`~hepsmooth.elements.pyramids.pyramid_corners`). A cell is valid when
        every decomposition tet and every one of these corners has positive volume
        (docs/spec.md §4).
        """
        if self.pyramid_base is not None:
            return pyramid_corners(self.pyramid_base)
        return self.corners

    @property
    def corner_quality(self) -> bool:
        """Whether the type's quality is the corner quality (it has :attr:`jacobian_corners`;
        docs/spec.md §4.2), else the decomposition mean ratio / ``q_max``."""
        return len(self.jacobian_corners) > 0

    def ideal(self, edge: float) -> np.ndarray:
        """The cell of normalized quality 1 (docs/spec.md §4.2), ``(k, 3)``: :attr:`regular`
        for types measured at their corners when given (the wedge: the regular prism),
        else :attr:`best` (the two differ only for the wedge)."""
        return (self.regular or self.best)(edge)

    @cached_property
    def corner_targets(self) -> np.ndarray:
        """``W_k^{-1}`` for every :attr:`jacobian_corners` row, ``(C, 3, 3)`` float64 (read-only).

        ``W_k``'s columns are the corner's edge vectors ``x_a - x_c, x_b - x_c, x_d - x_c``
        in the regular cell (:attr:`regular`, else :attr:`best`). The corner quality of a
        cell measures ``J_k W_k^{-1}`` (docs/spec.md §4.2): 1 for every corner of the
        regular cell. Cube corners give signed permutation matrices, inverted exactly.
        """
        X = self.ideal(1.0)
        C = self.jacobian_corners
        W = np.swapaxes(X[C[:, 1:]] - X[C[:, :1]], -1, -2).reshape(-1, 3, 3)
        return _readonly(np.linalg.inv(W))

    @cached_property
    def decomposition(self) -> Decomposition:
        """The regularizing decomposition into tets (docs/spec.md §1.4, §4).

        Pyramid family: BDAMe (:func:`~hepsmooth.elements.pyramids.pyramid_decomposition`;
        the tetra is its own decomposition). Others: face centroids + cell centroid
        (:func:`centroid_decomposition`). Node ``k + v`` of the tets is virtual node
        ``v``; every virtual node is a centroid of real nodes.
        """
        if self.pyramid_base is not None:
            return pyramid_decomposition(self.pyramid_base)
        return centroid_decomposition(self.num_nodes, self.faces)

    @property
    def num_virtual(self) -> int:
        """Virtual nodes of the decomposition (face and cell centroids, BDAMe base center)."""
        return int((self.decomposition.virtual_sizes > 0).sum())


def centroid_decomposition(k: int, faces: tuple[tuple[int, ...], ...]) -> Decomposition:
    """Face-centroid + cell-centroid tets of a cell with polygonal faces (docs/spec.md §1.4).

    Virtual nodes: the centroid ``f`` of every face with more than three nodes (in
    face order), then the cell's vertex centroid ``g`` (last). A face with centroid
    ``f`` gives one tet per edge, ``(p_{i+1}, p_i, f, g)``; a triangle gives the
    single tet ``(its nodes reversed, g)``. Faces are outward, so walking them
    backwards is counter-clockwise seen from inside and every tet of a positively
    oriented convex cell is positive. Hexahedron: 6 × 4 = 24 tets; wedge:
    3 × 4 + 2 = 14.
    """
    polygons = [f for f in faces if len(f) > 3]
    virtual = [list(f) for f in polygons] + [list(range(k))]
    g = k + len(polygons)
    tets = []
    for f in faces:
        if len(f) == 3:
            tets.append((f[0], f[2], f[1], g))
            continue
        fc = k + polygons.index(f)
        for a, b in zip(f, f[1:] + f[:1], strict=True):
            tets.append((b, a, fc, g))
    return make_decomposition(k, virtual, np.array(tets), max_virtual=len(virtual))


def _pyramid_faces(n: int) -> tuple[tuple[int, ...], ...]:
    """Outward faces of an n-gonal pyramid: reversed base first, then lateral faces."""
    nodes, sizes = face_table(n)
    base = nodes[n, : sizes[n]]
    # face_table's base (b_0 .. b_{n-1}) is counter-clockwise seen from the apex,
    # i.e. its normal points inward; keep b_0 first and walk the other way.
    outward_base = (int(base[0]), *(int(i) for i in base[:0:-1]))
    lateral = tuple(tuple(int(i) for i in f) for f in lateral_faces(n))
    return (outward_base, *lateral)


def _pyramid(
    name: str, n: int, q_max: float, best, plural: str, polyhedral: bool = False
) -> CellType:
    return CellType(
        name,
        n + 1,
        _pyramid_faces(n),
        q_max,
        best,
        pyramid_base=n,
        polyhedral=polyhedral,
        plural=plural,
    )


# --- the best-shaped cells (their mean ratio is the type's q_max) --------------------------
#
# q_max was computed once, numerically: BFGS over all node coordinates (scipy, gradient
# tolerance 1e-12) from the regular shape and five random perturbations of it found no
# better cell than the symmetric ones below, whose one free parameter was then refined
# with ``scipy.optimize.minimize_scalar``; tests/elements/test_cells.py recomputes it.

#: Height / triangle edge of the best-shaped wedge (a right prism over an equilateral
#: triangle). Its q_max is low because of the twelve quad-face tets (mean ratios 0.62
#: and 0.70 there; the two end-cap tets score 0.84; docs/spec.md §8).
WEDGE_BEST_HEIGHT = 0.8148399311985062


def _best_square_pyramid(edge: float) -> np.ndarray:
    """All eight edges equal (height = base circumradius)."""
    r = edge / np.sqrt(2.0)
    return regular_pyramid(4, circumradius=r, height=r)


def _best_heptahedron(edge: float) -> np.ndarray:
    """The regular hexagonal pyramid with height √(5/6) × base circumradius ``edge``
    (the optimum of the BDAMe mean ratio to 1e-9; docs/spec.md §2.3)."""
    return regular_pyramid(6, circumradius=edge, height=np.sqrt(5.0 / 6.0) * edge)


#: Height / base circumradius of the best-shaped pentagonal pyramid (a regular one): the
#: BDAMe mean ratio maximised over the height (``minimize_scalar``, bounded, xatol 1e-12);
#: BFGS over all node coordinates from five perturbations found nothing better (2026-12-23).
PENTA_PYRAMID_BEST_HEIGHT = 0.9470978487301958


def _best_penta_pyramid(edge: float) -> np.ndarray:
    """The regular pentagonal pyramid with base edge ``edge`` and the best height."""
    r = edge / (2.0 * np.sin(np.pi / 5.0))
    return regular_pyramid(5, circumradius=r, height=PENTA_PYRAMID_BEST_HEIGHT * r)


def _best_wedge(edge: float) -> np.ndarray:
    t = 2.0 * np.pi * np.arange(3) / 3.0
    tri = np.column_stack([np.cos(t), np.sin(t), np.zeros(3)]) * (edge / np.sqrt(3.0))
    return np.vstack([tri, tri + np.array([0.0, 0.0, WEDGE_BEST_HEIGHT * edge])])


def _regular_wedge(edge: float) -> np.ndarray:
    """The right prism over an equilateral triangle with square sides: all nine edges ``edge``."""
    X = _best_wedge(edge)
    X[3:, 2] = edge
    return X


#: Height / base edge of the best-shaped pentagonal and hexagonal prisms (right prisms over
#: regular polygons): ``minimize_scalar`` of the decomposition mean ratio over the height
#: (bounded, xatol 1e-12), the procedure that gives the wedge's 0.8148399; BFGS over all
#: node coordinates from five perturbations found nothing better (2026-12-15).
PRISM_BEST_HEIGHT = {5: 1.1545647903176008, 6: 1.318282484237638}


def _prism_faces(n: int) -> tuple[tuple[int, ...], ...]:
    """Outward faces of an n-gonal prism in VTK's order: base ``0 .. n-1`` counter-clockwise
    seen from the top ``n .. 2n-1`` (vtkPentagonalPrism, vtkHexagonalPrism), so the base is
    walked backwards; then the top, then the sides ``(i, i+1, n+i+1, n+i)``."""
    bottom = (0, *range(n - 1, 0, -1))
    sides = tuple((i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n))
    return (bottom, tuple(range(n, 2 * n)), *sides)


def _right_prism(n: int, height: float, edge: float) -> np.ndarray:
    """The right prism over the regular n-gon of side ``edge``, height ``height * edge``."""
    t = 2.0 * np.pi * np.arange(n) / n
    base = np.column_stack([np.cos(t), np.sin(t), np.zeros(n)]) * (edge / (2 * np.sin(np.pi / n)))
    return np.vstack([base, base + np.array([0.0, 0.0, height * edge])])


def _prism(name: str, n: int, q_max: float, plural: str) -> CellType:
    """An n-gonal prism (n = 5, 6): best cell at :data:`PRISM_BEST_HEIGHT`, regular cell (all
    edges equal, the corner quality's reference) at height = edge."""
    mirror = (0, *range(n - 1, 0, -1), n, *range(2 * n - 1, n, -1))
    return CellType(
        name,
        2 * n,
        _prism_faces(n),
        q_max,
        lambda edge: _right_prism(n, PRISM_BEST_HEIGHT[n], edge),
        mirror_order=mirror,
        regular=lambda edge: _right_prism(n, 1.0, edge),
        plural=plural,
    )


def _best_hexahedron(edge: float) -> np.ndarray:
    """The cube; VTK order: bottom 0-3 counter-clockwise seen from the top 4-7."""
    bits = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
    return np.vstack([np.column_stack([bits, np.full(4, z)]) for z in (0.0, 1.0)]) * edge


#: The volume cell types, by name, in kernel table order (``TYPE_NAMES``).
CELL_TYPES: dict[str, CellType] = {
    t.name: t
    for t in (
        _pyramid("tetra", 3, 1.0, lambda edge: regular_tetrahedron() * edge, "tetrahedra"),
        _pyramid("pyramid", 4, 0.839947366596582, _best_square_pyramid, "square pyramids"),
        # Positive wedge (VTK's parametric cell, positive vtkMeshQuality volume):
        # (0, 1, 2) is counter-clockwise seen from (3, 4, 5). Faces as vtkWedge::GetFace.
        CellType(
            "wedge",
            6,
            ((0, 2, 1), (3, 4, 5), (0, 1, 4, 3), (1, 2, 5, 4), (2, 0, 3, 5)),
            0.6884567008362525,
            _best_wedge,
            mirror_order=(0, 2, 1, 3, 5, 4),
            regular=_regular_wedge,
            plural="wedges",
        ),
        CellType(
            "hexahedron",
            8,
            ((0, 4, 7, 3), (1, 2, 6, 5), (0, 1, 5, 4), (3, 7, 6, 2), (0, 3, 2, 1), (4, 5, 6, 7)),
            0.8,
            _best_hexahedron,
            mirror_order=(0, 3, 2, 1, 4, 7, 6, 5),
            plural="hexahedra",
        ),
        _pyramid(
            "heptahedron", 6, 0.8617738760127535, _best_heptahedron, "heptahedra", polyhedral=True
        ),
        # meshio's names for VTK's pentagonal and hexagonal prisms
        _prism("penta_prism", 5, 0.832404396876839, "pentagonal prisms"),
        _prism("hexa_prism", 6, 0.8224849507663347, "hexagonal prisms"),
        # The pentagonal pyramid has no VTK cell type either (a polyhedron, like the
        # heptahedron); files hold it as a pentagonal prism with one base collapsed to a
        # point (VTK's PentaHexa.vtk), recognised by hepsmooth.mesh.collapsed. Last, so
        # the other types keep their kernel type index.
        _pyramid(
            "penta_pyramid",
            5,
            0.8733664197543224,
            _best_penta_pyramid,
            "pentagonal pyramids",
            polyhedral=True,
        ),
    )
}

#: Type names in table order: a cell's type index ``t`` in the mesh kernels is its
#: position here.
TYPE_NAMES: tuple[str, ...] = tuple(CELL_TYPES)

#: Most real nodes of any cell type (sizes the mesh kernels' per-cell buffers).
MAX_NODES = max(t.num_nodes for t in CELL_TYPES.values())


def is_polyhedron(name: str) -> bool:
    """True for passthrough polyhedron block types ``"polyhedron<k>"``."""
    return name.startswith(POLYHEDRON_PREFIX)


def polyhedron_name(num_nodes: int) -> str:
    """meshio's block type for polyhedra with ``num_nodes`` distinct nodes."""
    return f"{POLYHEDRON_PREFIX}{num_nodes}"


def is_volume(name: str) -> bool:
    """True for 3D cells whose faces hepsmooth knows (the table, and polyhedra)."""
    return name in CELL_TYPES or is_polyhedron(name)


def describe(names: Iterable[str]) -> str:
    """Table types in prose, in table order: ``"hexahedra, wedges and square pyramids"``."""
    words = [CELL_TYPES[n].plural for n in TYPE_NAMES if n in set(names)]
    return " and ".join(words) if len(words) < 3 else ", ".join(words[:-1]) + " and " + words[-1]


#: The types whose mesh quality is the corner quality (:attr:`CellType.corner_quality`).
CORNER_QUALITY_TYPES: tuple[str, ...] = tuple(n for n, t in CELL_TYPES.items() if t.corner_quality)

#: The types whose mesh quality is the decomposition mean ratio / ``q_max``.
DECOMPOSITION_QUALITY_TYPES: tuple[str, ...] = tuple(
    n for n in TYPE_NAMES if n not in CORNER_QUALITY_TYPES
)
