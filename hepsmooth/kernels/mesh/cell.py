"""Per-cell-type passes of mesh smoothing (docs/spec.md §4): quality, energy, GETMe step.

The parallel passes (``evaluate_blocks``, ``getme_blocks``, ``energy_cells``) take a
type's tables ``TAB`` as an argument: one compilation serves every type, and blocks of
cells amortize the table reads (``kernels.blocks``). The per-cell helpers (``quality``,
``transform``) are also inlined with constant tables by the passes that visit cells of
any type (``kernels.mesh.dispatch``).

A cell's decomposition may have several virtual nodes (face centroids, cell
centroid): the kernels copy the cell into a per-chunk scratch *extended element*
``ext (1, EXT, 3)``, real nodes first, virtual nodes after them, and index its
tets there (a plain tet, which has no virtual node, keeps its four nodes in
registers instead: ``getme_tets``, ``evaluate_tets``). Quality is the normalized
mean ratio ``q / q_max(type)``; a cell is valid when every decomposition tet has a
positive mean ratio (``tet_mean_ratio`` is 0 for ``det <= 0``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .. import blocks
from ..decomposition import mean_edge, node_centroid
from ..floatmath import cbrt, like
from ..geometry import (
    JIT,
    PJIT,
    add,
    dot,
    named,
    norm,
    point,
    sub,
    tet_energy,
    tet_mean_ratio,
    triple,
)
from ..transforms import getme_block, getme_rule, tet_step
from . import NO_FRAMES
from .frames import rows_from_frame, rows_to_frame, size_goal

# --- shared per-cell helpers -------------------------------------------------------------


@njit(**JIT)
def load_real(P, cptr, cnodes, c, ext):
    """Copy cell ``c``'s nodes into ``ext[0, :k]``; returns ``k``."""
    start = cptr[c]
    k = cptr[c + 1] - start
    for j in range(k):
        n = cnodes[start + j]
        ext[0, j, 0] = P[n, 0]
        ext[0, j, 1] = P[n, 1]
        ext[0, j, 2] = P[n, 2]
    return k


@njit(**JIT)
def load_moved(P, cptr, cnodes, c, s, x, y, z, ext):
    """Cell ``c``'s nodes into ``ext[0, :k]`` with the node of slot ``s`` at ``(x, y, z)``
    (a trial move of one node); returns ``k``."""
    k = load_real(P, cptr, cnodes, c, ext)
    local = s - cptr[c]
    ext[0, local, 0] = x
    ext[0, local, 1] = y
    ext[0, local, 2] = z
    return k


@njit(**JIT)
def scale_and_relax(ext, out, k, edges, relaxation, goal):
    """Scale ``out[0, :k]`` about its vertex centroid to the mean edge length ``goal`` (``0``:
    ``ext``'s own), then relax.

    docs/spec.md §4 step 1: ``x'' = (1 - ρ) x + ρ x'`` with ``x`` the old nodes ``ext[0, :k]``.
    A collapsed transform (mean edge 0) is not scaled. ``goal``: ``frames.size_goal``.
    """
    l_old = goal if goal > 0.0 else mean_edge(ext, 0, edges)
    l_new = mean_edge(out, 0, edges)
    s = l_old / l_new if l_new > 0.0 else 1.0
    c = node_centroid(out, 0, k)
    for j in range(k):
        y = relaxed(point(ext, 0, j), point(out, 0, j), c, s, relaxation)
        out[0, j, 0] = y[0]
        out[0, j, 1] = y[1]
        out[0, j, 2] = y[2]


@njit(**JIT)
def weight(q, eta):
    """Averaging weight ``(1 - q)^η`` (docs/spec.md §4 step 2): exactly 1 for ``η = 0``, ``1 - q >=
    0``."""
    if eta == 0.0:
        return 1.0
    return max(1.0 - q, 0.0) ** eta


