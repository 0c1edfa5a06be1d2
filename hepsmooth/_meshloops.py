"""The iteration loops of mesh smoothing (SPEC §4), over validated inputs.

``MeshState`` owns the node positions and per-cell quality of one smoothing run
and the kernel buffers; the loop functions drive it and record a history. The
public API (``hepsmooth.meshsmooth``) validates arguments and builds the state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._meshdata import KMAX, MeshArrays

#: Steps per GETMe-sequential cycle and cycles without a better minimum before it stops.
SEQ_CYCLE = 100
SEQ_PATIENCE = 20
#: Sequential cycles per kernel call (the progress callback runs between calls).
SEQ_CYCLES_PER_CALL = 10

Progress = Callable[[int, float, float], object]


@dataclass
class MeshHistory:
    """Quality after every iteration (simultaneous, Laplacian) or sequential cycle.

    Entry 0 is the start mesh (phase ``"start"``); ``step`` counts iterations
    within the phase (sequential: steps, one cycle = 100 steps).
    """

    phase: list[str] = field(default_factory=list)
    step: list[int] = field(default_factory=list)
    mean: list[float] = field(default_factory=list)
    min: list[float] = field(default_factory=list)

    def add(self, phase: str, step: int, mean: float, minimum: float) -> None:
        self.phase.append(phase)
        self.step.append(int(step))
        self.mean.append(float(mean))
        self.min.append(float(minimum))


class MeshState:
    """Node positions ``P (P, 3)``, quality ``q (C,)``/``valid (C,)`` and kernel buffers."""

    def __init__(self, arrays: MeshArrays, points: np.ndarray, free: np.ndarray) -> None:
        self.A = arrays
        self.P = np.array(points, dtype=np.float64, order="C")
        self.free = np.ascontiguousarray(free, dtype=np.bool_)
        C = arrays.num_cells
        self.q = np.empty(C)
        self.valid = np.empty(C, dtype=np.bool_)
        self._Y: np.ndarray | None = None
        self._w: np.ndarray | None = None
        self._next: np.ndarray | None = None
        self.evaluate()

    # -- measures -----------------------------------------------------------------------

    def evaluate(self) -> None:
        """Recompute ``q`` and ``valid`` of every cell at ``P``."""
        from .kernels import mesh as km

        for t, (c0, c1) in self.A.type_ranges.items():
            km.KERNELS[t].evaluate(self.P, c0, c1, self.A.cptr, self.A.cnodes, self.q, self.valid)

    @property
    def mean(self) -> float:
        return float(self.q.mean())

    @property
    def min(self) -> float:
        return float(self.q.min())

    # -- one simultaneous / Laplacian iteration -------------------------------------------

    def _buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._Y is None:
            self._Y = np.empty((len(self.A.cnodes), 3))
            self._w = np.empty(self.A.num_cells)
            self._next = np.empty_like(self.P)
        return self._Y, self._w, self._next  # type: ignore[return-value]

    def _accept(self, new: np.ndarray) -> int:
        """Make ``new`` the current positions after the invalid-cell reset; returns #resets."""
        from .kernels import mesh as km

        A = self.A
        old = self.P
        self.P = new
        self._next = old  # the old positions' buffer is reused next iteration
        self.evaluate()
        return km.reset_invalid(
            self.P, old, A.cptr, A.cnodes, A.ctype, A.ns_ptr, A.ns_slot, A.slot_cell,
            self.free, self.q, self.valid,
        )  # fmt: skip

    def getme_step(self, sigma: float, relaxation: float, eta: float) -> int:
        """One GETMe simultaneous iteration (SPEC §4 steps 1-3); returns #nodes reset."""
        from .kernels import mesh as km

        A = self.A
        Y, w, new = self._buffers()
        for t, (c0, c1) in A.type_ranges.items():
            km.KERNELS[t].getme(
                self.P, c0, c1, A.cptr, A.cnodes, self.q, sigma, relaxation, eta, Y, w
            )
        km.average_nodes(self.P, Y, w, A.ns_ptr, A.ns_slot, A.slot_cell, self.free, new)
        return self._accept(new)

    def laplace_step(self) -> int:
        """One smart-Laplacian pass (SPEC §4) plus the invalid-cell reset; returns #resets."""
        from .kernels import mesh as km

        A = self.A
        _, _, new = self._buffers()
        nn_ptr, nn_idx = A.neighbours
        km.laplace_candidates(
            self.P, nn_ptr, nn_idx, A.ns_ptr, A.ns_slot, A.slot_cell, self.free,
            A.cptr, A.cnodes, A.ctype, self.q, new,
        )  # fmt: skip
        return self._accept(new)

    def free_cells(self) -> np.ndarray:
        """Mask ``(C,)`` of cells with at least one free node."""
        return self.A.cells_touching(self.free)


