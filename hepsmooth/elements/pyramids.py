"""Element tables: node order, faces, normal assignment and BDAMe decomposition.

Tables only: no numba, no I/O. Kernels receive these small integer arrays and
never hard-code a cell type, so the whole n-gonal pyramid family (tetrahedron
n = 3, square pyramid n = 4, ..., heptahedron n = 6, ...) runs through one code
path (docs/spec.md §1).

Node order of an n-gonal pyramid (``n + 1`` nodes): base ``b_0 .. b_{n-1}`` in
cyclic order, apex ``a`` last (index ``n``). Positive orientation: walked
``b_0 -> b_1 -> ...`` the base is counter-clockwise seen from the apex.

Node order of an n-gonal bipyramid (``n + 2`` nodes; docs/bipyramids.md): base
``b_0 .. b_{n-1}`` counter-clockwise seen from the top apex ``a`` (index ``n``),
then the bottom apex ``a'`` (index ``n + 1``). n = 4 is the octahedron, n = 5 the
pentagonal bipyramid (the seed paper's decahedron).
"""

from __future__ import annotations

from functools import cache
from typing import NamedTuple

import numpy as np

#: Smallest and largest base size accepted by the pyramid-family kernels.
MIN_BASE = 3
MAX_BASE = 64

ORIENTATIONS = ("consistent", "paper")


@cache
def lateral_faces(n: int) -> np.ndarray:
    """Lateral faces ``k = 0..n-1`` as node triples ``(b_{k+1}, b_{k+2}, a)``, shape ``(n, 3)``.

    Face ``k`` does not contain base node ``k``: it is the face "opposing" node
    ``k`` whose normal moves that node in the paper's transformation (1).
    """
    k = np.arange(n)
    faces = np.stack([(k + 1) % n, (k + 2) % n, np.full(n, n)], axis=1)
    faces.setflags(write=False)
    return faces


@cache
def face_table(n: int) -> tuple[np.ndarray, np.ndarray]:
    """All ``n + 1`` faces, padded: ``(nodes (n+1, n) int64, sizes (n+1,) int64)``.

    Face ``k < n`` is lateral face ``k`` (a triangle), face ``n`` is the base
    ``(b_0 .. b_{n-1})``. Unused slots of a row are ``-1``.
    """
    nodes = np.full((n + 1, n), -1, dtype=np.int64)
    nodes[:n, :3] = lateral_faces(n)
    nodes[n, :] = np.arange(n)
    sizes = np.full(n + 1, 3, dtype=np.int64)
    sizes[n] = n
    nodes.setflags(write=False)
    sizes.setflags(write=False)
    return nodes, sizes


@cache
def normal_table(n: int, orientation: str = "consistent") -> np.ndarray:
    """Node triples ``(p, q, r)`` with ``n_k = (x_q - x_p) × (x_r - x_p)``, shape ``(n+1, 3)``.

    Row ``k`` is the normal assigned to node ``k`` (docs/spec.md §1.1). ``"consistent"``:
    every normal points into a positively oriented convex element.
    ``"paper"``: the seed paper's printed formulas (heptahedron only), whose
    last three normals (paper's n5, n6, n7) point out of a regular element.
    """
    if orientation not in ORIENTATIONS:
        raise ValueError(f"orientation must be one of {ORIENTATIONS}, got {orientation!r}")
    k = np.arange(n)
    table = np.empty((n + 1, 3), dtype=np.int64)
    # n_k = (a - b_{k+1}) x (b_{k+2} - b_{k+1})
    table[:n] = np.stack([(k + 1) % n, np.full(n, n), (k + 2) % n], axis=1)
    # n_n = (b_0 - b_{n-1}) x (b_{n-2} - b_{n-1})
    table[n] = (n - 1, 0, n - 2)
    if orientation == "paper":
        if n != 6:
            raise ValueError(
                f'orientation="paper" is defined for heptahedra (7 nodes) only, got {n + 1} nodes'
            )
        # Paper's n5 = (h6-h7)x(h1-h7), n6 = (h1-h7)x(h2-h7), n7 = (h5-h6)x(h1-h6).
        table[4] = (6, 5, 0)
        table[5] = (6, 0, 1)
        table[6] = (5, 4, 0)
    table.setflags(write=False)
    return table