# --- tetrahedra in registers ---------------------------------------------------------------
#
# Tets have no virtual node, so a tet's pass can keep its four nodes in registers
# instead of the scratch arrays ``ext``/``out`` of the general cell pass: measured
# 3x faster GETMe and quality passes on a 72 000-tet mesh, bit-identical results
# (tests/mesh/test_passes.py compares the two paths).

#: Edges of a tet in the order ``tet_mean_edge`` sums them (the sorted pairs).
TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


@njit(**JIT)
def node_point(P, n):
    """Node ``n`` of the point array ``P (P, 3)``, as a tuple."""
    return (P[n, 0], P[n, 1], P[n, 2])


@njit(**JIT)
def load_tet(P, cnodes, s0):
    """The four nodes of the tet whose slots start at ``s0``, as tuples."""
    return (
        node_point(P, cnodes[s0]),
        node_point(P, cnodes[s0 + 1]),
        node_point(P, cnodes[s0 + 2]),
        node_point(P, cnodes[s0 + 3]),
    )


@njit(**JIT)
def tet_mean_edge(t):
    """Mean edge length of the tet ``t`` (four points), edges in ``TET_EDGES`` order."""
    p0, p1, p2, p3 = t
    total = 0.0 + norm(sub(p0, p1))
    total += norm(sub(p0, p2))
    total += norm(sub(p0, p3))
    total += norm(sub(p1, p2))
    total += norm(sub(p1, p3))
    total += norm(sub(p2, p3))
    return total / 6.0


@njit(**JIT)
def relaxed(x, y, c, s, relaxation):
    """``(1 - ρ) x + ρ (c + s (y - c))``: one node of ``scale_and_relax``."""
    a = 1.0 - relaxation
    return (
        a * x[0] + relaxation * (c[0] + s * (y[0] - c[0])),
        a * x[1] + relaxation * (c[1] + s * (y[1] - c[1])),
        a * x[2] + relaxation * (c[2] + s * (y[2] - c[2])),
    )


@njit(**JIT)
def tet_transform(t, sigma, relaxation, goal):
    """docs/spec.md §4 step 1 of the tet ``t`` (four points): GETMe, scaling (to the mean edge
    length ``goal``, ``0``: the tet's own), relaxation."""
    q = tet_step(t[0], t[1], t[2], t[3], sigma)
    l_new = tet_mean_edge(q)
    l_old = goal if goal > 0.0 else tet_mean_edge(t)
    s = l_old / l_new if l_new > 0.0 else 1.0
    c = (
        (0.0 + q[0][0] + q[1][0] + q[2][0] + q[3][0]) / 4,
        (0.0 + q[0][1] + q[1][1] + q[2][1] + q[3][1]) / 4,
        (0.0 + q[0][2] + q[1][2] + q[2][2] + q[3][2]) / 4,
    )
    return (
        relaxed(t[0], q[0], c, s, relaxation),
        relaxed(t[1], q[1], c, s, relaxation),
        relaxed(t[2], q[2], c, s, relaxation),
        relaxed(t[3], q[3], c, s, relaxation),
    )


@njit(**JIT)
def tet_to_frame(t, FR, c):
    """The tet ``t`` (four points) of cell ``c`` in its target frame (``frames.to_frame``)."""
    if FR.inverse.shape[0] == 0:
        return t
    W, o = FR.inverse, t[0]
    return (_mapped(W, c, sub(t[0], o), o), _mapped(W, c, sub(t[1], o), o),
            _mapped(W, c, sub(t[2], o), o), _mapped(W, c, sub(t[3], o), o))  # fmt: skip


@njit(**JIT)
def tet_from_frame(t, FR, c, o):
    """The tet ``t`` back from cell ``c``'s frame, about its first node ``o`` (physical)."""
    if FR.inverse.shape[0] == 0:
        return t
    W = FR.forward
    x = t[0]  # the type of the transformed points (float64 for float32 nodes)
    return (add(o, _mapped(W, c, t[0], x)), add(o, _mapped(W, c, t[1], x)),
            add(o, _mapped(W, c, t[2], x)), add(o, _mapped(W, c, t[3], x)))  # fmt: skip


