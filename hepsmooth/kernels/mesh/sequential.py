"""GETMe sequential (docs/spec.md §4): the worst cell first, one cell per step.

``make_sequential(TABS, name)`` compiles the resumable stepping loop with the
tables of a mesh's cell types frozen in. Its state lives in arrays so that the caller
(``hepsmooth.mesh.loops.run_sequential``) can report progress between calls: the counters
and running values in one ``SEQUENTIAL_STATE`` record (``sequential_state``), the rest in
the records below, each read by name: ``topo`` (``Topology``, see the package docstring),
``Sliding``, ``Heaps``, ``Scratch``, ``UndoLog``, ``History`` and ``Limits``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..geometry import JIT, named
from .cell import ext_size, load_real
from .dispatch import cell_quality, poly_sizes, transform_of
from .frames import from_frame, size_goal, to_frame

#: Penalties of the cell choice (docs/spec.md §4).
PENALTY_INVALID = 1e-4
PENALTY_REPEAT = 1e-5
BONUS_SUCCESS = 1e-3

#: Return status of the stepping loop.
RUNNING = 0
STALLED = 1
MAX_STEPS = 2
NO_FREE_CELL = 3

#: The stepping loop's counters and running values, ``(name, type, meaning)``: the fields
#: of the record ``SEQUENTIAL_STATE``, which the loop updates in place between calls.
STATE_FIELDS = (
    ("last_cell", np.int64, "the cell of the previous step, -1 before the first"),
    ("steps", np.int64, "steps done, over every call"),
    ("stalled_cycles", np.int64, "cycles since the minimum last rose > tol over the reference"),
    ("undo_length", np.int64, "node moves in the undo log (since the best minimum)"),
    ("stamp", np.int64, "the step's mark in Scratch.stamp (cells measured once a step)"),
    ("best_min", np.float64, "the best minimum quality recorded at a cycle end"),
    ("q_sum", np.float64, "the sum of the normalized qualities q of every cell"),
    ("reference_min", np.float64, "the minimum the stop rule compares with (+ tol)"),
)
SEQUENTIAL_STATE = np.dtype([(name, t) for name, t, _ in STATE_FIELDS], align=True)


def sequential_state(start_min: float, q_sum: float) -> np.ndarray:
    """A fresh ``SEQUENTIAL_STATE`` record in a 1-element array (the loop reads and updates
    ``state[0]``): no step done, best and reference minimum ``start_min``, quality sum
    ``q_sum``."""
    state = np.zeros(1, dtype=SEQUENTIAL_STATE)
    state["last_cell"] = -1
    state["best_min"] = start_min
    state["q_sum"] = q_sum
    state["reference_min"] = start_min
    return state


class Sliding(NamedTuple):
    """Tangent constraints of sliding nodes (docs/spec.md §4.3, ``_move_free_nodes``)."""

    kind: np.ndarray
    """``(P,)`` int64: 0 a node moves freely, 1 within the plane normal to its axis, 2 only
    along its axis."""
    axis: np.ndarray
    """``(P, 3)`` float64 unit vectors (the plane's normal, the curve's tangent); ``(1, 3)``
    when nothing slides (every kind 0)."""


class Heaps(NamedTuple):
    """The cell choice: two indexed min-heaps over all ``C`` cells (``heap_build``). Cells
    without a free node have key ``inf`` in both."""

    penalty: np.ndarray
    """``(C,)`` float64: each cell's penalty (``PENALTY_*``, ``BONUS_SUCCESS``), >= 0."""
    key1: np.ndarray
    """``(C,)`` float64: ``q + penalty``, the key of the next cell to move."""
    heap1: np.ndarray
    """``(C,)`` int64: the cells as a heap by ``key1`` (the next cell at ``heap1[0]``)."""
    where1: np.ndarray
    """``(C,)`` int64: each cell's position in ``heap1``."""
    key2: np.ndarray
    """``(C,)`` float64: ``q``, the key of the minimum quality over cells with a free node."""
    heap2: np.ndarray
    """``(C,)`` int64: the cells as a heap by ``key2`` (the minimum at ``heap2[0]``)."""
    where2: np.ndarray
    """``(C,)`` int64: each cell's position in ``heap2``."""


