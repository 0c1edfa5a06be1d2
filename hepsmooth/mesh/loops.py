"""The one-process smoothing state and GETMe sequential's loop (docs/spec.md §4).

``MeshState`` owns the node positions and per-cell quality of one smoothing run and the
kernel buffers, and offers the step API that the phases drive
(:class:`hepsmooth.mesh.phases.SmoothingState`); :func:`run_sequential` is the sequential
phase's loop around its compiled kernel. :func:`hepsmooth.smooth_mesh` validates the
arguments and builds the state (``smoothing.prepare``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..elements.cells import MAX_NODES
from . import passes
from .arrays import MeshArrays
from .model import coordinates
from .results import MeshHistory, Progress

#: Steps per GETMe-sequential cycle and cycles without a better minimum before it stops.
SEQ_CYCLE = 100
SEQ_PATIENCE = 20
#: Sequential cycles per kernel call (the progress callback runs between calls).
SEQ_CYCLES_PER_CALL = 10


class MeshState:
    """Node positions ``P (P, 3)`` (float32 or float64, as ``points``: the passes compute in
    that type), quality ``q (C,)``/``valid (C,)`` and kernel buffers."""

    def __init__(
        self, arrays: MeshArrays, points: np.ndarray, free: np.ndarray, slider: Any = None
    ) -> None:
        self.A = arrays
        self.P = coordinates(points, copy=True)
        self.free = np.ascontiguousarray(free, dtype=np.bool_)
        self.slider = slider  # sliding nodes: free, projected back after every step
        #: The sliding floor (docs/spec.md §4.3): the minimum quality at the start of the
        #: phase; a projection may not take a cell below it. None: nothing slides.
        self.floor: float | None = None
        self._slide_cells: np.ndarray | None = None
        #: ``(positions, minimum quality)`` where the run's first iterated phase started;
        #: the sequential phase of combined GETMe falls back to it (:func:`run_sequential`).
        self.origin: tuple[np.ndarray, float] | None = None
        C = arrays.num_cells
        self.q = np.empty(C)
        self.valid = np.empty(C, dtype=np.bool_)
        self._Y: np.ndarray | None = None
        self._w: np.ndarray | None = None
        self._next: np.ndarray | None = None
        self._best: np.ndarray | None = None
        self.evaluate()

    # -- measures -----------------------------------------------------------------------

    def set_frames(self, frames: Any) -> None:
        """Measure and transform every cell in its target frame from now on
        (``kernels.mesh.Frames``, docs/spec.md §4.11); re-evaluated."""
        self.A = self.A.with_frames(frames)
        self.evaluate()

    def evaluate(self) -> None:
        """Recompute ``q`` and ``valid`` of every cell at ``P``."""
        for t, (c0, c1) in self.A.type_ranges.items():
            passes.range_kernels(self.A, t).evaluate(
                self.P, c0, c1, self.A.cptr, self.A.cnodes, self.q, self.valid
            )

    @property
    def mean(self) -> float:
        return float(self.q.mean())

    @property
    def min(self) -> float:
        return float(self.q.min())

    def start_floor(self) -> None:
        """Set the sliding floor to the current minimum quality (a phase starts)."""
        self.floor = self.min if self.slider is not None and len(self.q) else None

    @property
    def slide_cells(self) -> np.ndarray:
        """``(C,)`` bool: the cells holding a sliding node."""
        if self._slide_cells is None:
            mask = np.zeros(len(self.P), dtype=bool)
            if self.slider is not None:
                mask[self.slider.nodes] = True
            self._slide_cells = self.A.cells_touching(mask)
        return self._slide_cells

    def reset_below_floor(self, old: np.ndarray, cells: np.ndarray | None = None) -> int:
        """The sliding floor (docs/spec.md §4.3): while a cell of ``cells (C,) bool`` (default:
        those with a sliding node) is valid but below ``floor``, put its free nodes back to
        ``old`` as the invalid-cell reset does (then re-evaluated). Ends: every cell is at
        or above the floor at ``old``. Returns the nodes reset; 0 without a floor."""
        if self.floor is None:
            return 0
        cells = self.slide_cells if cells is None else cells
        reset_invalid = passes.mixed_passes(self.A).reset_invalid
        n = 0
        while True:
            low = cells & self.valid & (self.q < self.floor)
            if not low.any():
                return n
            self.valid[low] = False  # the reset kernel re-evaluates them
            n += reset_invalid(self.P, old, self.A.topo, self.free, self.q, self.valid)

    # -- the step API of the phases (hepsmooth.mesh.phases.SmoothingState) ---------------

    def quality(self) -> tuple[float, float]:
        """``(mean, min)`` normalized quality now."""
        return self.mean, self.min

    def begin_phase(self, iterated: bool) -> None:
        """A phase starts: the sliding floor; an iterated phase (simultaneous, Laplacian)
        that is the run's first also marks its start as the origin that combined GETMe's
        sequential phase falls back to (:func:`run_sequential`)."""
        self.start_floor()
        if iterated and self.origin is None:
            self.origin = (self.P.copy(), self.min)

    def keep_best(self) -> None:
        """Remember ``P`` as the best mesh."""
        if self._best is None:
            self._best = self.P.copy()
        else:
            np.copyto(self._best, self.P)

    def restore_best(self) -> None:
        """Go back to the best mesh remembered (re-evaluated if it differs)."""
        if self._best is not None and not np.array_equal(self._best, self.P):
            self.P[...] = self._best
            self.evaluate()

    def cell_step(self, kernel: str, args: tuple, reset: bool = True) -> int:
        """One simultaneous iteration with the per-type cell kernel ``kernel``
        (:func:`transform_cells`), nodes to the weighted mean of their images
        (docs/spec.md §4 steps 1-3); returns #nodes reset. ``reset=False`` leaves step 3
        out."""
        from ..kernels.mesh.mixed import average_nodes

        Y, w = self.transform_cells(kernel, args)
        if self._next is None:
            self._next = np.empty_like(self.P)
        average_nodes(self.P, Y, w, self.A.topo, self.free, self._next)
        return self._accept(self._next, reset)

    def transform_cells(self, kernel: str, args: tuple) -> tuple[np.ndarray, np.ndarray]:
        """``(Y (slots, 3), w (C,))``: every cell's images of its nodes and its weight, by the
        per-type kernel ``kernel`` of :func:`hepsmooth.mesh.passes.range_kernels`, called as
        ``kernel(P, c0, c1, cptr, cnodes, q, *args, Y, w)`` (buffers reused)."""
        A = self.A
        if self._Y is None:
            self._Y = np.empty((len(A.cnodes), 3), dtype=self.P.dtype)
            self._w = np.empty(A.num_cells)
        for t, (c0, c1) in A.type_ranges.items():
            f = getattr(passes.range_kernels(A, t), kernel)
            f(self.P, c0, c1, A.cptr, A.cnodes, self.q, *args, self._Y, self._w)
        return self._Y, self._w  # type: ignore[return-value]

    def node_sums(self, out: np.ndarray) -> None:
        """``out (P, 4)``: ``Σ w Y`` and ``Σ w`` at every node of the last
        :meth:`transform_cells` (a part of a partitioned run adds other parts' sums)."""
        from ..kernels.mesh.mixed import node_sums

        node_sums(self._Y, self._w, self.A.topo, out)

    def getme_step(self, sigma: float, relaxation: float, eta: float, reset: bool = True) -> int:
        """One GETMe simultaneous iteration (:meth:`cell_step` with the ``getme`` kernel);
        ``reset=False``: "basic GETMe simultaneous", which untangling uses."""
        return self.cell_step("getme", (sigma, relaxation, eta), reset)

    def laplace_step(self) -> int:
        """One smart-Laplacian pass (docs/spec.md §4) plus the invalid-cell reset; returns
        #resets."""
        if self._next is None:
            self._next = np.empty_like(self.P)
        candidates = passes.mixed_passes(self.A).laplace_candidates
        candidates(self.P, self.A.neighbours, self.A.topo, self.free, self.q, self._next)
        return self._accept(self._next)

    def laplace_sums(self, candidates: np.ndarray, count: np.ndarray, out: np.ndarray) -> None:
        """``out (P, 3)``: each free node's summed quality of its cells now and with the node
        at its candidate, and whether they stay valid (the smart Laplacian's test)."""
        sums = passes.mixed_passes(self.A).laplace_sums
        sums(self.P, candidates, count, self.A.topo, self.free, self.q, out)

    def sequential(self, p: Any, log: Any) -> tuple[int, bool]:
        """GETMe sequential (:func:`run_sequential`) with ``p``
        (:class:`~hepsmooth.mesh.phases.SequentialParameters`)."""
        return run_sequential(self, p.sigma, p.relaxation, p.max_steps, p.tol, log.history,
                              log.progress, announce=False)  # fmt: skip

    def _accept(self, new: np.ndarray, reset: bool = True) -> int:
        """Make ``new`` the current positions after the invalid-cell reset (unless not
        ``reset``); returns #resets."""
        old = self.P
        if self.slider is not None:  # before the reset: it undoes moves that invert a cell
            self.slider.project(new)
        self.P = new
        self._next = old  # the old positions' buffer is reused next iteration
        self.evaluate()
        if not reset:
            return 0
        reset_invalid = passes.mixed_passes(self.A).reset_invalid
        n = reset_invalid(self.P, old, self.A.topo, self.free, self.q, self.valid)
        return n + self.reset_below_floor(old)


def start_phase(progress: Progress | None, phase: str) -> None:
    """Tell a progress callback that has a ``phase(name)`` method which phase starts
    (``"simultaneous"``, ``"laplace"``: it counts iterations; ``"sequential"``: steps)."""
    hook = getattr(progress, "phase", None)
    if callable(hook):
        hook(phase)


def _heaps(state: MeshState):
    """The heaps of GETMe sequential (``kernels.mesh.sequential.Heaps``).

    ``key1 = q + penalty`` picks the next cell, ``key2 = q`` keeps the minimum at
    ``heap2[0]``; cells without a free node get ``inf`` in both.
    """
    from ..kernels.mesh.sequential import Heaps, heap_build

    C = state.A.num_cells
    key1 = np.where(state.A.cells_touching(state.free), state.q, np.inf)
    key2 = key1.copy()
    heap1, where1 = np.empty(C, np.int64), np.empty(C, np.int64)
    heap2, where2 = np.empty(C, np.int64), np.empty(C, np.int64)
    heap_build(heap1, where1, key1)
    heap_build(heap2, where2, key2)
    return Heaps(penalty=np.zeros(C), key1=key1, heap1=heap1, where1=where1, key2=key2,
                 heap2=heap2, where2=where2)  # fmt: skip


def _tangent_constraints(state: MeshState):
    """The sequential kernel's ``Sliding`` record: sliding nodes move in their tangent plane
    (kind 1, axis = normal) or along their curve (kind 2, axis = tangent)."""
    from ..kernels.mesh.sequential import Sliding

    P = len(state.P)
    if state.slider is None:
        return Sliding(kind=np.zeros(P, dtype=np.int64), axis=np.zeros((1, 3)))
    kind, axis = state.slider.tangent_constraints(P)
    return Sliding(kind=kind, axis=axis)


def _back_onto_surface(state: MeshState, start: np.ndarray) -> None:
    """Project the sliding nodes after the sequential phase (its tangent moves leave a curved
    surface by about d²/2R), then reset the nodes of any cell that inverted, or of any cell
    that fell below the sliding floor (the phase's start minimum), to ``start``."""
    state.slider.project(state.P)
    state.evaluate()
    reset = passes.mixed_passes(state.A).reset_invalid
    reset(state.P, start, state.A.topo, state.free, state.q, state.valid)
    state.reset_below_floor(start, np.ones(len(state.q), dtype=bool))


def run_sequential(
    state: MeshState,
    sigma: float,
    relaxation: float,
    max_steps: int,
    tol: float,
    history: MeshHistory,
    progress: Progress | None,
    announce: bool = True,
) -> tuple[int, bool]:
    """GETMe sequential (docs/spec.md §4) on ``state``; leaves the best-minimum mesh there.

    Stops after ``max_steps`` steps, or when the minimum quality over cells with a free
    node has not risen by more than ``tol`` in ``SEQ_PATIENCE`` cycles of ``SEQ_CYCLE``
    steps. Returns ``(steps done, stopped by that rule or because no cell can move)``.
    """
    from ..kernels.mesh import sequential as ks

    if announce:
        start_phase(progress, "sequential")
    A, C = state.A, state.A.num_cells
    free = state.free
    start = state.P.copy() if state.slider is not None else None
    state.start_floor()
    slide = _tangent_constraints(state)
    heaps = _heaps(state)
    kmax = max(MAX_NODES, A.max_cell_nodes)
    touched = np.empty(kmax * max(A.max_node_cells, 1), dtype=np.int64)
    scratch = ks.Scratch(stamp=np.zeros(C, dtype=np.int64), touched=touched,
                         touched_q=np.empty(len(touched)))  # fmt: skip
    # The log holds the moves since the best mesh: at most SEQ_PATIENCE + 1 cycles.
    cap = (SEQ_PATIENCE + 1) * SEQ_CYCLE * kmax
    undo = ks.UndoLog(node=np.empty(cap, np.int64),
                      position=np.empty((cap, 3), dtype=state.P.dtype))  # fmt: skip
    start_min = float(heaps.key2[heaps.heap2[0]]) if C else np.inf
    seq = ks.sequential_state(start_min, float(state.q.sum()))
    rows = SEQ_CYCLES_PER_CALL
    hist = ks.History(steps=np.empty(rows, np.int64), minima=np.empty(rows), means=np.empty(rows))
    limits = ks.Limits(cycle=SEQ_CYCLE, patience=SEQ_PATIENCE, max_steps=max_steps,
                       max_cycles=SEQ_CYCLES_PER_CALL, tol=float(tol))  # fmt: skip
    run = passes.sequential_run(A)
    status = ks.RUNNING
    best = start_min  # the kernel's rule: a cycle with a higher minimum is the new best
    while status == ks.RUNNING:
        status, n = run(state.P, free, slide, A.topo, state.q, sigma, relaxation, heaps,
                        scratch, undo, seq, limits, hist)  # fmt: skip
        steps, minima, means = hist.steps, hist.minima, hist.means
        for i in range(n):
            history.add("sequential", steps[i], means[i], minima[i])
            if minima[i] > best:  # the rewind below returns to this cycle's mesh
                best = minima[i]
                history.keep()
        if progress is not None and n:
            progress(int(seq["steps"][0]), float(means[n - 1]), float(minima[n - 1]))
    ks.sequential_rewind(state.P, undo.node, undo.position, int(seq["undo_length"][0]))
    if start is not None:
        _back_onto_surface(state, start)
    state.evaluate()
    steps, converged = int(seq["steps"][0]), status in (ks.STALLED, ks.NO_FREE_CELL)
    origin, state.origin = state.origin, None
    if origin is not None and state.min < origin[1]:
        # Combined GETMe never hands back a lower minimum than its start (docs/spec.md
        # §4.5): the sequential phase runs again from the start, with the steps left.
        np.copyto(state.P, origin[0])
        state.evaluate()
        history.add("restart", 0, state.mean, state.min)
        history.keep()
        if steps < max_steps:
            more, converged = run_sequential(state, sigma, relaxation, max_steps - steps, tol,
                                             history, progress)  # fmt: skip
            steps += more
    return steps, converged