def run_iterations(
    state: MeshState,
    step: Callable[[], int],
    phase: str,
    max_iter: int,
    tol: float,
    history: MeshHistory,
    progress: Progress | None,
) -> tuple[int, bool]:
    """Iterate ``step`` (SPEC §4 termination): stop when the mean quality improves by
    ``<= tol`` or after ``max_iter`` iterations; leave the best mesh (by mean quality,
    the start included) in ``state``. Returns ``(iterations done, stopped by tol)``.
    """
    best_P = state.P.copy()
    best_mean = prev = state.mean
    it = 0
    converged = False
    while it < max_iter:
        step()
        it += 1
        mean, minimum = state.mean, state.min
        history.add(phase, it, mean, minimum)
        if progress is not None:
            progress(it, mean, minimum)
        if mean > best_mean:
            best_mean = mean
            np.copyto(best_P, state.P)
        if mean - prev <= tol:
            converged = True
            break
        prev = mean
    if not np.array_equal(best_P, state.P):
        state.P[...] = best_P
        state.evaluate()
    return it, converged


def run_sequential(
    state: MeshState,
    sigma: float,
    relaxation: float,
    max_steps: int,
    history: MeshHistory,
    progress: Progress | None,
) -> tuple[int, bool]:
    """GETMe sequential (SPEC §4) on ``state``; leaves the best-minimum mesh there.

    Returns ``(steps done, stopped because the minimum stalled or no cell can move)``.
    """
    from .kernels import mesh as km

    A, C = state.A, state.A.num_cells
    movable = state.free_cells()
    penalty = np.zeros(C)
    key1 = np.where(movable, state.q, np.inf)
    key2 = key1.copy()
    heap1, where1 = np.empty(C, np.int64), np.empty(C, np.int64)
    heap2, where2 = np.empty(C, np.int64), np.empty(C, np.int64)
    km.heap_build(heap1, where1, key1)
    km.heap_build(heap2, where2, key2)
    stamp = np.zeros(C, dtype=np.int64)
    touched = np.empty(KMAX * max(A.max_node_cells, 1), dtype=np.int64)
    tq = np.empty(len(touched))
    # The log holds the moves since the best mesh: at most SEQ_PATIENCE + 1 cycles.
    cap = (SEQ_PATIENCE + 1) * SEQ_CYCLE * KMAX
    undo_node, undo_pos = np.empty(cap, np.int64), np.empty((cap, 3))
    istate = np.array([-1, 0, 0, 0, 0], dtype=np.int64)
    start_min = float(key2[heap2[0]]) if C else np.inf
    fstate = np.array([start_min, float(state.q.sum())])
    hist_step = np.empty(SEQ_CYCLES_PER_CALL, np.int64)
    hist_min, hist_mean = np.empty(SEQ_CYCLES_PER_CALL), np.empty(SEQ_CYCLES_PER_CALL)
    status = km.RUNNING
    while status == km.RUNNING:
        status, n = km.sequential_run(
            state.P, state.free, A.cptr, A.cnodes, A.ctype, A.ns_ptr, A.ns_slot,
            A.slot_cell, state.q, sigma, relaxation, penalty, key1, heap1, where1, key2,
            heap2, where2, stamp, touched, tq, undo_node, undo_pos, istate, fstate,
            SEQ_CYCLE, SEQ_PATIENCE, max_steps, SEQ_CYCLES_PER_CALL, hist_step, hist_min,
            hist_mean,
        )  # fmt: skip
        for i in range(n):
            history.add("sequential", hist_step[i], hist_mean[i], hist_min[i])
        if progress is not None and n:
            progress(int(istate[1]), float(hist_mean[n - 1]), float(hist_min[n - 1]))
    km.sequential_rewind(state.P, undo_node, undo_pos, int(istate[3]))
    state.evaluate()
    return int(istate[1]), status in (km.STALLED, km.NO_FREE_CELL)