class Scratch(NamedTuple):
    """The cells one step measures (``_evaluate_touched``)."""

    stamp: np.ndarray
    """``(C,)`` int64: the step that last measured each cell (``state.stamp``), 0 at first."""
    touched: np.ndarray
    """``(T,)`` int64: the cells measured this step, ``T`` at least the most cells around
    the nodes of one cell."""
    touched_q: np.ndarray
    """``(T,)`` float64: their normalized qualities with the move."""


class UndoLog(NamedTuple):
    """The node moves since the best minimum, oldest first (``sequential_rewind``)."""

    node: np.ndarray
    """``(U,)`` int64: the node of each move."""
    position: np.ndarray
    """``(U, 3)``, the points' type: its position before the move."""


class History(NamedTuple):
    """One row per cycle recorded by one call (``H`` rows, ``Limits.max_cycles``)."""

    steps: np.ndarray
    """``(H,)`` int64: ``state.steps`` at the cycle's end."""
    minima: np.ndarray
    """``(H,)`` float64: the minimum quality over cells with a free node."""
    means: np.ndarray
    """``(H,)`` float64: the mean quality of every cell."""


class Limits(NamedTuple):
    """When a call returns (``sequential_run``)."""

    cycle: int
    """Steps per cycle: the stop rule looks at the minimum every ``cycle`` steps."""
    patience: int
    """Cycles without a rise of the minimum by more than ``tol`` before the loop stops."""
    max_steps: int
    """Steps in all (``state.steps``), over every call."""
    max_cycles: int
    """Cycles one call records before it returns (the length of ``History``)."""
    tol: float
    """The rise of the minimum quality (dimensionless) that restarts the patience."""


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

    ``slide`` (``Sliding``): a node of kind 1 moves only within the plane normal to its
    axis, kind 2 only along its axis, kind 0 freely (docs/spec.md §4.3).
    """
    kind, axis = slide.kind, slide.axis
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
    cptr, cnodes, ctype, POLY = topo.cptr, topo.cnodes, topo.ctype, topo.poly
    ns_ptr, ns_slot, slot_cell = topo.ns_ptr, topo.ns_slot, topo.slot_cell
    stamp, touched, tq = scratch.stamp, scratch.touched, scratch.touched_q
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
            qe, ve = cell_quality(P, cptr, cnodes, ctype, e, ext, topo.frames, TABS, POLY)
            touched[nt] = e
            tq[nt] = qe
            nt += 1
            if not ve:
                return False, nt
    return True, nt


@njit(**JIT)
def _commit(P, free, cnodes, start, k, old, q, heaps, scratch, nt, undo, st, c):
    """Keep the move: log the old positions, take the new qualities, update both heaps
    (``st``: the ``SEQUENTIAL_STATE`` record)."""
    penalty, key1, heap1, where1 = heaps.penalty, heaps.key1, heaps.heap1, heaps.where1
    key2, heap2, where2 = heaps.key2, heaps.heap2, heaps.where2
    touched, tq = scratch.touched, scratch.touched_q
    undo_node, undo_pos = undo.node, undo.position
    for j in range(k):
        node = cnodes[start + j]
        if free[node]:
            u = st.undo_length
            undo_node[u] = node
            for d in range(3):
                undo_pos[u, d] = old[j, d]
            st.undo_length += 1
    for i in range(nt):
        e = touched[i]
        st.q_sum += tq[i] - q[e]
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
def _end_of_cycle(heaps, history, recorded, st, num_cells, patience, tol):
    """Record the cycle; ``True`` when the minimum has not risen by more than ``tol`` above
    its reference for ``patience`` cycles (the stop rule, docs/spec.md §4).

    Every new best minimum clears the undo log, so a rewind returns to the best mesh; only
    a rise of more than ``tol`` moves the reference and restarts the window.
    """
    current = heaps.key2[heaps.heap2[0]]
    history.steps[recorded] = st.steps
    history.minima[recorded] = current
    history.means[recorded] = st.q_sum / num_cells
    if current > st.best_min:
        st.best_min = current
        st.undo_length = 0
        if current > st.reference_min + tol:
            st.reference_min = current
            st.stalled_cycles = 0
            return False
    # Cycles since the last new best all count here, so the undo log (cleared at every
    # new best) never holds more than ``patience`` cycles of moves.
    st.stalled_cycles += 1
    return st.stalled_cycles >= patience


def make_sequential(TABS, name: str):
    """The resumable GETMe-sequential loop with the cell types' tables ``TABS`` compiled in."""
    EXT = ext_size(TABS)
    KMAX = max(int(tab.num_nodes) for tab in TABS)

    def sequential_run(P, free, slide, topo, q, sigma, relaxation, heaps, scratch, undo,
                       state, limits, history):  # fmt: skip
        """GETMe sequential, resumable: runs at most ``max_cycles`` cycles of ``cycle`` steps.

        Each step picks the cell with the smallest ``key1 = q + penalty`` (``inf`` for
        cells without a free node), transforms, scales and relaxes it, writes its free
        nodes and keeps the move only if every cell touching a moved node stays valid.
        Penalties: +1e-4 for a rejected move, +1e-5 when the same cell is picked twice
        in a row, -1e-3 (not below 0) after a successful move. Sliding nodes move within
        their tangent plane or line (``slide``, ``_move_free_nodes``). ``key2 = q`` (``inf``
        without a free node) keeps the minimum over cells with a free node at
        ``heap2[0]``; every ``cycle`` steps it is compared with the best so far
        (``_end_of_cycle``). Counters and running values in ``state[0]`` (a
        ``SEQUENTIAL_STATE`` record, updated in place). Fills ``history`` per cycle; returns
        ``(status, cycles recorded)``.
        """
        cptr, cnodes, ctype, POLY = topo.cptr, topo.cnodes, topo.ctype, topo.poly
        penalty, key1, heap1, where1 = heaps.penalty, heaps.key1, heaps.heap1, heaps.where1
        cycle, patience, max_steps = limits.cycle, limits.patience, limits.max_steps
        max_cycles, tol = limits.max_cycles, limits.tol
        st = state[0]
        FR = topo.frames
        goal = size_goal(FR)
        poly_ext, poly_k = poly_sizes(POLY)
        ext = np.empty((1, max(EXT, poly_ext), 3), dtype=P.dtype)
        new = np.empty((1, max(KMAX, poly_k), 3), dtype=P.dtype)
        old = np.empty((max(KMAX, poly_k), 3), dtype=P.dtype)
        recorded = 0
        while True:
            if st.steps >= max_steps:
                return MAX_STEPS, recorded
            c = heap1[0]
            if key1[c] == math.inf:
                return NO_FREE_CELL, recorded
            if c == st.last_cell:
                penalty[c] += PENALTY_REPEAT
            st.last_cell = c
            k = load_real(P, cptr, cnodes, c, ext)
            to_frame(ext, k, FR, c)
            transform_of(ctype[c], c, k, ext, sigma, relaxation, goal, new, TABS, POLY)
            start = cptr[c]
            from_frame(new, k, FR, c, P, cnodes[start])
            _move_free_nodes(P, free, slide, cnodes, start, k, new, old)
            st.stamp += 1
            ok, nt = _evaluate_touched(P, free, topo, start, k, ext, scratch, st.stamp, TABS)
            if ok and st.undo_length + k > undo.node.shape[0]:
                ok = False  # undo log full (cannot happen with its sizing): refuse the move
            if ok:
                _commit(P, free, cnodes, start, k, old, q, heaps, scratch, nt, undo, st, c)
            else:
                _revert(P, free, cnodes, start, k, old)
                penalty[c] += PENALTY_INVALID
            key1[c] = q[c] + penalty[c]
            heap_update(heap1, where1, key1, c)
            st.steps += 1
            if st.steps % cycle == 0 or st.steps >= max_steps:
                stalled = _end_of_cycle(heaps, history, recorded, st, ctype.shape[0], patience,
                                        tol)  # fmt: skip
                recorded += 1
                if stalled:
                    return STALLED, recorded
                if recorded >= max_cycles:
                    return RUNNING, recorded

    return njit(**JIT)(named(sequential_run, f"sequential_run_{name}"))