@njit(**JIT)
def _mapped(M, c, v, like_point):
    """``M[c] v`` in the float type of ``like_point``."""
    x = like_point[0]
    return (
        like(x, M[c, 0, 0] * v[0] + M[c, 0, 1] * v[1] + M[c, 0, 2] * v[2]),
        like(x, M[c, 1, 0] * v[0] + M[c, 1, 1] * v[1] + M[c, 1, 2] * v[2]),
        like(x, M[c, 2, 0] * v[0] + M[c, 2, 1] * v[1] + M[c, 2, 2] * v[2]),
    )


@njit(**JIT)
def store_cell(Y, s0, out, k):
    """The transformed cell ``out[0, :k]`` into the slots ``Y[s0 : s0 + k]``."""
    for j in range(k):
        Y[s0 + j, 0] = out[0, j, 0]
        Y[s0 + j, 1] = out[0, j, 1]
        Y[s0 + j, 2] = out[0, j, 2]


@njit(**JIT)
def store(Y, s, p):
    Y[s, 0] = p[0]
    Y[s, 1] = p[1]
    Y[s, 2] = p[2]


# --- per-type kernels --------------------------------------------------------------------
#
# Cache safety: numba keys the on-disk cache of a closure on its pickled closure
# variables. A captured *dispatcher* pickles with a random uuid, so such a closure
# never hits the cache (and same-named closures compiled in different processes
# were seen to resolve to each other's code). The closures below therefore capture
# only integers, floats and arrays (the cell tables, as one ``CellTables`` record ``TAB``), call
# module-level helpers by global name, and get a unique ``__qualname__`` per type.
#
# ``TAB``: a type's tables, a ``CellTables`` record (built by
# ``hepsmooth.mesh.passes.cell_tables`` from the cell type table). A type with corners
# (``num_corners > 0``) takes its quality from them, the others from their decomposition.


class CellTables(NamedTuple):
    """The kernel tables of one cell type, read by name (``TAB.tets``). Integer arrays are
    int64, float arrays float64, all read-only and C-contiguous, so that every type's record
    has the same numba type and one compiled block pass serves all types."""

    num_nodes: int
    """``K``: real nodes of the type (its VTK node count)."""
    num_virtual: int
    """``NV``: virtual nodes of the decomposition (face and cell centroids); node ``K + v``
    of the extended element is virtual node ``v``."""
    virtual: np.ndarray
    """``(max(NV, 1), m)`` int64: virtual node ``v`` is the centroid of the real nodes
    ``virtual[v, :virtual_sizes[v]]`` (one unused row without virtual nodes)."""
    virtual_sizes: np.ndarray
    """``(max(NV, 1),)`` int64: real nodes averaged into each virtual node."""
    tets: np.ndarray
    """``(T, 4)`` int64: the decomposition tets, indices into the extended element (real
    nodes, then virtual ones)."""
    q_max: float
    """The mean ratio of the type's best-shaped cell (dimensionless, ``CellType.q_max``):
    normalized quality is ``q / q_max`` for the types without corners."""
    images: np.ndarray
    """``(K,)`` int64: decomposition tets per real node (GETMe averages that many images)."""
    edges: np.ndarray
    """``(E, 2)`` int64: the cell's edges, local real-node pairs (mean edge length)."""
    no_virtual: np.ndarray
    """``(1, 1)`` int64 ``[[-1]]``: ``getme_rule``'s "no virtual node" table (the virtual
    nodes are already in ``ext``)."""
    no_virtual_sizes: np.ndarray
    """``(1,)`` int64 ``[0]``: ``getme_rule``'s "no virtual node" sizes."""
    num_corners: int
    """``NC``: Jacobian corners of the type (``jacobian_corners``), 0 for none."""
    corners: np.ndarray
    """``(max(NC, 1), 4)`` int64: corner tets ``(c, a, b, d)``, local real nodes; each must
    be positive too (one unused row without corners)."""
    corner_targets: np.ndarray
    """``(max(NC, 1), 3, 3)`` float64: ``W^{-1}`` of each corner (``CellType.corner_targets``:
    ``W``'s columns are the corner's edge vectors in the regular cell; the corner quality is
    scale-free, so their length unit does not matter; the identity without corners)."""
    corner_target_dets: np.ndarray
    """``(max(NC, 1),)`` float64: ``det(W^{-1})`` of each corner."""


