"""Batched quality kernels over ``(N, k, 3)`` arrays of the element families.

An element has ``n`` base nodes ``b_0 .. b_{n-1}`` and ``k - n`` apexes after them:
one for an n-gonal pyramid (``k = n + 1``), two for a bipyramid (``k = n + 2``: top
apex ``n``, bottom apex ``n + 1``). Kernels that need the base receive ``n``
explicitly; the decomposition kernels read tables only.

All loops are ``prange`` over elements; each element is independent, so the
results are identical for any thread count.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import blocks
from .decomposition import center, node_centroid, vertex
from .geometry import (
    IJIT,
    JIT,
    PJIT,
    cross,
    dot,
    like,
    named,
    norm,
    point,
    scale,
    sub,
    tet_energy,
    tet_mean_ratio,
    tet_volume6,
)

# Per-tet measures reduced by the ``REDUCERS`` kernels.
ENERGY = 0
MEAN_RATIO = 1
MIN_VOLUME6 = 2
VOLUME = 3


@njit(**IJIT)
def _tet_measure(p0, p1, p2, p3, measure):
    if measure == ENERGY:
        return tet_energy(p0, p1, p2, p3)
    if measure == MEAN_RATIO:
        return tet_mean_ratio(p0, p1, p2, p3)
    return tet_volume6(p0, p1, p2, p3)


def make_reducer(measure):
    """A kernel reducing one per-tet measure over each element's decomposition tets.

    ``kernel(X, virt, vsize, tets, mode, centers, out)`` writes ``out (N,)``.
    ``measure``: ``ENERGY`` or ``MEAN_RATIO`` (mean over the tets: paper
    Theorem 2.1 and §4.3), ``MIN_VOLUME6`` (smallest 6 × tet volume), ``VOLUME``
    (sum of tet volumes). SIMD across elements (``kernels.blocks``): each tet of the
    table is one loop over the block. The measure is a compile-time constant: a
    runtime switch made these kernels 3-5x slower.
    """

    def kernel(X, virt, vsize, tets, mode, centers, out):
        n, k, n_tets = X.shape[0], X.shape[1], tets.shape[0]
        for b in prange(blocks.n_blocks(n)):
            start, m = blocks.block_span(b, n)
            rows = blocks.scratch(k, X.dtype)  # per block, not per element
            acc = np.empty(blocks.BLOCK, dtype=X.dtype)
            blocks.load(X, start, m, rows)
            blocks.load_center(rows, k, virt, vsize, mode, centers, start, m)
            first = like(acc[0], math.inf if measure == MIN_VOLUME6 else 0.0)
            for i in range(m):
                acc[i] = first
            for t in range(n_tets):
                r = blocks.tet_rows(tets, t)
                for i in range(m):
                    p0, p1, p2, p3 = blocks.tet_lanes(rows, r, i)
                    v = _tet_measure(p0, p1, p2, p3, measure)
                    acc[i] = min(acc[i], v) if measure == MIN_VOLUME6 else acc[i] + v
            for i in range(m):
                if measure == ENERGY or measure == MEAN_RATIO:
                    out[start + i] = acc[i] / like(acc[0], n_tets)
                elif measure == VOLUME:
                    out[start + i] = acc[i] / like(acc[0], 6.0)
                else:
                    out[start + i] = acc[i]

    return njit(**PJIT)(named(kernel, f"reduce_{measure}"))


REDUCERS = {
    name: make_reducer(code)
    for name, code in (
        ("ENERGY", ENERGY),
        ("MEAN_RATIO", MEAN_RATIO),
        ("MIN_VOLUME6", MIN_VOLUME6),
        ("VOLUME", VOLUME),
    )
}


@njit(**PJIT)
def decompose(X, virt, vsize, tets, mode, centers, out):
    """Decomposition tets into ``out (N, T, 4, 3)``."""
    for e in prange(X.shape[0]):
        c = center(X, e, virt, vsize, mode, centers)
        for t in range(tets.shape[0]):
            for j in range(4):
                p = vertex(X, e, tets[t, j], c)
                out[e, t, j, 0] = p[0]
                out[e, t, j, 1] = p[1]
                out[e, t, j, 2] = p[2]


@njit(**PJIT)
def diagonal_centers(X, n, out):
    """Least-squares point nearest to the long diagonals ``b_i b_{i+n/2}`` (even base size n).

    Solves ``(Σ P_i) x = Σ P_i b_i`` with ``P_i = I - d_i d_i^T`` (``d_i`` unit
    direction of diagonal ``i``). Falls back to the base centroid when the
    system is singular (all diagonals parallel or of zero length).
    """
    half = n // 2
    for e in prange(X.shape[0]):
        m00 = m01 = m02 = m11 = m12 = m22 = 0.0
        r0 = r1 = r2 = 0.0
        for i in range(half):
            p = point(X, e, i)
            d = sub(point(X, e, i + half), p)
            dd = dot(d, d)
            if dd == 0.0:
                continue
            inv = 1.0 / dd
            # P = I - d d^T / |d|^2
            p00 = 1.0 - d[0] * d[0] * inv
            p01 = -d[0] * d[1] * inv
            p02 = -d[0] * d[2] * inv
            p11 = 1.0 - d[1] * d[1] * inv
            p12 = -d[1] * d[2] * inv
            p22 = 1.0 - d[2] * d[2] * inv
            m00 += p00
            m01 += p01
            m02 += p02
            m11 += p11
            m12 += p12
            m22 += p22
            r0 += p00 * p[0] + p01 * p[1] + p02 * p[2]
            r1 += p01 * p[0] + p11 * p[1] + p12 * p[2]
            r2 += p02 * p[0] + p12 * p[1] + p22 * p[2]
        # Cramer's rule on the symmetric 3x3 system.
        c0 = (m11 * m22 - m12 * m12, m02 * m12 - m01 * m22, m01 * m12 - m02 * m11)
        det = m00 * c0[0] + m01 * c0[1] + m02 * c0[2]
        trace = m00 + m11 + m22
        if not abs(det) > 1e-12 * trace * trace * trace:
            g = node_centroid(X, e, n)
            out[e, 0] = g[0]
            out[e, 1] = g[1]
            out[e, 2] = g[2]
            continue
        c1 = (c0[1], m00 * m22 - m02 * m02, m02 * m01 - m00 * m12)
        c2 = (c0[2], c1[2], m00 * m11 - m01 * m01)
        r = (r0, r1, r2)
        out[e, 0] = dot(c0, r) / det
        out[e, 1] = dot(c1, r) / det
        out[e, 2] = dot(c2, r) / det


# --- regularity (docs/spec.md §2.4) -------------------------------------------------


@njit(**JIT)
def _smallest_eigvec(m00, m01, m02, m11, m12, m22):
    """Unit eigenvector of the smallest eigenvalue of a symmetric PSD 3x3 matrix.

    Closed-form eigenvalue (trigonometric method), then the largest cross
    product of two rows of ``M - λ I`` as the eigenvector.
    """
    q = (m00 + m11 + m22) / 3.0
    p1 = m01 * m01 + m02 * m02 + m12 * m12
    a00 = m00 - q
    a11 = m11 - q
    a22 = m22 - q
    p2 = a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    if p == 0.0:  # M = q I: every direction is an eigenvector
        return (0.0, 0.0, 1.0)
    # B = (M - q I) / p; r = det(B) / 2
    b00 = a00 / p
    b11 = a11 / p
    b22 = a22 / p
    b01 = m01 / p
    b02 = m02 / p
    b12 = m12 / p
    detb = (
        b00 * (b11 * b22 - b12 * b12)
        - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02)
    )
    r = min(max(detb / 2.0, -1.0), 1.0)
    phi = math.acos(r) / 3.0
    lam = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    r0 = (m00 - lam, m01, m02)
    r1 = (m01, m11 - lam, m12)
    r2 = (m02, m12, m22 - lam)
    best = cross(r0, r1)
    bn = dot(best, best)
    v = cross(r0, r2)
    vn = dot(v, v)
    if vn > bn:
        best, bn = v, vn
    v = cross(r1, r2)
    vn = dot(v, v)
    if vn > bn:
        best, bn = v, vn
    if bn == 0.0:  # rank <= 1: the plane is not unique; any normal of row 0 works
        return (0.0, 0.0, 1.0)
    s = 1.0 / math.sqrt(bn)
    return (best[0] * s, best[1] * s, best[2] * s)


@njit(**JIT)
def _next(i, n):
    """``(i + 1) mod n`` for ``0 <= i < n``; a compare is much cheaper than ``%`` here."""
    j = i + 1
    return j if j < n else j - n


@njit(**JIT)
def _cv(s2, mean, m):
    """Coefficient of variation (population std / mean) from the squared deviations ``s2``."""
    return math.sqrt(s2 / m) / mean if mean > 0.0 else math.inf


#: Rows of ``edge_rows``' result: the four measures and the mean base edge, then scratch.
EDGE_ROWS = 11


@njit(**JIT)
def _edge_pass(rows, k, n, res, m, first):
    """Sum the base edges ``b_i b_{i+1}``, short diagonals ``b_i b_{i+2}`` and lateral edges
    ``b_i x_j`` of every lane into rows 5, 6, 7 of ``res`` (``first``), or their squared
    deviations from the means in rows 0, 1, 2 into rows 8, 9, 10."""
    o = 5 if first else 8
    for r in range(o, o + 3):
        for i in range(m):
            res[r, i] = 0.0
    for b in range(n):
        b1 = _next(b, n)
        rb, r1, r2 = 3 * b, 3 * b1, 3 * _next(b1, n)
        for i in range(m):
            p = blocks.lane(rows, rb, i)
            le = norm(sub(blocks.lane(rows, r1, i), p))
            ld = norm(sub(blocks.lane(rows, r2, i), p))
            if first:
                res[5, i] += le
                res[6, i] += ld
            else:
                res[8, i] += (le - res[0, i]) ** 2
                res[9, i] += (ld - res[1, i]) ** 2
        for j in range(n, k):
            for i in range(m):
                ll = norm(sub(blocks.lane(rows, 3 * j, i), blocks.lane(rows, rb, i)))
                if first:
                    res[7, i] += ll
                else:
                    res[10, i] += (ll - res[2, i]) ** 2


@njit(**JIT)
def edge_rows(rows, k, n, target_ratio, res, m):
    """The first four docs/spec.md §2.4 measures of every lane of a block, into ``res``
    (``EDGE_ROWS`` rows): rows 0-3 base-edge CV, short-diagonal CV, lateral-edge CV
    (over all ``n (k - n)`` lateral edges ``b_i x_j``, both apexes of a bipyramid), ratio
    deviation; row 4 the mean base edge; all ``inf`` for a collapsed base. ``n``: base
    size, nodes ``n .. k-1`` the apexes. Two passes (means, then squared deviations)
    keep small CVs accurate to rounding."""
    lateral = n * (k - n)
    _edge_pass(rows, k, n, res, m, True)
    for i in range(m):
        res[0, i] = res[5, i] / n
        res[1, i] = res[6, i] / n
        res[2, i] = res[7, i] / lateral
    _edge_pass(rows, k, n, res, m, False)
    for i in range(m):
        me, md, ml = res[0, i], res[1, i], res[2, i]
        if me > 0.0:
            res[0, i] = _cv(res[8, i], me, n)
            res[1, i] = _cv(res[9, i], md, n)
            res[2, i] = _cv(res[10, i], ml, lateral)
            res[3, i] = abs(md / me / target_ratio - 1.0)
        else:
            res[0, i] = res[1, i] = res[2, i] = res[3, i] = math.inf
        res[4, i] = me


@njit(**JIT)
def _apex_offset(X, e, j, c, nrm):
    """Distance of apex ``j``'s projection onto the plane ``(c, nrm)`` from ``c``."""
    ac = sub(point(X, e, j), c)
    return norm(sub(ac, scale(nrm, dot(ac, nrm))))


