"""Structured test meshes of tets, pyramids, wedges and hexahedra, and a safe distortion.

A block of ``n × n × nz`` unit cubes; each z layer is cut into one kind of cells.
Faces between layers conform: every split cube face is cut along its diagonal
from the corner with the smallest ``x + y + z`` to the largest (the Freudenthal
rule), which is how Kuhn tets, the wedges (cut through the xy diagonal) and the
transition cubes (a pyramid on the bottom quad + tets to the cube centre) all
meet their neighbours.
"""

from __future__ import annotations

import itertools

import numpy as np

from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh import CellBlock, Mesh

# Local cube corners in VTK hexahedron order, as (x, y, z) bits.
CORNERS = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]
)
_BIT = {tuple(c): i for i, c in enumerate(CORNERS)}


def _kuhn_tets() -> list[tuple[int, ...]]:
    """The six tets of a cube along its 0 -> 6 diagonal (positive orientation fixed later)."""
    tets = []
    for perm in itertools.permutations(range(3)):
        p = np.zeros(3, dtype=int)
        path = [_BIT[tuple(p)]]
        for axis in perm:
            p[axis] = 1
            path.append(_BIT[tuple(p)])
        tets.append(tuple(path))
    return tets


def _transition_cells() -> tuple[tuple[int, ...], list[tuple[int, ...]]]:
    """A cube (centre = local node 8) as a pyramid on its bottom quad + 10 tets."""
    faces = [f for f in CELL_TYPES["hexahedron"].faces if set(f) != {0, 1, 2, 3}]
    tets = []
    for f in faces:
        low = int(np.argmin([CORNERS[i].sum() for i in f]))
        l, a, h, b = (f[(low + j) % 4] for j in range(4))
        for tri in ((l, a, h), (l, h, b)):  # outward triangles
            tets.append((tri[0], tri[2], tri[1], 8))
    return (0, 1, 2, 3, 8), tets


LAYER_KINDS = ("hexahedron", "transition", "tetra", "wedge")


def _signed_volume(points: np.ndarray, block: CellBlock) -> np.ndarray:
    return Mesh(points, [block]).cell_volumes()


def _orient(points: np.ndarray, name: str, cells: np.ndarray) -> np.ndarray:
    """Flip the negatively oriented cells of one type (the cut rules fix shapes, not order)."""
    flip = {"tetra": [0, 2, 1, 3], "pyramid": [0, 3, 2, 1, 4], "wedge": [0, 2, 1, 3, 5, 4]}
    vol = _signed_volume(points, CellBlock(name, cells))
    cells = cells.copy()
    if name in flip:
        cells[vol < 0] = cells[vol < 0][:, flip[name]]
    return cells


def layered_block(n: int = 4, layers: tuple[str, ...] = LAYER_KINDS) -> Mesh:
    """``n × n × len(layers)`` unit cubes; layer ``k`` (from z = 0) cut as ``layers[k]``.

    Kinds: ``"hexahedron"``, ``"wedge"`` (two per cube), ``"tetra"`` (six Kuhn tets),
    ``"transition"`` (a pyramid on the bottom quad and ten tets to a new centre node:
    put it between a hexahedron layer below and a tetra layer above).
    """
    nz = len(layers)
    g = np.stack(np.meshgrid(*(np.arange(m + 1) for m in (n, n, nz)), indexing="ij"), -1)
    points = g.reshape(-1, 3).astype(float)
    idx = np.arange(len(points)).reshape(n + 1, n + 1, nz + 1)
    cells: dict[str, list[np.ndarray]] = {}
    pyramid, trans_tets = _transition_cells()
    for k, kind in enumerate(layers):
        i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
        cube = np.stack([idx[i + c[0], j + c[1], k + c[2]] for c in CORNERS], axis=1)
        if kind == "hexahedron":
            cells.setdefault("hexahedron", []).append(cube)
        elif kind == "wedge":
            for w in ((0, 1, 2, 4, 5, 6), (0, 2, 3, 4, 6, 7)):
                cells.setdefault("wedge", []).append(cube[:, w])
        elif kind == "tetra":
            for t in _kuhn_tets():
                cells.setdefault("tetra", []).append(cube[:, t])
        elif kind == "transition":
            centre = len(points) + np.arange(len(cube))
            points = np.vstack([points, points[cube].mean(axis=1)])
            ext = np.column_stack([cube, centre])
            cells.setdefault("pyramid", []).append(ext[:, pyramid])
            for t in trans_tets:
                cells.setdefault("tetra", []).append(ext[:, t])
        else:
            raise ValueError(kind)
    blocks = [
        CellBlock(name, _orient(points, name, np.concatenate(parts)))
        for name, parts in cells.items()
    ]
    return Mesh(points, blocks)


def distort(mesh: Mesh, amount: float, seed: int = 0, fixed: np.ndarray | None = None) -> Mesh:
    """Move the interior (and not ``fixed``) nodes randomly by up to ``amount``, all cells valid.

    Moves of nodes in invalid cells are halved until every cell is valid (it was
    valid undisturbed, so this ends).
    """
    from hepsmooth.mesh import cell_quality

    rng = np.random.default_rng(seed)
    move = np.ones(mesh.num_points, dtype=bool)
    move[mesh.boundary_nodes()] = False
    if fixed is not None:
        move[fixed] = False
    d = rng.uniform(-amount, amount, mesh.points.shape) * move[:, None]
    for _ in range(60):
        m = mesh.with_points(mesh.points + d)
        bad = np.zeros(mesh.num_points, dtype=bool)
        for name, cq in cell_quality(m, energy=False).items():
            bad[m.cells(name)[~cq.valid].ravel()] = True
        if not bad.any():
            return m
        d[bad] *= 0.5
    d[bad] = 0.0
    return mesh.with_points(mesh.points + d)