@njit(**JIT)
def add_virtual(ext, TAB):
    """Append the virtual nodes (centroids of real-node subsets) after the ``K`` real ones."""
    K, NV, VIRT, VSIZE = TAB.num_nodes, TAB.num_virtual, TAB.virtual, TAB.virtual_sizes
    for v in range(NV):
        m = VSIZE[v]
        a = VIRT[v, 0]
        sx = ext[0, a, 0]
        sy = ext[0, a, 1]
        sz = ext[0, a, 2]
        for i in range(1, m):
            a = VIRT[v, i]
            sx += ext[0, a, 0]
            sy += ext[0, a, 1]
            sz += ext[0, a, 2]
        ext[0, K + v, 0] = sx / m
        ext[0, K + v, 1] = sy / m
        ext[0, K + v, 2] = sz / m


@njit(**JIT)
def _tet(ext, TETS, i):
    return (
        point(ext, 0, TETS[i, 0]),
        point(ext, 0, TETS[i, 1]),
        point(ext, 0, TETS[i, 2]),
        point(ext, 0, TETS[i, 3]),
    )


@njit(**JIT)
def _target_column(e0, e1, e2, W, i, j):
    """Column ``j`` of ``S = [e0 e1 e2] W[i]`` (``W`` cast to the type of ``e0``)."""
    w0, w1, w2 = like(e0[0], W[i, 0, j]), like(e0[0], W[i, 1, j]), like(e0[0], W[i, 2, j])
    return (
        e0[0] * w0 + e1[0] * w1 + e2[0] * w2,
        e0[1] * w0 + e1[1] * w1 + e2[1] * w2,
        e0[2] * w0 + e1[2] * w1 + e2[2] * w2,
    )


@njit(**JIT)
def corner_quality(ext, TAB):
    """Harmonic mean over the corners of ``3 det(S)^(2/3) / ||S||_F^2``, ``S = J_k W_k^{-1}``.

    docs/spec.md §4.2. ``J_k = [x_a - x_c, x_b - x_c, x_d - x_c]`` of corner row ``k``; 0 as
    soon as one ``det J_k <= 0``. The harmonic mean (Knupp's shape metric) lies between the
    worst corner (Verdict's hexahedron shape) and the mean, and falls to 0 with any corner.
    """
    NC, CORNERS = TAB.num_corners, TAB.corners
    WINV, DETWINV = TAB.corner_targets, TAB.corner_target_dets
    inverse_sum = 0.0
    for i in range(NC):
        pc = point(ext, 0, CORNERS[i, 0])
        e0 = sub(point(ext, 0, CORNERS[i, 1]), pc)
        e1 = sub(point(ext, 0, CORNERS[i, 2]), pc)
        e2 = sub(point(ext, 0, CORNERS[i, 3]), pc)
        det = triple(e0, e1, e2)
        if not det > 0.0:
            return det * 0.0
        s0 = _target_column(e0, e1, e2, WINV, i, 0)
        s1 = _target_column(e0, e1, e2, WINV, i, 1)
        s2 = _target_column(e0, e1, e2, WINV, i, 2)
        c = cbrt(det * DETWINV[i])  # floatmath: as in corner_rows, bit for bit
        inverse_sum += (dot(s0, s0) + dot(s1, s1) + dot(s2, s2)) / (3.0 * c * c)
    return NC / inverse_sum