@cache
def pyramid_edges(n: int) -> np.ndarray:
    """The ``2n`` edges: base ``(b_i, b_{i+1})`` then lateral ``(b_i, a)``, shape ``(2n, 2)``."""
    i = np.arange(n)
    edges = np.concatenate(
        [np.stack([i, (i + 1) % n], axis=1), np.stack([i, np.full(n, n)], axis=1)]
    )
    edges.setflags(write=False)
    return edges


@cache
def bdame_tets(n: int) -> np.ndarray:
    """BDAMe tetrahedra ``T_i = (b_i, b_{i+1}, c, a)``, shape ``(n, 4)`` (docs/spec.md §2.1).

    Index ``n + 1`` stands for the virtual base center ``c``; ``n`` is the apex.
    For a positively oriented convex element every tet has positive volume.
    A tetrahedron (n = 3) is its own decomposition, ``[(0, 1, 2, 3)]``: its
    energy is then 1/3 and its mean ratio 1 when regular, and the
    decomposition GETMe is exactly the classic tetrahedral GETMe.
    """
    if n == 3:
        tets = np.array([[0, 1, 2, 3]], dtype=np.int64)
    else:
        i = np.arange(n)
        tets = np.stack([i, (i + 1) % n, np.full(n, n + 1), np.full(n, n)], axis=1)
    tets.setflags(write=False)
    return tets


@cache
def pyramid_corners(n: int) -> np.ndarray:
    """Corner tetrahedra ``(c, a, b, d)`` whose Jacobian validity checks, ``(C, 4)`` int64.

    A square pyramid (n = 4) has VTK/Verdict's four base corners ``(b_i, b_{i+1},
    b_{i-1}, a)``. Other members have none beyond their BDAMe tets: the tetrahedron
    is its own tet, and for n >= 5 a concave base is a legal polyhedron whose BDAMe
    tets are still positive (docs/spec.md §4).
    """
    if n == 4:
        i = np.arange(4)
        corners = np.stack([i, (i + 1) % 4, (i - 1) % 4, np.full(4, 4)], axis=1)
    else:
        corners = np.zeros((0, 4), dtype=np.int64)
    corners = corners.astype(np.int64)
    corners.setflags(write=False)
    return corners


class Decomposition(NamedTuple):
    """A cell split into tetrahedra over its real and virtual nodes.

    Virtual node ``v`` (index ``k + v`` for a cell of ``k`` nodes) is the vertex
    centroid of the real nodes ``virtual[v, :virtual_sizes[v]]`` (none when
    ``virtual_sizes[0] == 0``). ``tets`` index real and virtual nodes;
    ``images[j]`` counts the tets real node ``j`` is in (``images.shape[0] == k``).
    The element kernels (``kernels.decomposition``) handle one virtual node;
    the mesh kernels (``kernels.mesh``) any number (``cells.cell_decomposition``).
    """

    virtual: np.ndarray
    virtual_sizes: np.ndarray
    tets: np.ndarray
    images: np.ndarray


def make_decomposition(
    k: int, virtual: list[list[int]], tets: np.ndarray, max_virtual: int = 1
) -> Decomposition:
    """Pack a decomposition of a ``k``-node cell into padded integer tables.

    The element kernels support at most one virtual node (``kernels.decomposition``);
    the mesh kernels' extended elements more (pass ``max_virtual``).
    """
    if len(virtual) > max_virtual:
        raise ValueError(f"these decomposition kernels support at most {max_virtual} virtual node")
    rows = max(len(virtual), 1)
    width = max((len(f) for f in virtual), default=1)
    vt = np.full((rows, width), -1, dtype=np.int64)
    vs = np.zeros(rows, dtype=np.int64)
    for i, f in enumerate(virtual):
        vt[i, : len(f)] = f
        vs[i] = len(f)
    tets = np.ascontiguousarray(tets, dtype=np.int64)
    images = np.bincount(tets[tets < k], minlength=k).astype(np.int64)
    for a in (vt, vs, tets, images):
        a.setflags(write=False)
    return Decomposition(vt, vs, tets, images)


