"""Table-driven access to a cell's decomposition tets (real + virtual nodes).

A decomposition (``hepsmooth.elements.pyramids.Decomposition``) lists virtual nodes as
centroids of real-node subsets and tets over real + virtual nodes. The same
helpers serve every n-gonal pyramid (BDAMe: one virtual node, the base
center). A decomposition has at most one virtual node, computed once per
element (``center``) and kept in registers.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import JIT, norm, point, sub

#: Virtual node 0 is the vertex centroid of its node subset (``CENTROID``) or
#: read from a ``centers (N, 3)`` array (``GIVEN``, the BDAMe center option).
CENTER_CENTROID = 0
CENTER_GIVEN = 1


@njit(**JIT)
def subset_centroid(X, e, virt, vsize, v):
    """Vertex centroid of the nodes ``virt[v, :vsize[v]]`` of element ``e`` (a padded table row:
    a virtual node's subset, or a face of ``elements.face_table``)."""
    m = vsize[v]
    sx = X[e, virt[v, 0], 0]
    sy = X[e, virt[v, 0], 1]
    sz = X[e, virt[v, 0], 2]
    for j in range(1, m):
        sx += X[e, virt[v, j], 0]
        sy += X[e, virt[v, j], 1]
        sz += X[e, virt[v, j], 2]
    return (sx / m, sy / m, sz / m)


@njit(**JIT)
def center(X, e, virt, vsize, mode, centers):
    """The virtual node of element ``e`` (the BDAMe base center), as a tuple.

    ``centers[e]`` when ``mode == CENTER_GIVEN``; otherwise the centroid of its
    node subset. A cell without virtual nodes gets the first node (unused).
    """
    if mode == CENTER_GIVEN:
        return (centers[e, 0], centers[e, 1], centers[e, 2])
    if vsize[0] == 0:
        return (X[e, 0, 0], X[e, 0, 1], X[e, 0, 2])
    return subset_centroid(X, e, virt, vsize, 0)


@njit(**JIT)
def vertex(X, e, j, c):
    """Node ``j`` of element ``e``: real if ``j < k``, else the virtual center ``c``.

    Only one virtual node, kept in registers: a third branch computing other
    virtual nodes on the fly made the decomposition GETMe 3x slower, and a
    scratch array for them made the quality kernels 3x slower (both measured).
    """
    if j < X.shape[1]:
        return (X[e, j, 0], X[e, j, 1], X[e, j, 2])
    return c


@njit(**JIT)
def tet(X, e, tets, t, c):
    """Tet ``t`` of element ``e`` as four points (``c``: the virtual center, see ``center``)."""
    return (
        vertex(X, e, tets[t, 0], c),
        vertex(X, e, tets[t, 1], c),
        vertex(X, e, tets[t, 2], c),
        vertex(X, e, tets[t, 3], c),
    )


@njit(**JIT)
def node_centroid(X, e, k):
    """Vertex centroid of the nodes ``0 .. k-1`` of element ``e`` (a pyramid's base for k = n)."""
    sx = sy = sz = 0.0
    for j in range(k):
        sx += X[e, j, 0]
        sy += X[e, j, 1]
        sz += X[e, j, 2]
    return (sx / k, sy / k, sz / k)


@njit(**JIT)
def mean_edge(X, e, edges):
    """Mean length of the edges ``edges (E, 2)`` (local node pairs) of element ``e``."""
    total = 0.0
    for i in range(edges.shape[0]):
        total += norm(sub(point(X, e, edges[i, 0]), point(X, e, edges[i, 1])))
    return total / edges.shape[0]


def empty_centers(dtype) -> np.ndarray:
    """Placeholder ``centers`` argument when no center is given."""
    return np.zeros((0, 3), dtype=dtype)
