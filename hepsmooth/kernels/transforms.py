"""Batched element transformations of the n-gonal pyramid family.

``paper_transform`` is the paper's (1)-(5) in one kernel: each method is a
choice, for base nodes and apex separately, of where the new node starts (the
node itself or the centroid of its assigned face) and whether the scaled face
normal ``σ ν_k`` is added (SPEC §1.3).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .geometry import JIT, cross, point, scaled_normal, sub
from .pyramid import chunk_range, n_chunks

PJIT = dict(JIT, parallel=True)


@njit(**JIT)
def face_normal(X, e, ntab, k):
    """``n_k = (x_q - x_p) × (x_r - x_p)`` with ``(p, q, r) = ntab[k]``."""
    p = point(X, e, ntab[k, 0])
    return cross(sub(point(X, e, ntab[k, 1]), p), sub(point(X, e, ntab[k, 2]), p))


@njit(**JIT)
def face_centroid(X, e, faces, sizes, k):
    """Vertex centroid of face ``k`` of the padded face table."""
    m = sizes[k]
    sx = X[e, 0, 0] * 0.0
    sy = sx
    sz = sx
    for j in range(m):
        v = faces[k, j]
        sx += X[e, v, 0]
        sy += X[e, v, 1]
        sz += X[e, v, 2]
    inv = 1.0 / m
    return (sx * inv, sy * inv, sz * inv)


@njit(**PJIT)
def normals(X, ntab, out):
    """Raw (unscaled) face normals ``n_k`` assigned to each node, into ``out (N, n+1, 3)``."""
    for e in prange(X.shape[0]):
        for k in range(X.shape[1]):
            nk = face_normal(X, e, ntab, k)
            out[e, k, 0] = nk[0]
            out[e, k, 1] = nk[1]
            out[e, k, 2] = nk[2]


@njit(**PJIT)
def face_centroids(X, faces, sizes, out):
    """Centroid ``c_k`` of the face assigned to each node, into ``out (N, n+1, 3)``."""
    for e in prange(X.shape[0]):
        for k in range(X.shape[1]):
            ck = face_centroid(X, e, faces, sizes, k)
            out[e, k, 0] = ck[0]
            out[e, k, 1] = ck[1]
            out[e, k, 2] = ck[2]


@njit(**PJIT)
def paper_transform(X, ntab, faces, sizes, flags, sigma, unit, out):
    """One step of the paper's transformation, into ``out (N, n+1, 3)`` (may alias ``X``).

    ``flags = (base_from_centroid, base_add_normal, apex_from_centroid, apex_add_normal)``.
    New node ``k``: ``origin_k + σ ν_k`` where ``origin_k`` is ``x_k`` or the
    centroid ``c_k`` of face k, ``ν_k = n_k / sqrt|n_k|`` (or ``/|n_k|`` if ``unit``).
    """
    m = X.shape[1]
    n = m - 1
    for chunk in prange(n_chunks(X.shape[0])):
        start, stop = chunk_range(chunk, X.shape[0])
        new = np.empty((m, 3), dtype=out.dtype)  # once per chunk: lets out alias X
        for e in range(start, stop):
            for k in range(m):
                f = 0 if k < n else 2
                if flags[f]:
                    o = face_centroid(X, e, faces, sizes, k)
                else:
                    o = point(X, e, k)
                if flags[f + 1]:
                    nu = scaled_normal(face_normal(X, e, ntab, k), unit)
                    o = (o[0] + sigma * nu[0], o[1] + sigma * nu[1], o[2] + sigma * nu[2])
                new[k, 0] = o[0]
                new[k, 1] = o[1]
                new[k, 2] = o[2]
            for k in range(m):
                out[e, k, 0] = new[k, 0]
                out[e, k, 1] = new[k, 1]
                out[e, k, 2] = new[k, 2]
