"""Batched element transformations of the n-gonal pyramid family.

Two rules, each written once on a block of elements (``kernels.blocks``: SIMD across
the block) and used by the batch kernels here, the smoothing loop (``kernels.smoothing``)
and the mesh passes (``kernels.mesh.cell``):

* ``paper_block``: the paper's (1)-(5). Each method is a choice, for base
  nodes and apex separately, of where the new node starts (the node itself or
  the centroid of its assigned face) and whether ``σ ν_k`` is added (docs/spec.md §1.3).
* ``getme_block``: decomposition GETMe (docs/spec.md §1.4): every tet of the cell's
  decomposition takes a classic tetrahedral GETMe step, each real node moves
  to the mean of its images. ``getme_rule`` is the same rule on one element, for the
  passes that work cell by cell (GETMe sequential, the invalid-cell reset).

The per-lane formulas (``face_nu``, ``tet_step``, ``geometry.scaled_normal``) are shared.
"""

from __future__ import annotations

import math

from numba import njit, prange

from . import blocks
from .decomposition import CENTER_CENTROID, center, subset_centroid, tet
from .geometry import IJIT, JIT, PJIT, add, cross, like, named, point, scale, scaled_normal, sub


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
def add_sigma_normal(rows, ntab, q, sigma, unit, out, m):
    """``out`` node ``q`` ``+= σ ν_q`` on every lane, ``ν_q`` the scaled normal of node
    ``q``'s face ``n_q = (x_b - x_a) × (x_c - x_a)``, ``(a, b, c) = ntab[q]`` (docs/spec.md
    §1.2)."""
    a, b, c, o = 3 * ntab[q, 0], 3 * ntab[q, 1], 3 * ntab[q, 2], 3 * q
    for i in range(m):
        p = blocks.lane(rows, a, i)
        nrm = cross(sub(blocks.lane(rows, b, i), p), sub(blocks.lane(rows, c, i), p))
        nu = scaled_normal(nrm, unit)
        out[o, i] = out[o, i] + sigma * nu[0]
        out[o + 1, i] = out[o + 1, i] + sigma * nu[1]
        out[o + 2, i] = out[o + 2, i] + sigma * nu[2]


@njit(**JIT)
def paper_block(rows, tables, sigma, unit, out, m, base_c, base_n, apex_c, apex_n):
    """One of the paper's transformations of a block (``kernels.blocks``) into ``out`` rows.

    New node ``q``: ``origin_q + σ ν_q`` where ``origin_q`` is ``x_q`` or (flag
    ``*_c``) the centroid ``c_q`` of face q, and ``σ ν_q`` (``ν_q = n_q / sqrt|n_q|``,
    or ``/|n_q|`` if ``unit``) is added if flag ``*_n``; base nodes and apex have
    their own flags (``hepsmooth.methods.Method.node_rule``). The kernels pass the
    flags as compile-time constants so that LLVM drops the unused branches: with run-time
    flags the kernel ran 2x slower (measured).
    """
    ntab, faces, sizes = tables
    k = ntab.shape[0]
    for q in range(k):
        if q < k - 1:
            from_centroid, add_normal = base_c, base_n
        else:
            from_centroid, add_normal = apex_c, apex_n
        if from_centroid:
            blocks.subset_sum(rows, faces[q], sizes[q], out, 3 * q, m)
        else:
            blocks.copy_node(rows, 3 * q, out, 3 * q, m)
        if add_normal:
            add_sigma_normal(rows, ntab, q, sigma, unit, out, m)


@njit(**IJIT)
def face_nu(a, b, c):
    """``ν = n / sqrt|n|`` of the face ``(a, b, c)``, ``n = (b - a) × (c - a)`` (docs/spec.md
    §1.2).

    For the face opposite a vertex of a positively oriented tet, listed as in
    :func:`tet_step`, ``n`` points inward: towards that vertex.
    """
    return scaled_normal(cross(sub(b, a), sub(c, a)), False)


@njit(**IJIT)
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
def getme_block(rows, tables, sigma, out, m):
    """Decomposition GETMe (``getme_rule``) of a block into ``out`` rows, bit for bit.

    ``out`` has rows for the virtual nodes too: their moves are summed there and dropped.
    """
    tets, images = tables[2], tables[3]
    k = images.shape[0]
    for r in range(out.shape[0]):
        for i in range(m):
            out[r, i] = like(sigma, 0.0)
    for t in range(tets.shape[0]):
        r = blocks.tet_rows(tets, t)
        a, b, c, d = r
        for i in range(m):
            p0, p1, p2, p3 = blocks.tet_lanes(rows, r, i)
            _add_lane(out, a, i, face_nu(p1, p3, p2))
            _add_lane(out, b, i, face_nu(p0, p2, p3))
            _add_lane(out, c, i, face_nu(p0, p3, p1))
            _add_lane(out, d, i, face_nu(p0, p1, p2))
    for j in range(k):
        s = sigma / like(sigma, images[j])
        for r in range(3 * j, 3 * j + 3):
            for i in range(m):
                out[r, i] = rows[r, i] + s * out[r, i]


@njit(**IJIT)
def _add_lane(out, r, i, v):
    out[r, i] += v[0]
    out[r + 1, i] += v[1]
    out[r + 2, i] += v[2]


@njit(**PJIT)
def count_all_nonfinite(X):
    """Number of NaN/inf coordinates in the batch ``X (N, k, 3)`` (a read-only pass)."""
    bad = 0
    for e in prange(X.shape[0]):
        for j in range(X.shape[1]):
            for d in range(3):
                bad += not math.isfinite(X[e, j, d])
    return bad


def make_transform(node_rule, name):
    """The batch kernel of a transformation: ``kernel(X, tables, sigma, unit, out) -> number
    of non-finite input coordinates``.

    ``node_rule``: ``None`` for decomposition GETMe (``getme_block``), or one of the
    paper's ``(base_c, base_n, apex_c, apex_n)`` compiled in (``paper_block``); ``name``
    names the kernel in numba's cache. SIMD across elements (``kernels.blocks``). ``out``
    may be ``X`` itself: each block is read before it is written. The non-finite count is
    taken while a block is in cache, which is free, where a separate ``np.isfinite`` pass
    cost a third of the kernel time.
    """
    GETME = node_rule is None
    BC, BN, AC, AN = (False,) * 4 if GETME else node_rule

    def kernel(X, tables, sigma, unit, out):
        n, k = X.shape[0], X.shape[1]
        bad = 0
        for b in prange(blocks.n_blocks(n)):
            start, m = blocks.block_span(b, n)
            rows = blocks.scratch(k, X.dtype)  # per block, not per element
            new = blocks.scratch(k, X.dtype)
            blocks.load(X, start, m, rows)
            bad += blocks.count_nonfinite(rows, k, m)
            if GETME:
                blocks.centroid_center(rows, k, tables[0], tables[1], m)
                getme_block(rows, tables, sigma, new, m)
            else:
                paper_block(rows, tables, sigma, unit, new, m, BC, BN, AC, AN)
            blocks.store(new, k, out, start, m)
        return bad

    return njit(**PJIT)(named(kernel, "transform_" + name.replace("-", "_")))