@njit(**JIT)
def quality(ext, TAB):
    """``(normalized quality, valid)`` of the extended element (real nodes loaded).

    Valid: every decomposition tet and every corner of ``TAB`` positive (docs/spec.md §4.1).
    Quality (§4.2): the corner quality for types with corners (``NC > 0``: square pyramids,
    wedges, hexahedra, pentagonal prisms and hexagonal prisms), else (tetrahedra, heptahedra
    and pentagonal pyramids) the mean decomposition-tet mean ratio over ``QMAX``.
    """
    add_virtual(ext, TAB)
    TETS = TAB.tets
    acc = 0.0
    worst = math.inf
    for i in range(TETS.shape[0]):
        p0, p1, p2, p3 = _tet(ext, TETS, i)
        m = tet_mean_ratio(p0, p1, p2, p3)
        acc += m
        worst = min(worst, m)
    if TAB.num_corners > 0:
        q = corner_quality(ext, TAB)
        return q, worst > 0.0 and q > 0.0
    return acc / TETS.shape[0] / TAB.q_max, worst > 0.0


@njit(**JIT)
def energy(ext, TAB):
    """Mean tet energy (docs/spec.md §2.2) of the extended element (real nodes loaded)."""
    add_virtual(ext, TAB)
    TETS = TAB.tets
    acc = 0.0
    for i in range(TETS.shape[0]):
        p0, p1, p2, p3 = _tet(ext, TETS, i)
        acc += tet_energy(p0, p1, p2, p3)
    return acc / TETS.shape[0]


@njit(**JIT)
def transform(ext, sigma, relaxation, goal, out, TAB):
    """docs/spec.md §4 step 1 of the extended element (real nodes loaded) into ``out[0, :K]``.

    Decomposition GETMe (``getme_rule``: its tables get no virtual node of their
    own, ``vsize[0] = 0``, as ours are already in ``ext``), scaling to the mean edge length
    ``goal`` (``0``: the old one) about the new vertex centroid, relaxation.
    """
    add_virtual(ext, TAB)
    rule = (TAB.no_virtual, TAB.no_virtual_sizes, TAB.tets, TAB.images)
    getme_rule(ext, 0, rule, sigma, False, out, 0)
    scale_and_relax(ext, out, TAB.num_nodes, TAB.edges, relaxation, goal)


# --- blocks of cells (kernels.blocks): SIMD across the cells of one type ------------------
#
# The same arithmetic as ``quality``/``transform`` above, bit for bit, on a block of cells
# gathered into coordinate rows (real nodes, then the virtual ones).


@njit(**JIT)
def quality_rows(rows, TAB, tmp, m):
    """Normalized quality of every lane into ``tmp[0]``, its validity (1.0 / 0.0) into
    ``tmp[1]`` (``quality`` per lane; virtual nodes already in ``rows``)."""
    TETS = TAB.tets
    for i in range(m):
        tmp[0, i] = 0.0
        tmp[1, i] = math.inf
    for t in range(TETS.shape[0]):
        r = blocks.tet_rows(TETS, t)
        for i in range(m):
            p0, p1, p2, p3 = blocks.tet_lanes(rows, r, i)
            v = tet_mean_ratio(p0, p1, p2, p3)
            tmp[0, i] += v
            tmp[1, i] = min(tmp[1, i], v)
    if TAB.num_corners > 0:
        corner_rows(rows, TAB, tmp, m)
        for i in range(m):
            tmp[1, i] = 1.0 if tmp[1, i] > 0.0 and tmp[2, i] > 0.0 else 0.0
            tmp[0, i] = tmp[2, i]
        return
    n_tets, q_max = like(tmp[0, 0], TETS.shape[0]), like(tmp[0, 0], TAB.q_max)
    for i in range(m):
        tmp[0, i] = tmp[0, i] / n_tets / q_max
        tmp[1, i] = 1.0 if tmp[1, i] > 0.0 else 0.0


