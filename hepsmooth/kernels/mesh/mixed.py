"""Passes that visit cells of any type: the invalid-cell reset and the smart Laplacian.

``make_mixed_passes(TABS)`` compiles them with the tables of a mesh's cell types
(``TABS``, in the order of ``topo``'s type numbers) frozen in; the per-type calls
inside go through the generated dispatch (``dispatch.quality_any``). Node averaging,
which never looks at a cell's type, is a plain kernel.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .. import blocks
from ..geometry import JIT, PJIT, named
from .cell import ext_size, load_moved
from .dispatch import cell_quality, poly_sizes, quality_of
from .frames import to_frame


@njit(**dict(JIT, inline="always"))
def weighted_sums(Y, w, ns_ptr, ns_slot, slot_cell, i):
    """``(Σ w_E Y_E,i (3 values), Σ w_E)`` over node ``i``'s slots, in ascending slot order."""
    sw = 0.0
    sx = sy = sz = 0.0
    for r in range(ns_ptr[i], ns_ptr[i + 1]):
        s = ns_slot[r]
        wc = w[slot_cell[s]]
        sw += wc
        sx += wc * Y[s, 0]
        sy += wc * Y[s, 1]
        sz += wc * Y[s, 2]
    return sx, sy, sz, sw


@njit(**PJIT)
def average_nodes(P, Y, w, topo, free, out):
    """docs/spec.md §4 step 2: ``out[i] = Σ w_E Y_E,i / Σ w_E`` over node ``i``'s cells (free
    nodes).

    Fixed nodes, nodes without cells and nodes whose weights sum to 0 keep ``P[i]``.
    """
    ns_ptr, ns_slot, slot_cell = topo.ns_ptr, topo.ns_slot, topo.slot_cell
    for i in prange(P.shape[0]):
        sx = sy = sz = sw = 0.0
        if free[i]:
            sx, sy, sz, sw = weighted_sums(Y, w, ns_ptr, ns_slot, slot_cell, i)
        if sw > 0.0:
            out[i, 0] = sx / sw
            out[i, 1] = sy / sw
            out[i, 2] = sz / sw
        else:
            out[i, 0] = P[i, 0]
            out[i, 1] = P[i, 1]
            out[i, 2] = P[i, 2]


@njit(**PJIT)
def centroid_cells(P, c0, c1, cptr, cnodes, q, Y, w):
    """The plain Laplacian's cell step (docs/spec.md §4.5, ``laplace-plain``): every node of
    cells ``c0 .. c1-1`` goes to its cell's vertex centroid (``Y[slot]``), weight 1
    (``w[c]``), so that node averaging moves each node to the mean of its cells' centroids.
    Any cell of any type: it reads only ``cptr``/``cnodes``. ``q``: unused."""
    for c in prange(c0, c1):
        s0, s1 = cptr[c], cptr[c + 1]
        k = s1 - s0
        cx = cy = cz = 0.0
        for s in range(s0, s1):
            n = cnodes[s]
            cx += P[n, 0]
            cy += P[n, 1]
            cz += P[n, 2]
        cx /= k
        cy /= k
        cz /= k
        for s in range(s0, s1):
            Y[s, 0] = cx
            Y[s, 1] = cy
            Y[s, 2] = cz
        w[c] = 1.0


