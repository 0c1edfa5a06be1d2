"""GETMe sequential (docs/spec.md §4): the worst cell first, one cell per step.

``make_sequential(TABS, name)`` compiles the resumable stepping loop with the
tables of a mesh's cell types frozen in. Its state lives in small arrays so that the caller
(``hepsmooth.mesh.loops.run_sequential``) can report progress between calls:

* ``istate``: ``[LAST_CELL, STEPS, STALLED_CYCLES, UNDO_LENGTH, STAMP]``
* ``fstate``: ``[BEST_MIN, Q_SUM, REFERENCE_MIN]``

The arrays travel as tuples: ``topo`` (the mesh arrays, see the package docstring),
``slide = (kind, axis)`` (tangent constraints of sliding nodes),
``heaps = (penalty, key1, heap1, where1, key2, heap2, where2)``, ``scratch = (stamp,
touched, tq)``, ``undo = (undo_node, undo_pos)``, ``history = (hist_step, hist_min,
hist_mean)`` and ``limits = (cycle, patience, max_steps, max_cycles, tol)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import JIT, named
from .cell import ext_size, load_real
from .dispatch import cell_quality, poly_sizes, transform_of

#: Penalties of the cell choice (docs/spec.md §4).
PENALTY_INVALID = 1e-4
PENALTY_REPEAT = 1e-5
BONUS_SUCCESS = 1e-3

#: Return status of the stepping loop.
RUNNING = 0
STALLED = 1
MAX_STEPS = 2
NO_FREE_CELL = 3

#: Slots of ``istate`` and ``fstate``.
LAST_CELL, STEPS, STALLED_CYCLES, UNDO_LENGTH, STAMP = 0, 1, 2, 3, 4
BEST_MIN, Q_SUM, REFERENCE_MIN = 0, 1, 2

INLINE = dict(JIT, inline="always")


# --- an indexed binary min-heap: smaller key first, ties by cell index (deterministic) ----


@njit(**JIT)
def _before(key, a, b):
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
    for i in range(heap.shape[0]):
        heap[i] = i
        where[i] = i
    for i in range(heap.shape[0] // 2 - 1, -1, -1):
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


# --- one step ------------------------------------------------------------------------------


@njit(**INLINE)
def _move_free_nodes(P, free, slide, cnodes, start, k, new, old):
    """Write the free nodes of the cell at slots ``start .. start+k-1``; keep their old place.

    ``slide = (kind (P,), axis (P, 3))``: a node of kind 1 moves only within the plane
    normal to its axis, kind 2 only along its axis, kind 0 freely (docs/spec.md §4.3).
    """
    kind, axis = slide
    for j in range(k):
        node = cnodes[start + j]
        if free[node]:
            for d in range(3):
                old[j, d] = P[node, d]
            if kind[node] == 0:
                for d in range(3):
                    P[node, d] = new[0, j, d]
                continue
            s = 0.0
            for d in range(3):
                s += (new[0, j, d] - old[j, d]) * axis[node, d]
            for d in range(3):
                step = new[0, j, d] - old[j, d]
                along = s * axis[node, d]
                P[node, d] = old[j, d] + (step - along if kind[node] == 1 else along)


@njit(**INLINE)
def _evaluate_touched(P, free, topo, start, k, ext, scratch, stamp_value, TABS):
    """Measure every cell touching a moved node once; ``(all valid, cells measured)``."""
    cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell, POLY = topo
    stamp, touched, tq = scratch
    nt = 0
    for j in range(k):
        node = cnodes[start + j]
        if not free[node]:
            continue
        for r in range(ns_ptr[node], ns_ptr[node + 1]):
            e = slot_cell[ns_slot[r]]
            if stamp[e] == stamp_value:
                continue
            stamp[e] = stamp_value
            qe, ve = cell_quality(P, cptr, cnodes, ctype, e, ext, TABS, POLY)
            touched[nt] = e
            tq[nt] = qe
            nt += 1
            if not ve:
                return False, nt
    return True, nt


@njit(**JIT)
def _commit(P, free, cnodes, start, k, old, q, heaps, scratch, nt, undo, istate, fstate, c):
    """Keep the move: log the old positions, take the new qualities, update both heaps."""
    penalty, key1, heap1, where1, key2, heap2, where2 = heaps
    touched, tq = scratch[1], scratch[2]
    undo_node, undo_pos = undo
    for j in range(k):
        node = cnodes[start + j]
        if free[node]:
            u = istate[UNDO_LENGTH]
            undo_node[u] = node
            for d in range(3):
                undo_pos[u, d] = old[j, d]
            istate[UNDO_LENGTH] += 1
    for i in range(nt):
        e = touched[i]
        fstate[Q_SUM] += tq[i] - q[e]
        q[e] = tq[i]
        if key1[e] != math.inf:
            key1[e] = q[e] + penalty[e]
            heap_update(heap1, where1, key1, e)
            key2[e] = q[e]
            heap_update(heap2, where2, key2, e)
    penalty[c] = max(penalty[c] - BONUS_SUCCESS, 0.0)


@njit(**JIT)
def _revert(P, free, cnodes, start, k, old):
    """Put the cell's free nodes back where they were."""
    for j in range(k):
        node = cnodes[start + j]
        if free[node]:
            for d in range(3):
                P[node, d] = old[j, d]