@njit(**JIT)
def corner_rows(rows, TAB, tmp, m):
    """``corner_quality`` of every lane into ``tmp[2]`` (rows 3, 4: scratch). A lane's
    first corner with ``det <= 0`` decides, as the scalar early return does."""
    NC, CORNERS = TAB.num_corners, TAB.corners
    WINV, DETWINV = TAB.corner_targets, TAB.corner_target_dets
    x = tmp[0, 0]  # the data type: the tables' float64 targets are cast to it
    three = like(x, 3.0)
    for i in range(m):
        tmp[2, i] = 0.0  # sum of inverse corner qualities
        tmp[3, i] = 1.0  # 1 while no corner failed
    for c in range(NC):
        rc, ra = 3 * CORNERS[c, 0], 3 * CORNERS[c, 1]
        rb, rd = 3 * CORNERS[c, 2], 3 * CORNERS[c, 3]
        for i in range(m):
            pc = blocks.lane(rows, rc, i)
            e0 = sub(blocks.lane(rows, ra, i), pc)
            e1 = sub(blocks.lane(rows, rb, i), pc)
            e2 = sub(blocks.lane(rows, rd, i), pc)
            det = triple(e0, e1, e2)
            s0 = _target_column(e0, e1, e2, WINV, c, 0)
            s1 = _target_column(e0, e1, e2, WINV, c, 1)
            s2 = _target_column(e0, e1, e2, WINV, c, 2)
            r = cbrt(det * like(x, DETWINV[c]))
            inverse = (dot(s0, s0) + dot(s1, s1) + dot(s2, s2)) / (three * r * r)
            failed = tmp[3, i] > 0.0 and not det > 0.0
            tmp[4, i] = det * 0.0 if failed else tmp[4, i]
            tmp[3, i] = 0.0 if failed else tmp[3, i]
            tmp[2, i] += inverse
    nc = like(x, NC)
    for i in range(m):
        tmp[2, i] = nc / tmp[2, i] if tmp[3, i] > 0.0 else tmp[4, i]


@njit(**JIT)
def transform_rows(rows, sigma, relaxation, goal, new, TAB, tmp, m):
    """``transform`` of every lane (virtual nodes already in ``rows``) into ``new``."""
    K, EDGES = TAB.num_nodes, TAB.edges
    rule = (TAB.no_virtual, TAB.no_virtual_sizes, TAB.tets, TAB.images)
    getme_block(rows, rule, sigma, new, m)
    blocks.size_ratio(rows, new, K, EDGES, tmp, m)  # tmp[3]: the scale, tmp[4:7]: new centroid
    if goal > 0.0:  # aim at the target's size (frames.size_goal), not the cell's own
        g = like(tmp[0, 0], goal)
        for i in range(m):
            tmp[3, i] = g / tmp[7, i] if tmp[7, i] > 0.0 else 1.0
    a, rel = like(tmp[0, 0], 1.0 - relaxation), like(tmp[0, 0], relaxation)
    for j in range(K):
        for d in range(3):
            r = 3 * j + d
            for i in range(m):
                c = tmp[4 + d, i]
                new[r, i] = a * rows[r, i] + rel * (c + tmp[3, i] * (new[r, i] - c))


#: Scratch rows of the block passes.
TMP_ROWS = 8


# The block passes take the tables ``TAB`` as an argument, not as compile-time constants:
# one compiled pass serves every cell type (the tables' tuple has the same type for all),
# where constant tables, fully unrolled and vectorized tet by tet, took 4x longer to
# compile per type; a block amortizes the table reads over its 64 cells. They are called
# from Python with the tables (``make_cell_kernels``), not through per-type compiled
# wrappers: each wrapper cost a second of compilation (the passes' code generated again
# in its module), and a plain-jit wrapper calling a parallel pass crashed the process
# (segmentation fault on hexahedra, numba 0.68).


