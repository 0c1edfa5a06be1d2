"""Per-element helpers shared by every n-gonal pyramid kernel."""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import JIT, point

#: Work is split into chunks of this many elements; each chunk (not each
#: element) allocates its scratch buffers.
CHUNK = 1024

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
def base_centroid(X, e, n):
    """Vertex centroid of the base ``b_0 .. b_{n-1}`` of element ``e``."""
    sx = X[e, 0, 0] * 0.0
    sy = sx
    sz = sx
    for i in range(n):
        sx += X[e, i, 0]
        sy += X[e, i, 1]
        sz += X[e, i, 2]
    inv = 1.0 / n
    return (sx * inv, sy * inv, sz * inv)


@njit(**JIT)
def base_center(X, e, n, mode, centers):
    """BDAMe centre ``c`` of element ``e``: the base centroid or ``centers[e]``."""
    if mode == CENTER_GIVEN:
        return (centers[e, 0], centers[e, 1], centers[e, 2])
    return base_centroid(X, e, n)


@njit(**JIT)
def bdame_tet(X, e, n, i, c):
    """BDAMe tet ``i`` of element ``e``: ``(b_i, b_{i+1}, c, a)`` (SPEC §2.1)."""
    j = i + 1 if i + 1 < n else 0
    return point(X, e, i), point(X, e, j), c, point(X, e, n)


def empty_centers(dtype) -> np.ndarray:
    """Placeholder ``centers`` argument when the centre is computed in the kernel."""
    return np.zeros((0, 3), dtype=dtype)