@njit(**JIT)
def _end_of_cycle(heaps, history, recorded, istate, fstate, num_cells, patience, tol):
    """Record the cycle; ``True`` when the minimum has not risen by more than ``tol`` above
    its reference for ``patience`` cycles (the stop rule, docs/spec.md §4).

    Every new best minimum clears the undo log, so a rewind returns to the best mesh; only
    a rise of more than ``tol`` moves the reference and restarts the window.
    """
    key2, heap2 = heaps[4], heaps[5]
    hist_step, hist_min, hist_mean = history
    current = key2[heap2[0]]
    hist_step[recorded] = istate[STEPS]
    hist_min[recorded] = current
    hist_mean[recorded] = fstate[Q_SUM] / num_cells
    if current > fstate[BEST_MIN]:
        fstate[BEST_MIN] = current
        istate[UNDO_LENGTH] = 0
        if current > fstate[REFERENCE_MIN] + tol:
            fstate[REFERENCE_MIN] = current
            istate[STALLED_CYCLES] = 0
            return False
    # Cycles since the last new best all count here, so the undo log (cleared at every
    # new best) never holds more than ``patience`` cycles of moves.
    istate[STALLED_CYCLES] += 1
    return istate[STALLED_CYCLES] >= patience


def make_sequential(TABS, name: str):
    """The resumable GETMe-sequential loop with the cell types' tables ``TABS`` compiled in."""
    EXT = ext_size(TABS)
    KMAX = max(int(tab[0]) for tab in TABS)

    def sequential_run(P, free, slide, topo, q, sigma, relaxation, heaps, scratch, undo,
                       istate, fstate, limits, history):  # fmt: skip
        """GETMe sequential, resumable: runs at most ``max_cycles`` cycles of ``cycle`` steps.

        Each step picks the cell with the smallest ``key1 = q + penalty`` (``inf`` for
        cells without a free node), transforms, scales and relaxes it, writes its free
        nodes and keeps the move only if every cell touching a moved node stays valid.
        Penalties: +1e-4 for a rejected move, +1e-5 when the same cell is picked twice
        in a row, -1e-3 (not below 0) after a successful move. Sliding nodes move within
        their tangent plane or line (``slide``, ``_move_free_nodes``). ``key2 = q`` (``inf``
        without a free node) keeps the minimum over cells with a free node at
        ``heap2[0]``; every ``cycle`` steps it is compared with the best so far
        (``_end_of_cycle``). Fills ``history`` per cycle; returns ``(status, cycles
        recorded)``.
        """
        cptr, cnodes, ctype, POLY = topo[0], topo[1], topo[2], topo[6]
        penalty, key1, heap1, where1 = heaps[0], heaps[1], heaps[2], heaps[3]
        cycle, patience, max_steps, max_cycles, tol = limits
        poly_ext, poly_k = poly_sizes(POLY)
        ext = np.empty((1, max(EXT, poly_ext), 3), dtype=P.dtype)
        new = np.empty((1, max(KMAX, poly_k), 3), dtype=P.dtype)
        old = np.empty((max(KMAX, poly_k), 3), dtype=P.dtype)
        recorded = 0
        while True:
            if istate[STEPS] >= max_steps:
                return MAX_STEPS, recorded
            c = heap1[0]
            if key1[c] == math.inf:
                return NO_FREE_CELL, recorded
            if c == istate[LAST_CELL]:
                penalty[c] += PENALTY_REPEAT
            istate[LAST_CELL] = c
            k = load_real(P, cptr, cnodes, c, ext)
            transform_of(ctype[c], c, k, ext, sigma, relaxation, new, TABS, POLY)
            start = cptr[c]
            _move_free_nodes(P, free, slide, cnodes, start, k, new, old)
            istate[STAMP] += 1
            ok, nt = _evaluate_touched(P, free, topo, start, k, ext, scratch, istate[STAMP], TABS)
            if ok and istate[UNDO_LENGTH] + k > undo[0].shape[0]:
                ok = False  # undo log full (cannot happen with its sizing): refuse the move
            if ok:
                _commit(P, free, cnodes, start, k, old, q, heaps, scratch, nt, undo, istate,
                        fstate, c)  # fmt: skip
            else:
                _revert(P, free, cnodes, start, k, old)
                penalty[c] += PENALTY_INVALID
            key1[c] = q[c] + penalty[c]
            heap_update(heap1, where1, key1, c)
            istate[STEPS] += 1
            if istate[STEPS] % cycle == 0 or istate[STEPS] >= max_steps:
                stalled = _end_of_cycle(heaps, history, recorded, istate, fstate,
                                        ctype.shape[0], patience, tol)  # fmt: skip
                recorded += 1
                if stalled:
                    return STALLED, recorded
                if recorded >= max_cycles:
                    return RUNNING, recorded

    return njit(**JIT)(named(sequential_run, f"sequential_run_{name}"))