@njit(**PJIT)
def node_sums(Y, w, topo, out):
    """``out[i] = (Σ w_E Y_E,i, Σ w_E)`` over node ``i``'s cells, ``(P, 4)``: the numerator and
    denominator of ``average_nodes``, summed in the same order, for a mesh in parts (a node
    shared by parts adds the parts' sums)."""
    ns_ptr, ns_slot, slot_cell = topo.ns_ptr, topo.ns_slot, topo.slot_cell
    for i in prange(out.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = weighted_sums(Y, w, ns_ptr, ns_slot,
                                                                    slot_cell, i)  # fmt: skip


@njit(**dict(JIT, inline="always"))
def moved_quality(P, i, cx, cy, cz, cells, POLY, FR, q, ext, TABS):
    """``(Σ q before, Σ q with node i at (cx, cy, cz), all valid)`` over node ``i``'s cells
    (the smart Laplacian's test, each cell against its target ``FR``; the sums stop at the
    first invalid cell). ``cells``: the arrays of ``topo`` but ``poly`` and ``frames``, in
    field order (unpacked by the caller outside its parallel loop, which cannot take
    ``topo`` whole)."""
    cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell = cells
    old = 0.0
    new = 0.0
    for r in range(ns_ptr[i], ns_ptr[i + 1]):
        s = ns_slot[r]
        c = slot_cell[s]
        k = load_moved(P, cptr, cnodes, c, s, cx, cy, cz, ext)
        to_frame(ext, k, FR, c)
        qc, vc = quality_of(ctype[c], c, k, ext, TABS, POLY)
        if not vc:
            return old, new, False
        old += q[c]
        new += qc
    return old, new, True


class MixedPasses(NamedTuple):
    """The passes that visit cells of any type (``make_mixed_passes``)."""

    reset_invalid: object
    laplace_candidates: object
    laplace_sums: object


def make_mixed_passes(TABS, name: str) -> MixedPasses:
    """The reset and Laplacian passes with the cell types' tables ``TABS`` compiled in.

    Closures over ``TABS``, so that their cache key covers the tables they inline (a
    module-level function would keep a stale copy of a changed table in its cache);
    ``name`` names them in numba's cache.
    """
    EXT = ext_size(TABS)

    def reset_invalid(P, P_old, topo, free, q, valid):
        """docs/spec.md §4 step 3: while a cell is invalid, put all its nodes back to ``P_old``.

        Re-evaluates (``q``, ``valid``) the cells touching reset nodes until none is
        invalid; ends because ``P_old`` is a valid mesh. Serial: resets are rare and
        touch few cells. ``topo``: the mesh arrays (see the package docstring). Returns
        the number of nodes reset.
        """
        cptr, cnodes, ctype, POLY = topo.cptr, topo.cnodes, topo.ctype, topo.poly
        ns_ptr, ns_slot, slot_cell, FR = topo.ns_ptr, topo.ns_slot, topo.slot_cell, topo.frames
        C = ctype.shape[0]
        ext = np.empty((1, max(EXT, poly_sizes(POLY)[0]), 3), dtype=P.dtype)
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
                q[c], valid[c] = cell_quality(P, cptr, cnodes, ctype, c, ext, FR, TABS, POLY)
                if not valid[c]:
                    bad[nbad] = c
                    nbad += 1
            rnd += 1
        return n_reset

    # The parallel passes take ``POLY = topo.poly`` and ``FR = topo.frames`` as arguments of
    # their own (their Python wrappers below pass them): numba's parfors rebuild a record
    # used inside a parallel loop only from an argument or a constructor call, and failed on
    # ``topo.poly`` ("'str' object has no attribute 'loc'", numba 0.68).

    def laplace_candidates(P, neighbours, topo, POLY, FR, free, q, out):
        """Smart Laplacian candidates (docs/spec.md §4) into ``out (P, 3)``.

        Free node ``i`` moves to the mean of its edge neighbours ``nn_idx[nn_ptr[i]:
        nn_ptr[i+1]]`` (``neighbours = (nn_ptr, nn_idx)``) if, with only ``i`` moved,
        every cell touching it stays valid and the sum of their normalized qualities
        strictly increases; otherwise (and for
        fixed nodes) ``out[i] = P[i]``. ``q``: current normalized quality per cell.
        """
        nn_ptr, nn_idx = neighbours
        cells = (topo.cptr, topo.cnodes, topo.ctype, topo.ns_ptr, topo.ns_slot, topo.slot_cell)
        ns_ptr = topo.ns_ptr
        N = P.shape[0]
        for b in prange(blocks.n_blocks(N)):
            start, m = blocks.block_span(b, N)
            stop = start + m
            ext = np.empty((1, max(EXT, poly_sizes(POLY)[0]), 3), dtype=P.dtype)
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
                old, new, ok = moved_quality(P, i, cx, cy, cz, cells, POLY, FR, q, ext, TABS)
                if ok and new > old:
                    out[i, 0] = cx
                    out[i, 1] = cy
                    out[i, 2] = cz

    def laplace_sums(P, cand, count, topo, POLY, FR, free, q, out):
        """The smart Laplacian's test for a mesh in parts: ``out[i] = (Σ q before, Σ q with
        node i at cand[i], 1 if all valid else 0)`` over node ``i``'s cells here (``(0, 0,
        1)`` for held nodes and nodes without neighbours, ``count[i] == 0``, or cells)."""
        cells = (topo.cptr, topo.cnodes, topo.ctype, topo.ns_ptr, topo.ns_slot, topo.slot_cell)
        ns_ptr = topo.ns_ptr
        N = P.shape[0]
        for b in prange(blocks.n_blocks(N)):
            start, m = blocks.block_span(b, N)
            stop = start + m
            ext = np.empty((1, max(EXT, poly_sizes(POLY)[0]), 3), dtype=P.dtype)
            for i in range(start, stop):
                out[i, 0] = 0.0
                out[i, 1] = 0.0
                out[i, 2] = 1.0
                if not free[i] or count[i] == 0 or ns_ptr[i + 1] == ns_ptr[i]:
                    continue
                old, new, ok = moved_quality(P, i, cand[i, 0], cand[i, 1], cand[i, 2], cells,
                                             POLY, FR, q, ext, TABS)  # fmt: skip
                out[i, 0] = old
                out[i, 1] = new
                out[i, 2] = 1.0 if ok else 0.0

    candidates = njit(**PJIT)(named(laplace_candidates, f"laplace_candidates_{name}"))
    sums = njit(**PJIT)(named(laplace_sums, f"laplace_sums_{name}"))

    def run_candidates(P, neighbours, topo, free, q, out):
        """``laplace_candidates`` of the mesh arrays ``topo``."""
        candidates(P, neighbours, topo, topo.poly, topo.frames, free, q, out)

    def run_sums(P, cand, count, topo, free, q, out):
        """``laplace_sums`` of the mesh arrays ``topo``."""
        sums(P, cand, count, topo, topo.poly, topo.frames, free, q, out)

    return MixedPasses(
        njit(**JIT)(named(reset_invalid, f"reset_invalid_{name}")), run_candidates, run_sums
    )
