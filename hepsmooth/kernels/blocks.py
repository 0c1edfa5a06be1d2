"""The block layout: element kernels that run SIMD across elements.

A kernel over ``(N, k, 3)`` elements works on blocks of :data:`BLOCK` elements. Each
block is first transposed into coordinate-major *rows*, ``rows[3 j + d, i]`` =
coordinate ``d`` of node ``j`` of element ``start + i``; the arithmetic then runs in
loops whose innermost index is ``i``, over the block, which LLVM turns into packed
(SIMD) instructions, one element per lane; the result is transposed back. Row
``3 k .. 3 k + 2`` holds the decomposition's virtual node (the BDAMe base centre),
so that a decomposition tet's four nodes are four row triples wherever they come from.

The per-element arithmetic is the scalar code of ``geometry``/``transforms``, called on
the lanes: one implementation of each formula for the block kernels, the mesh passes
and the references' cross-checks. What it takes to vectorize, each measured on
numba 0.68 (one of them missing and the loop stays scalar):

* ``error_model="numpy"`` (``jit.JIT``): the default model branches on every division;
* indices LLVM can prove non-negative: ``rows[r, i]`` with ``i`` from ``range`` (numba's
  wraparound of a negative index is a branch per access; for the table-driven ``r`` it
  is loop-invariant and hoisted). No array views in the loops either: each view costs an
  atomic reference count, which made a row copy 20x slower than the copy itself;
* no libm call in the loop (``floatmath.cbrt``);
* a GETMe tet pass reads 12 rows and updates 12: 288 run-time alias checks, beyond
  LLVM's limits (8 and 128: ``--runtime-memory-check-threshold``,
  ``--vectorize-memory-check-threshold``), which leave the loop scalar ("too many
  memory checks needed"); ``jit.ALIAS_CHECKS`` raises both, for the process, when numba
  first compiles a hepsmooth kernel (not at import: ``jit.raise_alias_checks``).

The block size is the trade-off between the per-block overhead (transposition, table
lookups, the row views) and the scratch staying in L1: 64 elements was fastest of
32 .. 512 on 10^6 heptahedra (``benchmarks/element_ratios.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .decomposition import CENTER_GIVEN
from .floatmath import like
from .geometry import norm, sub
from .jit import IJIT, JIT

#: Elements per block (one SIMD lane each; see the module docstring).
BLOCK = 64

#: Extra columns per row: a row stride of exactly 64 doubles (512 bytes) made the
#: transposition back 1.5x slower (measured; likely 4K aliasing between the rows' loads
#: and the output's stores).
PAD = 8


@njit(**JIT)
def n_blocks(n_elements):
    return (n_elements + BLOCK - 1) // BLOCK


@njit(**JIT)
def block_span(block, n_elements):
    """First element and number of elements of block ``block``."""
    start = block * BLOCK
    return start, min(BLOCK, n_elements - start)


@njit(**JIT)
def scratch(k, dtype):
    """Rows for ``k`` nodes and the virtual one: ``(3 (k + 1), BLOCK + PAD)``."""
    return node_rows(k + 1, dtype)


@njit(**JIT)
def node_rows(nodes, dtype):
    """Rows for ``nodes`` nodes (real and virtual): ``(3 nodes, BLOCK + PAD)``."""
    return np.empty((3 * nodes, BLOCK + PAD), dtype=dtype)


@njit(**IJIT)
def _load_element(X, e, rows, i):
    for j in range(X.shape[1]):
        for d in range(3):
            rows[3 * j + d, i] = X[e, j, d]


@njit(**IJIT)
def _store_element(rows, k, out, e, i):
    for j in range(k):
        for d in range(3):
            out[e, j, d] = rows[3 * j + d, i]


@njit(**JIT)
def load(X, start, m, rows):
    """Transpose elements ``start .. start + m - 1`` of ``X (N, k, 3)`` into ``rows``.

    Element-major reads, contiguous in ``X``: faster than row-major (gathers) and than
    flat 1-D indexing (measured, 10^5 heptahedra in cache, one thread).
    """
    for i in range(m):
        _load_element(X, start + i, rows, i)


@njit(**JIT)
def gather(X, index, start, m, rows):
    """``load`` of the elements ``X[index[start : start + m]]``."""
    for i in range(m):
        _load_element(X, index[start + i], rows, i)


@njit(**JIT)
def store(rows, k, out, start, m):
    """Transpose the first ``3 k`` rows back into ``out[start : start + m]``."""
    for i in range(m):
        _store_element(rows, k, out, start + i, i)


@njit(**JIT)
def scatter(rows, k, out, index, start, m):
    """``store`` into the elements ``out[index[start : start + m]]``."""
    for i in range(m):
        _store_element(rows, k, out, index[start + i], i)


@njit(**JIT)
def gather_cells(P, cptr, cnodes, first, m, k, rows):
    """``load`` of the ``k`` nodes of the mesh cells ``first .. first + m - 1`` from the
    point array ``P (P, 3)`` (cell ``c``'s nodes ``cnodes[cptr[c] : cptr[c] + k]``)."""
    for i in range(m):
        s0 = cptr[first + i]
        for j in range(k):
            p = cnodes[s0 + j]
            for d in range(3):
                rows[3 * j + d, i] = P[p, d]


@njit(**JIT)
def store_slots(rows, k, Y, cptr, first, m):
    """Each lane's ``k`` nodes into its cell's slots ``Y[cptr[c] : cptr[c] + k]``."""
    for i in range(m):
        s0 = cptr[first + i]
        for j in range(k):
            for d in range(3):
                Y[s0 + j, d] = rows[3 * j + d, i]


@njit(**JIT)
def count_nonfinite(rows, k, m):
    """NaN/inf coordinates among the first ``3 k`` rows (read while they are in cache)."""
    bad = 0
    for r in range(3 * k):
        for i in range(m):
            bad += not math.isfinite(rows[r, i])
    return bad


@njit(**IJIT)
def lane(rows, r, i):
    """The point in rows ``r, r + 1, r + 2`` (node ``r // 3``) of lane ``i``, as a tuple."""
    return (rows[r, i], rows[r + 1, i], rows[r + 2, i])


@njit(**IJIT)
def tet_rows(tets, t):
    """First rows of the four nodes of tet ``t`` of a table ``tets (T, 4)``."""
    return 3 * tets[t, 0], 3 * tets[t, 1], 3 * tets[t, 2], 3 * tets[t, 3]


@njit(**IJIT)
def tet_lanes(rows, r, i):
    """The tet whose nodes start at the rows ``r`` (``tet_rows``) in lane ``i``: 4 points."""
    return lane(rows, r[0], i), lane(rows, r[1], i), lane(rows, r[2], i), lane(rows, r[3], i)


@njit(**JIT)
def copy_node(src, r, dst, t, m):
    """Rows ``r .. r + 2`` of ``src`` into rows ``t .. t + 2`` of ``dst``."""
    for d in range(3):
        for i in range(m):
            dst[t + d, i] = src[r + d, i]


@njit(**JIT)
def subset_sum(rows, nodes, size, dst, t, m):
    """Rows ``t .. t + 2`` of ``dst`` = vertex centroid of the nodes ``nodes[:size]`` (a
    padded table row), summed in the order of ``decomposition.subset_centroid``."""
    for d in range(3):
        r = 3 * nodes[0] + d
        for i in range(m):
            dst[t + d, i] = rows[r, i]
        for s in range(1, size):
            r = 3 * nodes[s] + d
            for i in range(m):
                dst[t + d, i] += rows[r, i]
        inv = like(dst[t, 0], size)
        for i in range(m):
            dst[t + d, i] = dst[t + d, i] / inv


@njit(**JIT)
def load_center(rows, k, virt, vsize, mode, centers, start, m):
    """The virtual node into rows ``3 k ..``: ``centers[start + i]`` (``mode ==
    CENTER_GIVEN``), else the centroid of its node subset, else node 0 (unused)."""
    if mode != CENTER_GIVEN:
        centroid_center(rows, k, virt, vsize, m)
        return
    for d in range(3):
        for i in range(m):
            rows[3 * k + d, i] = centers[start + i, d]


@njit(**JIT)
def centroid_center(rows, k, virt, vsize, m):
    """The virtual node into rows ``3 k ..``: the centroid of its node subset, or node 0
    (unused) for a decomposition without virtual node (``decomposition.center``)."""
    if vsize[0] == 0:
        copy_node(rows, 0, rows, 3 * k, m)
    else:
        subset_sum(rows, virt[0], vsize[0], rows, 3 * k, m)


@njit(**JIT)
def centroid_and_mean_edge(rows, k, edges, tmp, t, m):
    """Rows ``t .. t + 2`` of ``tmp``: each lane's vertex centroid of nodes ``0 .. k-1``
    (``decomposition.node_centroid``'s order), row ``t + 3``: its mean edge length over
    ``edges (E, 2)`` (``decomposition.mean_edge``'s order)."""
    for d in range(3):
        for i in range(m):
            tmp[t + d, i] = 0.0
        for j in range(k):
            for i in range(m):
                tmp[t + d, i] += rows[3 * j + d, i]
        for i in range(m):
            tmp[t + d, i] = tmp[t + d, i] / k
    for i in range(m):
        tmp[t + 3, i] = 0.0
    for a in range(edges.shape[0]):
        ra, rb = 3 * edges[a, 0], 3 * edges[a, 1]
        for i in range(m):
            tmp[t + 3, i] += norm(sub(lane(rows, ra, i), lane(rows, rb, i)))
    for i in range(m):
        tmp[t + 3, i] = tmp[t + 3, i] / edges.shape[0]


@njit(**JIT)
def size_ratio(rows, new, k, edges, tmp, m):
    """Centroids and mean edges of ``rows`` (``tmp`` rows 0-3) and of ``new`` (rows 4-7),
    then row 3 := old / new mean edge (1 where the new one is 0): what the smoothing
    loop's normalization and the mesh transform's scaling both need."""
    centroid_and_mean_edge(rows, k, edges, tmp, 0, m)
    centroid_and_mean_edge(new, k, edges, tmp, 4, m)
    for i in range(m):
        tmp[3, i] = tmp[3, i] / tmp[7, i] if tmp[7, i] > 0.0 else 1.0


@njit(**JIT)
def add_virtual(rows, K, NV, VIRT, VSIZE, m):
    """Virtual nodes ``K .. K + NV - 1`` (centroids of the real nodes ``VIRT[v, :VSIZE[v]]``)
    into their rows."""
    for v in range(NV):
        subset_sum(rows, VIRT[v], VSIZE[v], rows, 3 * (K + v), m)