@njit(**PJIT)
def evaluate_blocks(P, c0, c1, cptr, cnodes, q, valid, FR, TAB):
    """Normalized quality ``q[c]`` and validity ``valid[c]`` of the cells ``c0 .. c1-1`` of
    the type whose tables are ``TAB``, SIMD across blocks of cells, each in its target frame
    (``FR``, ``kernels.mesh.frames``)."""
    n, K, NV = c1 - c0, TAB.num_nodes, TAB.num_virtual
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        rows = blocks.node_rows(K + NV, P.dtype)  # per block, not per cell
        tmp = np.empty((TMP_ROWS, blocks.BLOCK), dtype=P.dtype)
        blocks.gather_cells(P, cptr, cnodes, c0 + start, m, K, rows)
        rows_to_frame(rows, K, FR, c0 + start, m)
        blocks.add_virtual(rows, K, NV, TAB.virtual, TAB.virtual_sizes, m)
        quality_rows(rows, TAB, tmp, m)
        for i in range(m):
            q[c0 + start + i] = tmp[0, i]
            valid[c0 + start + i] = tmp[1, i] > 0.0


@njit(**PJIT)
def getme_blocks(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, FR, TAB):
    """docs/spec.md §4 step 1 for the cells ``c0 .. c1-1`` of the type whose tables are
    ``TAB``, each in its target frame (``FR``): new node positions into ``Y[slot]``, weights
    ``(1 - q)^η`` into ``w[c]``."""
    n, K, NV = c1 - c0, TAB.num_nodes, TAB.num_virtual
    goal = size_goal(FR)
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        rows = blocks.node_rows(K + NV, P.dtype)  # per block, not per cell
        new = blocks.node_rows(K + NV, P.dtype)
        tmp = np.empty((TMP_ROWS, blocks.BLOCK), dtype=P.dtype)
        blocks.gather_cells(P, cptr, cnodes, c0 + start, m, K, rows)
        rows_to_frame(rows, K, FR, c0 + start, m)
        blocks.add_virtual(rows, K, NV, TAB.virtual, TAB.virtual_sizes, m)
        transform_rows(rows, sigma, relaxation, goal, new, TAB, tmp, m)
        rows_from_frame(new, K, FR, c0 + start, m, P, cptr, cnodes)
        blocks.store_slots(new, K, Y, cptr, c0 + start, m)
        for i in range(m):
            w[c0 + start + i] = weight(q[c0 + start + i], eta)


@njit(**PJIT)
def energy_cells(P, c0, c1, cptr, cnodes, out, TAB):
    """Mean tet energy over the decomposition tets of the cells ``c0 .. c1-1`` of the type
    whose tables are ``TAB``, into ``out[c]``."""
    n, EXT = c1 - c0, TAB.num_nodes + TAB.num_virtual
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        ext = np.empty((1, EXT, 3), dtype=P.dtype)  # per block, not per cell
        for i in range(start, start + m):
            load_real(P, cptr, cnodes, c0 + i, ext)
            out[c0 + i] = energy(ext, TAB)


class CellKernels(NamedTuple):
    """Parallel passes over the cells ``c0 .. c1-1`` of one type (``make_cell_kernels``)."""

    evaluate: object
    evaluate_energy: object
    getme: object
    centroid: object = None
    """The plain Laplacian's cell step (``mixed.centroid_cells``, any type; set by
    ``hepsmooth.mesh.passes.range_kernels``)."""


def ext_size(TABS) -> int:
    """Real + virtual nodes of the largest extended element of the tables ``TABS``."""
    return max(int(tab.num_nodes) + int(tab.num_virtual) for tab in TABS)


