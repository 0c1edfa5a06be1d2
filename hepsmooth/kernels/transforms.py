"""Batched element transformations of the n-gonal pyramid family.

Two per-element rules, each written once and used by the batch kernels here
and by the smoothing loop (``kernels.smoothing``):

* ``paper_element``: the paper's (1)-(5). Each method is a choice, for base
  nodes and apex separately, of where the new node starts (the node itself or
  the centroid of its assigned face) and whether ``σ ν_k`` is added (SPEC §1.3).
* ``getme_element``: decomposition GETMe (SPEC §1.4): every tet of the cell's
  decomposition takes a classic tetrahedral GETMe step, each real node moves
  to the mean of its images.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .decomposition import CENTER_CENTROID, chunk_range, n_chunks, tet, virtual_nodes
from .geometry import JIT, cross, point, scaled_normal, sub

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


@njit(**JIT)
def paper_element(X, e, ntab, faces, sizes, flags, sigma, unit, new):
    """The paper's transformation of element ``e`` into ``new (n+1, 3)``.

    ``flags = (base_from_centroid, base_add_normal, apex_from_centroid, apex_add_normal)``.
    New node ``k``: ``origin_k + σ ν_k`` where ``origin_k`` is ``x_k`` or the
    centroid ``c_k`` of face k, ``ν_k = n_k / sqrt|n_k|`` (or ``/|n_k|`` if ``unit``).
    """
    m = X.shape[1]
    for k in range(m):
        f = 0 if k < m - 1 else 2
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


@njit(**JIT)
def _add(buf, j, v):
    buf[j, 0] += v[0]
    buf[j, 1] += v[1]
    buf[j, 2] += v[2]


@njit(**JIT)
def getme_element(X, e, virt, vsize, tets, images, sigma, vbuf, new):
    """Decomposition GETMe of element ``e`` into ``new (k, 3)`` (SPEC §1.4).

    Tet ``(p0, p1, p2, p3)`` moves each vertex by ``σ ν`` of the inward normal of
    its opposite face (classic tetrahedral GETMe, ``ν = n / sqrt|n|``); a real
    node's new position is the mean of its images, virtual nodes are dropped.
    """
    k = X.shape[1]
    virtual_nodes(X, e, virt, vsize, CENTER_CENTROID, vbuf, vbuf)  # centers unused
    for j in range(k):
        new[j, 0] = 0.0
        new[j, 1] = 0.0
        new[j, 2] = 0.0
    for t in range(tets.shape[0]):
        p0, p1, p2, p3 = tet(X, e, tets, t, vbuf)
        # Inward normals of the faces opposite p0..p3 of a positively oriented tet.
        if tets[t, 0] < k:
            _add(new, tets[t, 0], scaled_normal(cross(sub(p3, p1), sub(p2, p1)), False))
        if tets[t, 1] < k:
            _add(new, tets[t, 1], scaled_normal(cross(sub(p2, p0), sub(p3, p0)), False))
        if tets[t, 2] < k:
            _add(new, tets[t, 2], scaled_normal(cross(sub(p3, p0), sub(p1, p0)), False))
        if tets[t, 3] < k:
            _add(new, tets[t, 3], scaled_normal(cross(sub(p1, p0), sub(p2, p0)), False))
    for j in range(k):
        s = sigma / images[j]
        for d in range(3):
            new[j, d] = X[e, j, d] + s * new[j, d]


@njit(**JIT)
def _store(new, out, e):
    for j in range(new.shape[0]):
        out[e, j, 0] = new[j, 0]
        out[e, j, 1] = new[j, 1]
        out[e, j, 2] = new[j, 2]


@njit(**PJIT)
def paper_transform(X, ntab, faces, sizes, flags, sigma, unit, out):
    """The paper's transformation of every element into ``out (N, n+1, 3)`` (may alias ``X``)."""
    for chunk in prange(n_chunks(X.shape[0])):
        start, stop = chunk_range(chunk, X.shape[0])
        new = np.empty((X.shape[1], 3), dtype=out.dtype)  # per chunk; lets out alias X
        for e in range(start, stop):
            paper_element(X, e, ntab, faces, sizes, flags, sigma, unit, new)
            _store(new, out, e)


@njit(**PJIT)
def getme_transform(X, virt, vsize, tets, images, sigma, out):
    """Decomposition GETMe of every element into ``out (N, k, 3)`` (may alias ``X``)."""
    for chunk in prange(n_chunks(X.shape[0])):
        start, stop = chunk_range(chunk, X.shape[0])
        new = np.empty((X.shape[1], 3), dtype=out.dtype)
        vbuf = np.empty((vsize.shape[0], 3), dtype=X.dtype)
        for e in range(start, stop):
            getme_element(X, e, virt, vsize, tets, images, sigma, vbuf, new)
            _store(new, out, e)