@cache
def pyramid_decomposition(n: int) -> Decomposition:
    """BDAMe decomposition of the n-gonal pyramid; virtual node ``c`` = base centroid."""
    virtual = [] if n == 3 else [list(range(n))]
    return make_decomposition(n + 1, virtual, bdame_tets(n))


def regular_pyramid(n: int = 6, circumradius: float = 1.0, height: float = 1.0) -> np.ndarray:
    """Regular n-gonal pyramid, positively oriented, shape ``(n+1, 3)``.

    Base in the plane ``z = 0``, counter-clockwise seen from the apex ``(0, 0, height)``.
    """
    t = 2.0 * np.pi * np.arange(n) / n
    pts = np.zeros((n + 1, 3))
    pts[:n, 0] = circumradius * np.cos(t)
    pts[:n, 1] = circumradius * np.sin(t)
    pts[n, 2] = height
    return pts


@cache
def bipyramid_tets(n: int) -> np.ndarray:
    """BDAMe tetrahedra of the n-gonal bipyramid, shape ``(2n, 4)`` (docs/bipyramids.md).

    Rows ``0 .. n-1``: ``(b_i, b_{i+1}, c, a)`` over the top apex ``a`` (index ``n``);
    rows ``n .. 2n-1``: ``(b_{i+1}, b_i, c, a')`` under the bottom apex ``a'``
    (index ``n + 1``). Index ``n + 2`` is the virtual base centre ``c``. Every tet of a
    positively oriented convex bipyramid is positive. n = 3 uses the centre as well
    (6 tets): unlike the tetrahedron, a triangular bipyramid is no single tet.
    """
    i = np.arange(n)
    top = np.stack([i, (i + 1) % n, np.full(n, n + 2), np.full(n, n)], axis=1)
    bottom = np.stack([(i + 1) % n, i, np.full(n, n + 2), np.full(n, n + 1)], axis=1)
    tets = np.concatenate([top, bottom]).astype(np.int64)
    tets.setflags(write=False)
    return tets


@cache
def bipyramid_decomposition(n: int) -> Decomposition:
    """BDAMe decomposition of the n-gonal bipyramid: ``2n`` tets, ``c`` = base centroid."""
    return make_decomposition(n + 2, [list(range(n))], bipyramid_tets(n))


@cache
def bipyramid_edges(n: int) -> np.ndarray:
    """The ``3n`` edges, shape ``(3n, 2)``: base ``(b_i, b_{i+1})``, lateral ``(b_i, a)``, then
    lateral ``(b_i, a')``."""
    i = np.arange(n)
    edges = np.concatenate(
        [
            np.stack([i, (i + 1) % n], axis=1),
            np.stack([i, np.full(n, n)], axis=1),
            np.stack([i, np.full(n, n + 1)], axis=1),
        ]
    )
    edges.setflags(write=False)
    return edges


def regular_bipyramid(n: int = 4, circumradius: float = 1.0, height: float = 1.0) -> np.ndarray:
    """Regular n-gonal bipyramid, positively oriented, shape ``(n+2, 3)``.

    Base in the plane ``z = 0`` (counter-clockwise seen from the top apex), top apex
    ``(0, 0, height)``, bottom apex ``(0, 0, -height)``. ``n = 4`` with
    ``height == circumradius`` is the regular octahedron.
    """
    pts = np.zeros((n + 2, 3))
    pts[: n + 1] = regular_pyramid(n, circumradius, height)
    pts[n + 1, 2] = -height
    return pts


def regular_tetrahedron() -> np.ndarray:
    """Regular tetrahedron with unit edges, positively oriented, shape ``(4, 3)``."""
    return np.array(
        [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, np.sqrt(3.0) / 2.0, 0.0],
            [0.5, np.sqrt(3.0) / 6.0, np.sqrt(2.0 / 3.0)],
        ]
    )


def diagonal_ratio(n: int) -> float:
    """Short diagonal ``|b_i b_{i+2}|`` over edge of the regular n-gon: ``2 cos(pi/n)``."""
    return 2.0 * np.cos(np.pi / n)