def is_plain_tet(TAB) -> bool:
    """A type that is one tet with no virtual node (the register passes apply)."""
    edges = tuple(tuple(int(i) for i in e) for e in TAB.edges)
    one_tet = TAB.num_nodes == 4 and TAB.num_virtual == 0 and TAB.tets.shape[0] == 1
    one_tet = one_tet and TAB.num_corners == 0
    return one_tet and edges == TET_EDGES


def make_cell_kernels(TAB, name: str, registers: bool = True) -> CellKernels:
    """The passes of one cell type, for its tables ``TAB``.

    A plain tet type gets the register passes (``getme_tets``, ``evaluate_tets``, tables
    compiled in as constants, ``name`` naming them in numba's cache) unless
    ``registers=False``; every other type calls the block passes with ``TAB`` as an
    argument, so one compilation serves them all.
    """
    if registers and is_plain_tet(TAB):
        return _tet_kernels(TAB, name)

    def evaluate(P, c0, c1, cptr, cnodes, q, valid, frames=NO_FRAMES):
        """Normalized quality ``q[c]`` and validity ``valid[c]`` of cells ``c0 .. c1-1``, each
        against its target (``frames``, ``kernels.mesh.Frames``)."""
        evaluate_blocks(P, c0, c1, cptr, cnodes, q, valid, frames, TAB)

    def evaluate_energy(P, c0, c1, cptr, cnodes, out):
        """Mean tet energy over the decomposition tets of cells ``c0 .. c1-1``."""
        energy_cells(P, c0, c1, cptr, cnodes, out, TAB)

    def getme(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, frames=NO_FRAMES):
        """docs/spec.md §4 step 1 for cells ``c0 .. c1-1``, each in its target frame
        (``frames``): new node positions into ``Y[slot]``, averaging weights ``(1 - q)^η``
        into ``w[c]``."""
        getme_blocks(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, frames, TAB)

    return CellKernels(evaluate, evaluate_energy, getme)


def _tet_kernels(TAB, name: str) -> CellKernels:
    """The register passes of a plain tet type (``make_cell_kernels``)."""

    def evaluate_tets(P, c0, c1, cptr, cnodes, q, valid, FR):
        """``evaluate`` for tets, nodes in registers."""
        for c in prange(c0, c1):
            p0, p1, p2, p3 = tet_to_frame(load_tet(P, cnodes, cptr[c]), FR, c)
            m = tet_mean_ratio(p0, p1, p2, p3)
            q[c] = (0.0 + m) / 1 / TAB.q_max  # the general pass's arithmetic, bit for bit
            valid[c] = m > 0.0

    def getme_tets(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, FR):
        """``getme`` for tets, nodes in registers."""
        goal = size_goal(FR)
        for c in prange(c0, c1):
            s0 = cptr[c]
            t = load_tet(P, cnodes, s0)
            y = tet_transform(tet_to_frame(t, FR, c), sigma, relaxation, goal)
            y0, y1, y2, y3 = tet_from_frame(y, FR, c, t[0])
            store(Y, s0, y0)
            store(Y, s0 + 1, y1)
            store(Y, s0 + 2, y2)
            store(Y, s0 + 3, y3)
            w[c] = weight(q[c], eta)

    def evaluate_energy(P, c0, c1, cptr, cnodes, out):
        """Mean tet energy of cells ``c0 .. c1-1``."""
        energy_cells(P, c0, c1, cptr, cnodes, out, TAB)

    evaluate = njit(**PJIT)(named(evaluate_tets, f"evaluate_tets_{name}"))
    getme = njit(**PJIT)(named(getme_tets, f"getme_tets_{name}"))
    return CellKernels(
        lambda P, c0, c1, cptr, cnodes, q, valid, frames=NO_FRAMES: evaluate(
            P, c0, c1, cptr, cnodes, q, valid, frames
        ),
        evaluate_energy,
        lambda P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, frames=NO_FRAMES: getme(
            P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, frames
        ),
    )
