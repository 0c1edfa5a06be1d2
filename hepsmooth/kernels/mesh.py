"""Mesh passes of GETMe and the smart Laplacian (SPEC §4): numba, parallel, race-free.

Layout (built by ``hepsmooth._meshdata``), all int64 unless noted:

* cells of every supported type in one flat list, grouped by type: cell ``c``
  has type ``ctype[c]`` (index into ``cells.SMOOTH_TYPES``) and nodes
  ``cnodes[cptr[c] : cptr[c+1]]`` (VTK order). Position ``s`` in ``cnodes`` is a
  *slot*; ``slot_cell[s]`` is its cell.
* node -> slot CSR ``ns_ptr (P+1,)``, ``ns_slot``: the slots of node ``i`` are
  ``ns_slot[ns_ptr[i] : ns_ptr[i+1]]``, ascending. Node updates *gather* over
  their slots (no ``out[idx] += v`` scatter, which races in ``prange``), always
  in the same order, so results are bit-identical for any thread count.
* ``free (P,)`` bool: nodes that may move. Fixed nodes are never written.

A cell's decomposition (``cells.cell_decomposition``) may have several virtual
nodes (face centroids, cell centroid): the kernels copy the cell into a per-chunk
scratch *extended element* ``ext (1, EXT, 3)``, real nodes first, virtual nodes
after them, and index its tets there (tets, which have no virtual node, keep their
four nodes in registers instead: ``getme_tets``, ``evaluate_tets``). Quality is the
normalized mean ratio ``q / q_max(type)``; a cell is valid when every decomposition
tet has a positive mean ratio (``tet_mean_ratio`` is 0 for ``det <= 0``).

Every cell type gets its own compiled passes (``make_cell_kernels``) with its
tables frozen in as constants: against one kernel reading stacked tables at run
time, that made the quality pass 6.5x faster (measured on 86 400 pyramids, one
thread), because LLVM then unrolls the tet loops and folds the indices. The
passes over arbitrary cells (reset, Laplacian, sequential) branch on the type
(``quality_any``, ``transform_any``), each branch with its type's constants.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..cells import Q_MAX, SMOOTH_TYPES, cell_decomposition, cell_edges
from .decomposition import chunk_range, mean_edge, n_chunks, node_centroid
from .geometry import JIT, PJIT, named, norm, point, sub, tet_energy, tet_mean_ratio
from .transforms import getme_rule, tet_step

#: numba-level inlining for the type dispatch, so that the calling pass's frozen
#: tables stay compile-time constants in it: measured 1.9x faster sequential steps
#: (18 -> 9.6 µs) and 1.6x faster Laplacian passes than a plain call.
INLINE = dict(JIT, inline="always")

#: Most real nodes of a cell (hexahedron) and most real + virtual nodes (8 + 7).
KMAX = 8
EXT = 16

# GETMe sequential penalties (SPEC §4) and status codes of ``sequential_run``.
PENALTY_INVALID = 1e-4
PENALTY_REPEAT = 1e-5
BONUS_SUCCESS = 1e-3
RUNNING = 0
STALLED = 1
MAX_STEPS = 2
NO_FREE_CELL = 3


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
def scale_and_relax(ext, out, k, edges, relaxation):
    """Scale ``out[0, :k]`` about its vertex centroid to ``ext``'s mean edge length, then relax.

    SPEC §4 step 1: ``x'' = (1 - ρ) x + ρ x'`` with ``x`` the old nodes ``ext[0, :k]``.
    A collapsed transform (mean edge 0) is not scaled.
    """
    l_old = mean_edge(ext, 0, edges)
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
    """Averaging weight ``(1 - q)^η`` (SPEC §4 step 2): exactly 1 for ``η = 0``, ``1 - q >= 0``."""
    if eta == 0.0:
        return 1.0
    return max(1.0 - q, 0.0) ** eta


# --- tetrahedra in registers ---------------------------------------------------------------
#
# Tets have no virtual node, so a tet's pass can keep its four nodes in registers
# instead of the scratch arrays ``ext``/``out`` of the general cell pass: measured
# 3x faster GETMe and quality passes on a 72 000-tet mesh, bit-identical results
# (tests/test_meshsmooth.py compares the two paths).

#: Edges of the tet in ``cells.cell_edges("tetra")`` order (``tet_mean_edge`` sums them so).
TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
assert [tuple(e) for e in cell_edges("tetra").tolist()] == list(TET_EDGES)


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
def tet_transform(t, sigma, relaxation):
    """SPEC §4 step 1 of the tet ``t`` (four points): GETMe, scaling, relaxation."""
    q = tet_step(t[0], t[1], t[2], t[3], sigma)
    l_new = tet_mean_edge(q)
    s = tet_mean_edge(t) / l_new if l_new > 0.0 else 1.0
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
# only integers, floats and arrays (the cell tables, as one tuple ``TAB``), call
# module-level helpers by global name, and get a unique ``__qualname__`` per type.


def cell_tables(name: str) -> tuple:
    """``TAB = (K, NV, VIRT, VSIZE, TETS, QMAX, IMAGES, EDGES, NO_VIRT, NO_VSIZE)``.

    ``K`` real nodes, ``NV`` virtual nodes: node ``K + v`` is the centroid of the
    real nodes ``VIRT[v, :VSIZE[v]]``; ``TETS (T, 4)`` index real and virtual nodes;
    ``IMAGES (K,)`` counts the tets of each real node; ``EDGES (E, 2)``; ``QMAX``.
    ``NO_VIRT``, ``NO_VSIZE``: ``getme_rule``'s "no virtual node" tables.
    """
    d = cell_decomposition(name)
    nv = int((d.virtual_sizes > 0).sum())
    virt = np.ascontiguousarray(d.virtual[:nv]) if nv else np.zeros((1, 1), dtype=np.int64)
    vsize = np.ascontiguousarray(d.virtual_sizes[:nv]) if nv else np.ones(1, dtype=np.int64)
    return (
        len(d.images),
        nv,
        virt,
        vsize,
        np.ascontiguousarray(d.tets),
        float(Q_MAX[name]),
        np.ascontiguousarray(d.images),
        np.ascontiguousarray(cell_edges(name)),
        np.full((1, 1), -1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
    )


@njit(**JIT)
def add_virtual(ext, TAB):
    """Append the virtual nodes (centroids of real-node subsets) after the ``K`` real ones."""
    K, NV, VIRT, VSIZE = TAB[0], TAB[1], TAB[2], TAB[3]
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
def quality(ext, TAB):
    """``(normalized quality, valid)`` of the extended element (real nodes loaded)."""
    add_virtual(ext, TAB)
    TETS = TAB[4]
    acc = 0.0
    worst = math.inf
    for i in range(TETS.shape[0]):
        p0, p1, p2, p3 = _tet(ext, TETS, i)
        m = tet_mean_ratio(p0, p1, p2, p3)
        acc += m
        worst = min(worst, m)
    return acc / TETS.shape[0] / TAB[5], worst > 0.0


@njit(**JIT)
def energy(ext, TAB):
    """Mean tet energy (SPEC §2.2) of the extended element (real nodes loaded)."""
    add_virtual(ext, TAB)
    TETS = TAB[4]
    acc = 0.0
    for i in range(TETS.shape[0]):
        p0, p1, p2, p3 = _tet(ext, TETS, i)
        acc += tet_energy(p0, p1, p2, p3)
    return acc / TETS.shape[0]


@njit(**JIT)
def transform(ext, TAB, sigma, relaxation, out):
    """SPEC §4 step 1 of the extended element (real nodes loaded) into ``out[0, :K]``.

    Decomposition GETMe (``getme_rule``: its tables get no virtual node of their
    own, ``vsize[0] = 0``, as ours are already in ``ext``), scaling to the old mean
    edge length about the new vertex centroid, relaxation.
    """
    add_virtual(ext, TAB)
    rule = (TAB[8], TAB[9], TAB[4], TAB[6])
    getme_rule(ext, 0, rule, sigma, False, out, 0)
    scale_and_relax(ext, out, TAB[0], TAB[7], relaxation)


class CellKernels(NamedTuple):
    """Parallel passes over the cells ``c0 .. c1-1`` of one type (``make_cell_kernels``)."""

    evaluate: object
    evaluate_energy: object
    getme: object


def make_cell_kernels(name: str, registers: bool = True) -> CellKernels:
    """The passes of cell type ``name``, its tables compiled in as constants.

    Tets get the register passes (``getme_tets``, ``evaluate_tets``) unless
    ``registers=False`` (the general passes, which the tests compare them with).
    """
    TAB = cell_tables(name)
    K = TAB[0]

    def evaluate(P, c0, c1, cptr, cnodes, q, valid):
        """Normalized quality ``q[c]`` and validity ``valid[c]`` of cells ``c0 .. c1-1``."""
        n = c1 - c0
        for chunk in prange(n_chunks(n)):
            start, stop = chunk_range(chunk, n)
            ext = np.empty((1, EXT, 3), dtype=P.dtype)  # per chunk, not per cell
            for i in range(start, stop):
                load_real(P, cptr, cnodes, c0 + i, ext)
                q[c0 + i], valid[c0 + i] = quality(ext, TAB)

    def evaluate_energy(P, c0, c1, cptr, cnodes, out):
        """Mean tet energy over the decomposition tets of cells ``c0 .. c1-1``."""
        n = c1 - c0
        for chunk in prange(n_chunks(n)):
            start, stop = chunk_range(chunk, n)
            ext = np.empty((1, EXT, 3), dtype=P.dtype)
            for i in range(start, stop):
                load_real(P, cptr, cnodes, c0 + i, ext)
                out[c0 + i] = energy(ext, TAB)

    def getme(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w):
        """SPEC §4 step 1 for cells ``c0 .. c1-1``: new node positions into ``Y[slot]``,
        averaging weights ``(1 - q)^η`` into ``w[c]``."""
        n = c1 - c0
        for chunk in prange(n_chunks(n)):
            start, stop = chunk_range(chunk, n)
            ext = np.empty((1, EXT, 3), dtype=P.dtype)
            out = np.empty((1, KMAX, 3), dtype=P.dtype)
            for i in range(start, stop):
                c = c0 + i
                load_real(P, cptr, cnodes, c, ext)
                transform(ext, TAB, sigma, relaxation, out)
                s0 = cptr[c]
                for j in range(K):
                    Y[s0 + j, 0] = out[0, j, 0]
                    Y[s0 + j, 1] = out[0, j, 1]
                    Y[s0 + j, 2] = out[0, j, 2]
                w[c] = weight(q[c], eta)

    def evaluate_tets(P, c0, c1, cptr, cnodes, q, valid):
        """``evaluate`` for tets, nodes in registers."""
        for c in prange(c0, c1):
            p0, p1, p2, p3 = load_tet(P, cnodes, cptr[c])
            m = tet_mean_ratio(p0, p1, p2, p3)
            q[c] = (0.0 + m) / 1 / TAB[5]  # the general pass's arithmetic, bit for bit
            valid[c] = m > 0.0

    def getme_tets(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w):
        """``getme`` for tets, nodes in registers."""
        for c in prange(c0, c1):
            s0 = cptr[c]
            y0, y1, y2, y3 = tet_transform(load_tet(P, cnodes, s0), sigma, relaxation)
            store(Y, s0, y0)
            store(Y, s0 + 1, y1)
            store(Y, s0 + 2, y2)
            store(Y, s0 + 3, y3)
            w[c] = weight(q[c], eta)

    if name == "tetra" and registers:
        evaluate, getme = evaluate_tets, getme_tets
    return CellKernels(
        *(
            njit(**PJIT)(named(f, f"{f.__name__}_{name}"))
            for f in (evaluate, evaluate_energy, getme)
        )
    )


#: Passes by type index (``cells.SMOOTH_TYPES`` order); compiled on first use, then cached.
KERNELS = tuple(make_cell_kernels(name) for name in SMOOTH_TYPES)
assert SMOOTH_TYPES == ("tetra", "pyramid", "wedge", "hexahedron", "heptahedron")


@njit(**INLINE)
def quality_any(t, ext, TABS):
    """``quality(ext, TABS[t])`` for a run-time type index ``t`` (``TABS``: all types' tables)."""
    if t == 0:
        return quality(ext, TABS[0])
    if t == 1:
        return quality(ext, TABS[1])
    if t == 2:
        return quality(ext, TABS[2])
    if t == 3:
        return quality(ext, TABS[3])
    return quality(ext, TABS[4])


@njit(**INLINE)
def transform_any(t, ext, TABS, sigma, relaxation, out):
    """``transform(ext, TABS[t], ...)`` for a run-time type index ``t``."""
    if t == 0:
        transform(ext, TABS[0], sigma, relaxation, out)
    elif t == 1:
        transform(ext, TABS[1], sigma, relaxation, out)
    elif t == 2:
        transform(ext, TABS[2], sigma, relaxation, out)
    elif t == 3:
        transform(ext, TABS[3], sigma, relaxation, out)
    else:
        transform(ext, TABS[4], sigma, relaxation, out)


@njit(**INLINE)
def cell_quality(P, cptr, cnodes, ctype, c, ext, TABS):
    """``(normalized quality, valid)`` of cell ``c`` at node positions ``P``."""
    load_real(P, cptr, cnodes, c, ext)
    return quality_any(ctype[c], ext, TABS)


# --- node averaging ----------------------------------------------------------------------


@njit(**PJIT)
def average_nodes(P, Y, w, ns_ptr, ns_slot, slot_cell, free, out):
    """SPEC §4 step 2: ``out[i] = Σ w_E Y_E,i / Σ w_E`` over node ``i``'s cells (free nodes).

    Fixed nodes, nodes without cells and nodes whose weights sum to 0 keep ``P[i]``.
    """
    for i in prange(P.shape[0]):
        sw = 0.0
        sx = sy = sz = 0.0
        if free[i]:
            for r in range(ns_ptr[i], ns_ptr[i + 1]):
                s = ns_slot[r]
                wc = w[slot_cell[s]]
                sw += wc
                sx += wc * Y[s, 0]
                sy += wc * Y[s, 1]
                sz += wc * Y[s, 2]
        if sw > 0.0:
            out[i, 0] = sx / sw
            out[i, 1] = sy / sw
            out[i, 2] = sz / sw
        else:
            out[i, 0] = P[i, 0]
            out[i, 1] = P[i, 1]
            out[i, 2] = P[i, 2]


# --- GETMe sequential --------------------------------------------------------------------


@njit(**JIT)
def _before(key, a, b):
    """Heap order: smaller key first, ties by cell index (deterministic)."""
    return key[a] < key[b] or (key[a] == key[b] and a < b)


@njit(**JIT)
def heap_sift_up(heap, where, key, i):
    c = heap[i]
    while i > 0:
        p = (i - 1) >> 1
        pc = heap[p]
        if not _before(key, c, pc):
            break
        heap[i] = pc
        where[pc] = i
        i = p
    heap[i] = c
    where[c] = i


@njit(**JIT)
def heap_sift_down(heap, where, key, i):
    n = heap.shape[0]
    c = heap[i]
    while True:
        m = 2 * i + 1
        if m >= n:
            break
        if m + 1 < n and _before(key, heap[m + 1], heap[m]):
            m += 1
        mc = heap[m]
        if not _before(key, mc, c):
            break
        heap[i] = mc
        where[mc] = i
        i = m
    heap[i] = c
    where[c] = i


@njit(**JIT)
def heap_build(heap, where, key):
    """An indexed binary min-heap of all cells ``0 .. C-1`` by ``key``."""
    n = heap.shape[0]
    for i in range(n):
        heap[i] = i
        where[i] = i
    for i in range(n // 2 - 1, -1, -1):
        heap_sift_down(heap, where, key, i)


@njit(**JIT)
def heap_update(heap, where, key, c):
    """Restore the heap after ``key[c]`` changed."""
    heap_sift_up(heap, where, key, where[c])
    heap_sift_down(heap, where, key, where[c])


@njit(**JIT)
def sequential_rewind(P, undo_node, undo_pos, n):
    """Undo the last ``n`` logged node moves, newest first (back to the best mesh)."""
    for u in range(n - 1, -1, -1):
        node = undo_node[u]
        for d in range(3):
            P[node, d] = undo_pos[u, d]


# --- passes over arbitrary cells: invalid-cell reset, smart Laplacian, GETMe sequential ----


class MixedPasses(NamedTuple):
    """The passes that visit cells of any type (``make_mixed_passes``)."""

    reset_invalid: object
    laplace_candidates: object
    sequential_run: object


def make_mixed_passes() -> MixedPasses:
    """The reset, Laplacian and sequential passes with every type's tables compiled in.

    Closures over ``TABS`` (all types' ``cell_tables``), so that their cache key
    covers the tables they inline (a module-level function would keep a stale
    copy of a changed table in its cache).
    """
    TABS = tuple(cell_tables(name) for name in SMOOTH_TYPES)

    def reset_invalid(P, P_old, cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell, free, q, valid):
        """SPEC §4 step 3: while a cell is invalid, put all its nodes back to ``P_old``.

        Re-evaluates (``q``, ``valid``) the cells touching reset nodes until none is
        invalid; ends because ``P_old`` is a valid mesh. Serial: resets are rare and
        touch few cells. Returns the number of nodes reset.
        """
        C = ctype.shape[0]
        ext = np.empty((1, EXT, 3), dtype=P.dtype)
        bad = np.empty(C, dtype=np.int64)
        nbad = 0
        for c in range(C):
            if not valid[c]:
                bad[nbad] = c
                nbad += 1
        if nbad == 0:
            return 0
        was_reset = np.zeros(P.shape[0], dtype=np.bool_)
        seen = np.full(C, -1, dtype=np.int64)  # round in which a cell was queued
        queue = np.empty(C, dtype=np.int64)
        n_reset = 0
        rnd = 0
        while nbad > 0:
            nq = 0
            for b in range(nbad):
                c = bad[b]
                for s in range(cptr[c], cptr[c + 1]):
                    node = cnodes[s]
                    if was_reset[node] or not free[node]:
                        continue
                    was_reset[node] = True
                    n_reset += 1
                    P[node, 0] = P_old[node, 0]
                    P[node, 1] = P_old[node, 1]
                    P[node, 2] = P_old[node, 2]
                    for r in range(ns_ptr[node], ns_ptr[node + 1]):
                        e = slot_cell[ns_slot[r]]
                        if seen[e] != rnd:
                            seen[e] = rnd
                            queue[nq] = e
                            nq += 1
            nbad = 0
            for j in range(nq):
                c = queue[j]
                q[c], valid[c] = cell_quality(P, cptr, cnodes, ctype, c, ext, TABS)
                if not valid[c]:
                    bad[nbad] = c
                    nbad += 1
            rnd += 1
        return n_reset

    def laplace_candidates(
        P, nn_ptr, nn_idx, ns_ptr, ns_slot, slot_cell, free, cptr, cnodes, ctype, q, out
    ):  # fmt: skip
        """Smart Laplacian candidates (SPEC §4) into ``out (P, 3)``.

        Free node ``i`` moves to the mean of its edge neighbours ``nn_idx[nn_ptr[i]:
        nn_ptr[i+1]]`` if, with only ``i`` moved, every cell touching it stays valid and
        the sum of their normalized qualities strictly increases; otherwise (and for
        fixed nodes) ``out[i] = P[i]``. ``q``: current normalized quality per cell.
        """
        N = P.shape[0]
        for chunk in prange(n_chunks(N)):
            start, stop = chunk_range(chunk, N)
            ext = np.empty((1, EXT, 3), dtype=P.dtype)
            for i in range(start, stop):
                out[i, 0] = P[i, 0]
                out[i, 1] = P[i, 1]
                out[i, 2] = P[i, 2]
                m = nn_ptr[i + 1] - nn_ptr[i]
                if not free[i] or m == 0 or ns_ptr[i + 1] == ns_ptr[i]:
                    continue
                cx = cy = cz = 0.0
                for r in range(nn_ptr[i], nn_ptr[i + 1]):
                    j = nn_idx[r]
                    cx += P[j, 0]
                    cy += P[j, 1]
                    cz += P[j, 2]
                cx /= m
                cy /= m
                cz /= m
                old = 0.0
                new = 0.0
                ok = True
                for r in range(ns_ptr[i], ns_ptr[i + 1]):
                    s = ns_slot[r]
                    c = slot_cell[s]
                    load_real(P, cptr, cnodes, c, ext)
                    local = s - cptr[c]
                    ext[0, local, 0] = cx
                    ext[0, local, 1] = cy
                    ext[0, local, 2] = cz
                    qc, vc = quality_any(ctype[c], ext, TABS)
                    if not vc:
                        ok = False
                        break
                    old += q[c]
                    new += qc
                if ok and new > old:
                    out[i, 0] = cx
                    out[i, 1] = cy
                    out[i, 2] = cz

    def sequential_run(
        P, free, cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell, q, sigma, relaxation,
        penalty, key1, heap1, where1, key2, heap2, where2, stamp, touched, tq,
        undo_node, undo_pos, istate, fstate, cycle, patience, max_steps, max_cycles,
        hist_step, hist_min, hist_mean,
    ):  # fmt: skip
        """GETMe sequential (SPEC §4), resumable: runs at most ``max_cycles`` cycles.

        Each step picks the cell with the smallest ``key1 = q + penalty`` (``inf`` for
        cells without a free node), transforms, scales and relaxes it, writes its free
        nodes and keeps the move only if every cell touching a moved node stays valid.
        Penalties: +1e-4 for a rejected move, +1e-5 when the same cell is picked twice
        in a row, -1e-3 (not below 0) after a successful move. ``key2 = q`` (``inf``
        without a free node) keeps the minimum over cells with a free node at
        ``heap2[0]``. Every ``cycle`` steps that minimum is compared with the best so
        far; an improvement clears the undo log (node, previous position), so the
        caller can rewind to the best mesh with ``sequential_rewind``.

        State between calls: ``istate = [last cell, steps, stalled cycles, undo
        length, stamp counter]``, ``fstate = [best minimum, sum of q]``. Fills
        ``hist_step``/``hist_min``/``hist_mean`` per cycle (the mean from the running
        sum); returns ``(status, cycles recorded)``.
        """
        C = ctype.shape[0]
        ext = np.empty((1, EXT, 3), dtype=P.dtype)
        out = np.empty((1, KMAX, 3), dtype=P.dtype)
        old = np.empty((KMAX, 3), dtype=P.dtype)
        recorded = 0
        while True:
            if istate[1] >= max_steps:
                return MAX_STEPS, recorded
            c = heap1[0]
            if key1[c] == math.inf:
                return NO_FREE_CELL, recorded
            if c == istate[0]:
                penalty[c] += PENALTY_REPEAT
            istate[0] = c
            k = load_real(P, cptr, cnodes, c, ext)
            transform_any(ctype[c], ext, TABS, sigma, relaxation, out)
            start = cptr[c]
            for j in range(k):  # move the free nodes, remember where they were
                node = cnodes[start + j]
                if free[node]:
                    for d in range(3):
                        old[j, d] = P[node, d]
                        P[node, d] = out[0, j, d]
            istate[4] += 1
            nt = 0
            ok = True
            for j in range(k):
                node = cnodes[start + j]
                if not free[node]:
                    continue
                for r in range(ns_ptr[node], ns_ptr[node + 1]):
                    e = slot_cell[ns_slot[r]]
                    if stamp[e] == istate[4]:
                        continue
                    stamp[e] = istate[4]
                    qe, ve = cell_quality(P, cptr, cnodes, ctype, e, ext, TABS)
                    touched[nt] = e
                    tq[nt] = qe
                    nt += 1
                    if not ve:
                        ok = False
                        break
                if not ok:
                    break
            if ok and istate[3] + k > undo_node.shape[0]:
                ok = False  # undo log full (cannot happen with its sizing): refuse the move
            if ok:
                for j in range(k):
                    node = cnodes[start + j]
                    if free[node]:
                        u = istate[3]
                        undo_node[u] = node
                        for d in range(3):
                            undo_pos[u, d] = old[j, d]
                        istate[3] += 1
                for i in range(nt):
                    e = touched[i]
                    fstate[1] += tq[i] - q[e]
                    q[e] = tq[i]
                    if key1[e] != math.inf:
                        key1[e] = q[e] + penalty[e]
                        heap_update(heap1, where1, key1, e)
                        key2[e] = q[e]
                        heap_update(heap2, where2, key2, e)
                penalty[c] = max(penalty[c] - BONUS_SUCCESS, 0.0)
            else:
                for j in range(k):
                    node = cnodes[start + j]
                    if free[node]:
                        for d in range(3):
                            P[node, d] = old[j, d]
                penalty[c] += PENALTY_INVALID
            key1[c] = q[c] + penalty[c]
            heap_update(heap1, where1, key1, c)
            istate[1] += 1
            if istate[1] % cycle == 0 or istate[1] >= max_steps:
                current = key2[heap2[0]]
                hist_step[recorded] = istate[1]
                hist_min[recorded] = current
                hist_mean[recorded] = fstate[1] / C
                recorded += 1
                if current > fstate[0]:
                    fstate[0] = current
                    istate[3] = 0
                    istate[2] = 0
                else:
                    istate[2] += 1
                    if istate[2] >= patience:
                        return STALLED, recorded
                if recorded >= max_cycles:
                    return RUNNING, recorded

    return MixedPasses(
        njit(**JIT)(named(reset_invalid, "reset_invalid")),
        njit(**PJIT)(named(laplace_candidates, "laplace_candidates")),
        njit(**JIT)(named(sequential_run, "sequential_run")),
    )


reset_invalid, laplace_candidates, sequential_run = make_mixed_passes()