@njit(**JIT)
def plane_measures(X, e, n, mean_edge):
    """Base planarity and apex offset of element ``e`` (docs/spec.md §2.4), relative to
    ``mean_edge``; ``n``: base size, the apex offset is the largest over the apexes
    ``n .. k-1``."""
    if not mean_edge > 0.0:
        return (math.inf, math.inf)
    # Best-fit plane of the base: centroid and smallest principal axis.
    c = node_centroid(X, e, n)
    m00 = m01 = m02 = m11 = m12 = m22 = 0.0
    for i in range(n):
        d = sub(point(X, e, i), c)
        m00 += d[0] * d[0]
        m01 += d[0] * d[1]
        m02 += d[0] * d[2]
        m11 += d[1] * d[1]
        m12 += d[1] * d[2]
        m22 += d[2] * d[2]
    nrm = _smallest_eigvec(m00, m01, m02, m11, m12, m22)
    dist = 0.0
    for i in range(n):
        dist = max(dist, abs(dot(sub(point(X, e, i), c), nrm)))
    off = _apex_offset(X, e, n, c, nrm)
    for j in range(n + 1, X.shape[1]):
        off = max(off, _apex_offset(X, e, j, c, nrm))
    return (dist / mean_edge, off / mean_edge)


@njit(**PJIT)
def regularity(X, n, target_ratio, out):
    """docs/spec.md §2.4 measures per element (base size ``n``) into ``out (N, 6)``.

    Columns: base-edge CV, short-diagonal CV, lateral-edge CV (over every apex),
    ``|mean short diagonal / mean base edge / target_ratio - 1|``, base planarity,
    apex offset (largest over the apexes; last two relative to the mean base edge). The
    edge measures run SIMD across a block (``edge_rows``); the plane measures per element
    (their eigenvector needs ``acos``/``cos``, scalar library calls).
    """
    k = X.shape[1]
    for b in prange(blocks.n_blocks(X.shape[0])):
        start, m = blocks.block_span(b, X.shape[0])
        rows = blocks.scratch(k, X.dtype)
        res = np.empty((EDGE_ROWS, blocks.BLOCK), dtype=np.float64)
        blocks.load(X, start, m, rows)
        edge_rows(rows, k, n, target_ratio, res, m)
        for i in range(m):
            for j in range(4):
                out[start + i, j] = res[j, i]
            out[start + i, 4], out[start + i, 5] = plane_measures(X, start + i, n, res[4, i])


@njit(**JIT)
def pyramid_volume6(X, e, n):
    """Six times the signed volume of element ``e`` with base size ``n`` (docs/spec.md §1).

    Top tets ``(b_i, b_{i+1}, c, a)`` over apex ``n``, and for a bipyramid (``k = n + 2``)
    bottom tets ``(b_{i+1}, b_i, c, a')`` under apex ``n + 1``; ``c`` = base centroid.
    """
    c = node_centroid(X, e, n)
    a = point(X, e, n)
    s = 0.0
    for i in range(n):
        s += tet_volume6(point(X, e, i), point(X, e, _next(i, n)), c, a)
    if X.shape[1] > n + 1:
        a = point(X, e, n + 1)
        for i in range(n):
            s += tet_volume6(point(X, e, _next(i, n)), point(X, e, i), c, a)
    return s
