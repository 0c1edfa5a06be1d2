"""Batched element transformations of the n-gonal pyramid family.

Two per-element rules, each written once and used by the batch kernels here
and by the smoothing loop (``kernels.smoothing``):

* ``paper_element``: the paper's (1)-(5). Each method is a choice, for base
  nodes and apex separately, of where the new node starts (the node itself or
  the centroid of its assigned face) and whether ``σ ν_k`` is added (docs/spec.md §1.3).
* ``getme_element``: decomposition GETMe (docs/spec.md §1.4): every tet of the cell's
  decomposition takes a classic tetrahedral GETMe step, each real node moves
  to the mean of its images.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .decomposition import CENTER_CENTROID, center, chunk_range, n_chunks, subset_centroid, tet
from .geometry import JIT, PJIT, add, cross, named, point, scale, scaled_normal, sub


@njit(**JIT)
def face_normal(X, e, ntab, k):
    """``n_k = (x_q - x_p) × (x_r - x_p)`` with ``(p, q, r) = ntab[k]``."""
    p = point(X, e, ntab[k, 0])
    return cross(sub(point(X, e, ntab[k, 1]), p), sub(point(X, e, ntab[k, 2]), p))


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
            ck = subset_centroid(X, e, faces, sizes, k)
            out[e, k, 0] = ck[0]
            out[e, k, 1] = ck[1]
            out[e, k, 2] = ck[2]


@njit(**JIT)
def paper_rule(X, e, tables, sigma, unit, out, eo, base_c, base_n, apex_c, apex_n):
    """One of the paper's transformations of element ``e`` into ``out[eo] (n+1, 3)``.

    New node ``k``: ``origin_k + σ ν_k`` where ``origin_k`` is ``x_k`` or (flag
    ``*_c``) the centroid ``c_k`` of face k, and ``σ ν_k`` (``ν_k = n_k / sqrt|n_k|``,
    or ``/|n_k|`` if ``unit``) is added if flag ``*_n``; base nodes and apex have
    their own flags (``hepsmooth.methods.Method.node_rule``). The kernels pass the
    flags as compile-time constants so that LLVM drops the unused branches: with run-time flags the
    kernel ran 2x slower (measured).
    """
    ntab, faces, sizes = tables
    m = X.shape[1]
    for k in range(m):
        if k < m - 1:
            from_centroid, add_normal = base_c, base_n
        else:
            from_centroid, add_normal = apex_c, apex_n
        if from_centroid:
            o = subset_centroid(X, e, faces, sizes, k)
        else:
            o = point(X, e, k)
        if add_normal:
            nu = scaled_normal(face_normal(X, e, ntab, k), unit)
            o = (o[0] + sigma * nu[0], o[1] + sigma * nu[1], o[2] + sigma * nu[2])
        out[eo, k, 0] = o[0]
        out[eo, k, 1] = o[1]
        out[eo, k, 2] = o[2]


@njit(**JIT)
def face_nu(a, b, c):
    """``ν = n / sqrt|n|`` of the face ``(a, b, c)``, ``n = (b - a) × (c - a)`` (docs/spec.md
    §1.2).

    For the face opposite a vertex of a positively oriented tet, listed as in
    :func:`tet_step`, ``n`` points inward: towards that vertex.
    """
    return scaled_normal(cross(sub(b, a), sub(c, a)), False)


@njit(**JIT)
def tet_step(p0, p1, p2, p3, sigma):
    """Classic tetrahedral GETMe (docs/spec.md §1.4): each vertex moves by ``σ ν`` of its opposite
    face."""
    return (
        add(p0, scale(face_nu(p1, p3, p2), sigma)),
        add(p1, scale(face_nu(p0, p2, p3), sigma)),
        add(p2, scale(face_nu(p0, p3, p1), sigma)),
        add(p3, scale(face_nu(p0, p1, p2), sigma)),
    )


@njit(**JIT)
def _add(out, eo, j, v):
    out[eo, j, 0] += v[0]
    out[eo, j, 1] += v[1]
    out[eo, j, 2] += v[2]


@njit(**JIT)
def add_tet_moves(out, eo, k, i0, i1, i2, i3, p0, p1, p2, p3):
    """Add the classic GETMe move ``ν`` of tet ``(p0, p1, p2, p3)`` (nodes ``i0 .. i3``) to
    ``out[eo, i]`` for each of its real nodes ``i < k`` (the faces opposite ``p0 .. p3`` of a
    positively oriented tet, as ``tet_step`` uses them); virtual nodes are dropped."""
    if i0 < k:
        _add(out, eo, i0, face_nu(p1, p3, p2))
    if i1 < k:
        _add(out, eo, i1, face_nu(p0, p2, p3))
    if i2 < k:
        _add(out, eo, i2, face_nu(p0, p3, p1))
    if i3 < k:
        _add(out, eo, i3, face_nu(p0, p1, p2))


@njit(**JIT)
def getme_rule(X, e, tables, sigma, unit, out, eo):
    """Decomposition GETMe of element ``e`` into ``out[eo] (k, 3)`` (docs/spec.md §1.4).

    Tet ``(p0, p1, p2, p3)`` moves each vertex by ``σ ν`` of the inward normal of
    its opposite face (classic tetrahedral GETMe, ``ν = n / sqrt|n|``; ``unit``
    is ignored); a real node's new position is the mean of its images, virtual
    nodes are dropped. The number of real nodes ``k`` is ``images.shape[0]``, so
    ``X`` may also be an *extended* element ``(1, k + v, 3)`` whose virtual nodes
    are stored after the real ones (``kernels.mesh``; pass ``vsize[0] == 0``).
    """
    virt, vsize, tets, images = tables
    k = images.shape[0]
    c = center(X, e, virt, vsize, CENTER_CENTROID, X[e])  # centers unused
    for j in range(k):
        out[eo, j, 0] = 0.0
        out[eo, j, 1] = 0.0
        out[eo, j, 2] = 0.0
    for t in range(tets.shape[0]):
        p0, p1, p2, p3 = tet(X, e, tets, t, c)
        add_tet_moves(out, eo, k, tets[t, 0], tets[t, 1], tets[t, 2], tets[t, 3], p0, p1, p2, p3)
    for j in range(k):
        s = sigma / images[j]
        for d in range(3):
            out[eo, j, d] = X[e, j, d] + s * out[eo, j, d]


@njit(**JIT)
def count_nonfinite(X, e):
    """Number of NaN/inf coordinates of element ``e``.

    The transform kernels count them while the element is in cache, which is
    free, where a separate ``np.isfinite`` pass cost a third of the kernel time.
    """
    bad = 0
    for j in range(X.shape[1]):
        for d in range(3):
            if not math.isfinite(X[e, j, d]):
                bad += 1
    return bad


@njit(**JIT)
def load_element(X, e, src):
    """Copy element ``e`` of ``X`` into ``src[0]``."""
    for j in range(X.shape[1]):
        for d in range(3):
            src[0, j, d] = X[e, j, d]


@njit(**PJIT)
def count_all_nonfinite(X):
    """Number of NaN/inf coordinates in the batch ``X (N, k, 3)`` (a read-only pass)."""
    bad = 0
    for e in prange(X.shape[0]):
        bad += count_nonfinite(X, e)
    return bad


def make_paper_transform(node_rule, name, in_place=False):
    """The batch kernel of one of the paper's transformations, its node rule compiled in.

    ``node_rule = (base_c, base_n, apex_c, apex_n)`` (see ``paper_rule``); ``name``
    names the kernel in numba's cache. ``kernel(X, tables, sigma, unit, out) -> number
    of non-finite input coordinates``; ``out`` must not overlap ``X``. With
    ``in_place=True``: ``kernel(X, tables, sigma, unit)`` transforms ``X`` itself, each
    element copied to a per-chunk scratch first (no copy of the batch; compiled only when
    an in-place call is made). It expects finite input (:func:`count_all_nonfinite`).
    """
    BC, BN, AC, AN = node_rule

    def kernel(X, tables, sigma, unit, out):
        bad = 0
        for e in prange(X.shape[0]):
            paper_rule(X, e, tables, sigma, unit, out, e, BC, BN, AC, AN)
            bad += count_nonfinite(X, e)
        return bad

    def kernel_in_place(X, tables, sigma, unit):
        n = X.shape[0]
        for chunk in prange(n_chunks(n)):
            start, stop = chunk_range(chunk, n)
            src = np.empty((1, X.shape[1], 3), dtype=X.dtype)  # per chunk, not per element
            for e in range(start, stop):
                load_element(X, e, src)
                paper_rule(src, 0, tables, sigma, unit, X, e, BC, BN, AC, AN)

    if in_place:
        return njit(**PJIT)(named(kernel_in_place, "in_place_" + name.replace("-", "_")))
    return njit(**PJIT)(named(kernel, "transform_" + name.replace("-", "_")))


@njit(**PJIT)
def transform_decomposition(X, tables, sigma, unit, out):
    """Decomposition GETMe of every element (``getme_rule``); arguments as the paper kernels'."""
    bad = 0
    for e in prange(X.shape[0]):
        getme_rule(X, e, tables, sigma, unit, out, e)
        bad += count_nonfinite(X, e)
    return bad


@njit(**PJIT)
def transform_decomposition_in_place(X, tables, sigma, unit):
    """``transform_decomposition`` of ``X`` into itself (see ``make_paper_transform``)."""
    n = X.shape[0]
    for chunk in prange(n_chunks(n)):
        start, stop = chunk_range(chunk, n)
        src = np.empty((1, X.shape[1], 3), dtype=X.dtype)
        for e in range(start, stop):
            load_element(X, e, src)
            getme_rule(src, 0, tables, sigma, unit, X, e)
