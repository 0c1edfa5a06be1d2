"""Table-driven access to a cell's decomposition tets (real + virtual nodes).

A decomposition (``hepsmooth.elements.Decomposition``) lists virtual nodes as
centroids of real-node subsets and tets over real + virtual nodes. The same
helpers serve the n-gonal pyramid family (BDAMe) and, later, every cell type of
a mixed mesh.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import JIT

#: Work is split into chunks of this many elements; each chunk (not each
#: element) allocates its scratch buffers.
CHUNK = 512

#: Virtual node 0 is the vertex centroid of its node subset (``CENTROID``) or
#: read from a ``centers (N, 3)`` array (``GIVEN``, the BDAMe centre option).
CENTER_CENTROID = 0
CENTER_GIVEN = 1


@njit(**JIT)
def n_chunks(n_elements):
    return (n_elements + CHUNK - 1) // CHUNK


@njit(**JIT)
def chunk_range(chunk, n_elements):
    start = chunk * CHUNK
    return start, min(start + CHUNK, n_elements)


@njit(**JIT)
def virtual_nodes(X, e, virt, vsize, mode, centers, vbuf):
    """Fill ``vbuf (V, 3)`` with the virtual nodes of element ``e``."""
    for v in range(vsize.shape[0]):
        m = vsize[v]
        if m == 0:
            continue
        if v == 0 and mode == CENTER_GIVEN:
            for d in range(3):
                vbuf[0, d] = centers[e, d]
            continue
        for d in range(3):
            s = X[e, virt[v, 0], d]
            for j in range(1, m):
                s += X[e, virt[v, j], d]
            vbuf[v, d] = s / m


@njit(**JIT)
def vertex(X, e, j, vbuf):
    """Node ``j`` of element ``e``: real if ``j < k``, else virtual node ``j - k``."""
    k = X.shape[1]
    if j < k:
        return (X[e, j, 0], X[e, j, 1], X[e, j, 2])
    v = j - k
    return (vbuf[v, 0], vbuf[v, 1], vbuf[v, 2])


@njit(**JIT)
def tet(X, e, tets, t, vbuf):
    """Tet ``t`` of element ``e`` as four points."""
    return (
        vertex(X, e, tets[t, 0], vbuf),
        vertex(X, e, tets[t, 1], vbuf),
        vertex(X, e, tets[t, 2], vbuf),
        vertex(X, e, tets[t, 3], vbuf),
    )


@njit(**JIT)
def base_centroid(X, e, n):
    """Vertex centroid of the nodes ``0 .. n-1`` of element ``e`` (a pyramid's base)."""
    sx = X[e, 0, 0] * 0.0
    sy = sx
    sz = sx
    for i in range(n):
        sx += X[e, i, 0]
        sy += X[e, i, 1]
        sz += X[e, i, 2]
    inv = 1.0 / n
    return (sx * inv, sy * inv, sz * inv)


def empty_centers(dtype) -> np.ndarray:
    """Placeholder ``centers`` argument when no centre is given."""
    return np.zeros((0, 3), dtype=dtype)
