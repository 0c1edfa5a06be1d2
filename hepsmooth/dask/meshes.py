"""Partitioned mesh smoothing on Dask: GETMe with the mesh split into parts on the workers.

The client prepares the run exactly as :func:`hepsmooth.smooth_mesh` does
(``smoothing.prepare``: the same checks, held nodes, start state and untangling), splits the
kernels' cells into ``parts`` by recursive coordinate bisection and gives each part to a
Dask actor (:class:`Part`) on a worker, which keeps its cells, nodes and quality between
iterations. The method's phases then run on a :class:`PartitionedState`, the phases' step
API over the actors (``phases.execute``, as in one process; docs/adding-a-phase.md). Per
cell step (GETMe simultaneous: docs/spec.md §4 steps 1-3):

1. every part transforms its cells and sums ``Σ w Y`` and ``Σ w`` at its nodes; only the
   sums of the nodes shared between parts travel: the client adds them, in part order,
   and sends each part the totals of its shared nodes;
2. every part divides, moves its free nodes and measures its cells;
3. the invalid-cell reset runs in rounds: every part resets the free nodes of its invalid
   cells, the reset shared nodes are passed on, every part re-measures the cells touching
   any node reset in that round; until no part has an invalid cell;
4. the mean and minimum quality are reductions; the stop rule and the best-mesh rule are
   the phases' own (``phases.iterate``).

Nodes inside one part are summed in the same order as in one process, so they agree bit
for bit; a shared node's sum is the parts' partial sums added, which agrees to rounding.
GETMe sequential (``"getme"``'s second phase) runs on every part with its shared nodes
held, then once more on the whole mesh with only the shared nodes free (the client
gathers the positions for it); it is not the single-process sequential phase and is
compared with it by quality. A smart-Laplacian sweep exchanges twice: the neighbours'
coordinate sums (each edge summed by the lowest part that has it, so a neighbour counts
once) and then the test's quality sums and validity of the shared nodes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import InputError
from ..mesh.arrays import MeshArrays
from ..mesh.loops import MeshState
from ..mesh.partition import rcb
from ..mesh.phases import Log, PhaseResult, SequentialParameters, execute
from ..mesh.results import MeshHistory
from ..mesh.smoothing import RunOptions, finish, prepare
from ..methods import DEFAULT_MESH_METHOD
from .cluster import local_client


class Part:
    """One part of the mesh on a worker (a Dask actor): its cells, nodes and quality.

    ``shared``: local indices of the nodes other parts have too (ascending).
    """

    def __init__(self, A: MeshArrays, P: np.ndarray, free: np.ndarray, shared: np.ndarray,
                 owned: np.ndarray, edges: np.ndarray, threads: int = 1) -> None:  # fmt: skip
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
        self.state = MeshState(A, P, free)
        self.shared = shared
        self.owned = owned  # nodes this part counts (a shared node: its lowest part)
        self.edges = A.edge_pairs[edges]  # the edges this part sums (``edges``: a mask)
        self.best = self.state.P.copy()
        self.sums = np.zeros((len(P), 4))
        self.P_old = self.state.P
        self.was_reset = np.zeros(len(P), dtype=bool)
        self.bad = np.zeros(0, dtype=np.int64)
        self.round = np.zeros(0, dtype=np.int64)

    # -- measures ---------------------------------------------------------------------------

    def summary(self) -> tuple[float, float, int]:
        """``(Σ q, min q, cells)`` of this part."""
        q = self.state.q
        return float(q.sum()), float(q.min()) if len(q) else np.inf, len(q)

    # -- one simultaneous iteration -----------------------------------------------------------

    def node_sums(self, kernel: str, args: tuple) -> np.ndarray:
        """Step 1: every cell transformed by ``kernel`` (``MeshState.transform_cells``),
        ``(Σ w Y, Σ w)`` at every node; returns the shared nodes' ``(S, 4)``."""
        self.state.transform_cells(kernel, args)
        self.state.node_sums(self.sums)
        return self.sums[self.shared]

    def move(self, shared_totals: np.ndarray) -> bool:
        """Step 2: the shared nodes' totals in, every free node to its average, cells measured;
        True if a cell is invalid (the reset rounds follow)."""
        s = self.state
        self.sums[self.shared] = shared_totals
        num, den = self.sums[:, :3], self.sums[:, 3]
        move = s.free & (den > 0.0)
        new = s.P.copy()
        new[move] = num[move] / den[move, None]
        return self._moved(new)

    def _moved(self, new: np.ndarray) -> bool:
        s = self.state
        self.P_old, s.P = s.P, new
        s.evaluate()
        self.was_reset[:] = False
        self.bad = np.flatnonzero(~s.valid)
        return len(self.bad) > 0

    # -- one smart-Laplacian sweep ---------------------------------------------------------

    def neighbour_sums(self) -> np.ndarray:
        """``(Σ x_j, count)`` over each node's edge neighbours along this part's own edges;
        returns the shared nodes' ``(S, 4)`` (an edge of several parts counts once)."""
        P, (a, b) = self.state.P, self.edges.T
        sums = np.zeros((len(P), 4))
        both, other = np.concatenate([a, b]), np.concatenate([b, a])
        order = np.lexsort((other, both))  # neighbours in ascending order, as in one process
        both, other = both[order], other[order]
        for d in range(3):
            sums[:, d] = np.bincount(both, weights=P[other, d], minlength=len(P))
        sums[:, 3] = np.bincount(both, minlength=len(P))
        self.sums = sums
        return sums[self.shared]

    def laplace_test(self, shared_totals: np.ndarray) -> np.ndarray:
        """Candidates (the neighbours' mean) and the test of every free node over this part's
        cells; returns the shared nodes' ``(old Σ q, new Σ q, valid)`` ``(S, 3)``."""
        s = self.state
        self.sums[self.shared] = shared_totals
        count = self.sums[:, 3]
        self.cand = self.sums[:, :3] / np.maximum(count, 1)[:, None]
        self.test = np.empty((len(s.P), 3))
        s.laplace_sums(self.cand, count, self.test)
        return self.test[self.shared]

    def laplace_move(self, shared_totals: np.ndarray) -> bool:
        """Accept the candidates that keep every cell valid and raise the summed quality, then
        measure (as :meth:`move`); True if a cell is invalid."""
        s = self.state
        self.test[self.shared] = shared_totals
        old, new, ok = self.test.T
        accept = s.free & (self.sums[:, 3] > 0) & (ok > 0) & (new > old)
        P = s.P.copy()
        P[accept] = self.cand[accept]
        return self._moved(P)

    def reset_own(self) -> np.ndarray:
        """A reset round, first half: put the free nodes of the invalid cells back; returns
        which shared nodes were reset (positions in ``shared``)."""
        s, A = self.state, self.state.A
        nodes = np.unique(A.cnodes[_slots(A, self.bad)]) if len(self.bad) else self.bad
        nodes = nodes[s.free[nodes] & ~self.was_reset[nodes]]
        self._reset(nodes)
        return np.flatnonzero(np.isin(self.shared, nodes))

    def reset_remote(self, shared_positions: np.ndarray) -> tuple[int, bool]:
        """Second half: reset the shared nodes other parts reset, re-measure the cells touching
        a node reset this round; returns ``(nodes reset this round, a cell still invalid)``."""
        s, A = self.state, self.state.A
        nodes = self.shared[shared_positions]
        nodes = nodes[s.free[nodes] & ~self.was_reset[nodes]]
        self._reset(nodes)
        touched = np.zeros(A.num_points, dtype=bool)
        touched[self.round] = True
        cells = A.cells_touching(touched)
        s.evaluate()  # cells not touched keep their values: their nodes did not move
        self.bad = np.flatnonzero(cells & ~s.valid)
        n, self.round = int(self.owned[self.round].sum()), np.zeros(0, dtype=np.int64)
        return n, len(self.bad) > 0

    def _reset(self, nodes: np.ndarray) -> None:
        self.state.P[nodes] = self.P_old[nodes]
        self.was_reset[nodes] = True
        self.round = np.union1d(self.round, nodes)

    # -- the best mesh, the sequential phase, results ----------------------------------------

    def keep_best(self) -> None:
        np.copyto(self.best, self.state.P)

    def restore_best(self) -> None:
        self.state.P[...] = self.best
        self.state.evaluate()

    def sequential(self, p: SequentialParameters) -> tuple[int, bool]:
        """GETMe sequential on this part with its shared nodes held: ``(steps, converged)``."""
        s = self.state
        free = s.free.copy()
        s.free[self.shared] = False
        try:
            return s.sequential(p, Log(MeshHistory()))
        finally:
            s.free = free

    def set_points(self, P: np.ndarray) -> None:
        self.state.P[...] = P
        self.state.evaluate()

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(P, q, valid)`` of this part."""
        return self.state.P, self.state.q, self.state.valid


def _slots(A: MeshArrays, cells: np.ndarray) -> np.ndarray:
    sizes = A.cptr[cells + 1] - A.cptr[cells]
    return np.repeat(A.cptr[cells] - np.cumsum(np.r_[0, sizes[:-1]]), sizes) + np.arange(
        sizes.sum()
    )


@dataclass
class _Gathered:
    """The whole mesh's final positions and per-cell quality (what ``finish`` reads)."""

    A: MeshArrays
    P: np.ndarray
    q: np.ndarray
    valid: np.ndarray


def run_options(method: str, options: dict[str, Any]) -> RunOptions:
    """``smooth_mesh``'s keyword ``options`` validated (unknown ones refused); boundary
    layers ``"auto"`` are held (the parts cannot slide nodes)."""
    run = RunOptions.of(method, **options)
    if run.objective.objective is not None:
        raise InputError(
            "objective= (--objective) is not partitioned: smooth without parts (--parts)"
        )
    if run.policy.layers == "auto":
        run = replace(run, policy=replace(run.policy, layers="hold"))
    return run


def refuse_sliding(sliding: bool) -> None:
    """The partitioned drivers cannot slide nodes (a node's projection needs the whole
    surface): a one-line error naming what to do instead."""
    if sliding:
        raise InputError(
            "sliding nodes (boundary, interfaces, tagged cells or boundary layers set to "
            "'slide') are not partitioned: smooth without parts (--parts), or hold them"
        )


def smooth_mesh(
    mesh: Any,
    parts: int = 2,
    client: Any = None,
    method: str = DEFAULT_MESH_METHOD,
    *,
    threads: int = 1,
    return_info: bool = False,
    **options: Any,
):
    """:func:`hepsmooth.smooth_mesh` with the mesh split into ``parts`` on Dask workers.

    ``mesh``: a mesh (anything ``smooth_mesh`` takes) or a file path; ``client``: a
    ``distributed.Client`` (default: a ``LocalCluster`` of ``parts`` single-threaded
    worker processes, started and stopped here); ``threads``: numba threads per part;
    ``options``: ``smooth_mesh``'s. Returns what ``smooth_mesh`` returns; ``MeshInfo.parts``
    and ``MeshInfo.exchanged_bytes`` say how it was split and what travelled. Every method
    and phase (see the module docstring); sliding nodes (``boundary="slide"``, sliding
    interfaces or tagged nodes) are refused (:func:`refuse_sliding`).
    """
    if isinstance(mesh, (str,)) or hasattr(mesh, "__fspath__"):
        from ..io import read

        mesh = read(mesh)
    if isinstance(parts, bool) or not isinstance(parts, int) or parts < 1:
        raise InputError(f"parts must be a whole number >= 1, got {parts!r}")
    run = prepare(mesh, run_options(method, options))
    if parts > run.state.A.num_cells:
        raise InputError(f"parts must be at most the {run.state.A.num_cells} cells, got {parts}")
    if run.roles.slider is not None and run.state.A.polygons is not None:
        if run.state.A.polygons.plane is None:
            raise InputError(
                "a surface mesh's nodes slide within it, and sliding nodes are not"
                " partitioned: smooth it without parts (--parts)"
            )
    refuse_sliding(run.roles.slider is not None)
    with local_client(client, parts) as c:
        return _smooth(run, parts, c, threads, return_info)


def _smooth(run, parts: int, client: Any, threads: int, want: bool):
    import time

    A = run.state.A
    cells, subs, node_ids, shared = split(A, run.state.P, parts)
    owned = lowest_owner(node_ids)
    pairs = [ids[sub.edge_pairs] for sub, ids in zip(subs, node_ids, strict=True)]
    edges_owned = lowest_owner([edge_keys(e, A.num_points) for e in pairs])
    futures = [  # the parts' arrays scattered first: no large task graph to send
        client.submit(
            Part,
            *client.scatter(
                [sub, run.state.P[ids], run.state.free[ids], sh, owned[p], edges_owned[p]]
            ),
            threads,
            actor=True,
        )
        for p, (sub, ids, sh) in enumerate(zip(subs, node_ids, shared, strict=True))
    ]
    actors = client.gather(futures)
    setup = time.perf_counter() - run.t0  # the client's preparation, the split, the actors
    shared_global = [ids[sh] for ids, sh in zip(node_ids, shared, strict=True)]

    def sequential(st: PartitionedState, p: SequentialParameters, log: Log):
        return _sequential(run, st, p, cells, node_ids, log)

    state = PartitionedState(actors, _Exchange(shared_global), sequential)
    outcome = PhaseResult()  # the start and the untangling rounds were done in this process
    if not run.untangled.invalid_after:
        outcome = execute(run.settings, state, Log(run.history, run.options.flags.progress))
    out = finish(run, _gather(A, run.state.P, actors, cells, node_ids), outcome, want)
    if want:
        out[1].parts, out[1].exchanged_bytes = parts, state.exchange.bytes_per_iteration
        out[1].setup_seconds = setup
    return out


def split(A: MeshArrays, P: np.ndarray, parts: int):
    """Cells per part (internal ids), each part's nodes (global ids) and shared nodes (local)."""
    sizes = np.diff(A.cptr)
    centroids = (
        np.add.reduceat(P[A.cnodes], A.cptr[:-1]) / sizes[:, None] if A.num_cells else P[:0]
    )
    part = rcb(centroids, parts)
    cells = [np.flatnonzero(part == p) for p in range(parts)]
    subs, node_ids = zip(*(A.subset(c) for c in cells), strict=True)
    count = np.zeros(A.num_points, dtype=np.int64)
    for ids in node_ids:
        count[ids] += 1
    shared = [np.flatnonzero(count[ids] > 1) for ids in node_ids]
    return cells, list(subs), list(node_ids), shared


def lowest_owner(keys: list[np.ndarray]) -> list[np.ndarray]:
    """Per part, which of its ``keys`` (node ids, or edge keys) it is the lowest part to have:
    the one part that counts a shared node or sums a shared edge."""
    seen = np.zeros(0, dtype=np.int64)
    out = []
    for k in keys:
        out.append(~np.isin(k, seen))
        seen = np.union1d(seen, k)
    return out


def edge_keys(pairs: np.ndarray, num_points: int) -> np.ndarray:
    """One int64 per edge ``(i, j)`` of global node ids, whichever way round."""
    pairs = np.sort(pairs, axis=1)
    return pairs[:, 0] * np.int64(num_points) + pairs[:, 1]


class _Exchange:
    """Adds the shared nodes' sums of every part (in part order) and hands each its totals."""

    def __init__(self, shared_global: list[np.ndarray]) -> None:
        self.keys = np.unique(np.concatenate(shared_global)) if shared_global else np.zeros(0)
        self.where = [np.searchsorted(self.keys, g) for g in shared_global]
        self.bytes_per_iteration = 2 * sum(len(g) for g in shared_global) * 4 * 8

    def totals(self, partial: list[np.ndarray], valid_column: int | None = None) -> list:
        """Every part's shared rows added over the parts (in part order; a ``valid_column``
        of 1/0 flags is combined by ``min`` instead: valid only if valid in every part)."""
        total = np.zeros((len(self.keys), partial[0].shape[1] if partial else 4))
        if valid_column is not None:
            total[:, valid_column] = 1.0
        for where, rows in zip(self.where, partial, strict=True):
            if valid_column is None:
                total[where] += rows  # each node at most once per part: no repeated index
                continue
            flags = np.minimum(total[where, valid_column], rows[:, valid_column])
            total[where] += rows
            total[where, valid_column] = flags
        return [total[where] for where in self.where]

    def union(self, reset: list[np.ndarray]) -> list[np.ndarray]:
        """Which shared nodes each part must reset, from the parts' own reset positions."""
        hit = np.zeros(len(self.keys), dtype=bool)
        for where, positions in zip(self.where, reset, strict=True):
            hit[where[positions]] = True
        return [np.flatnonzero(hit[where]) for where in self.where]


def _each(actors, name: str, *args_per_actor) -> list:
    """Call ``name`` on every actor (one argument list per actor, or none) and wait for all."""
    if args_per_actor:
        calls = [
            getattr(a, name)(*args)
            for a, args in zip(actors, zip(*args_per_actor, strict=True), strict=True)
        ]
    else:
        calls = [getattr(a, name)() for a in actors]
    return [c.result() for c in calls]


def _same(actors, name: str, *args) -> list:
    return [c.result() for c in [getattr(a, name)(*args) for a in actors]]


def _quality(actors) -> tuple[float, float]:
    summaries = _same(actors, "summary")
    total = sum(s[0] for s in summaries)
    count = sum(s[2] for s in summaries)
    return total / max(count, 1), min(s[1] for s in summaries)


def _resets(actors, exchange: _Exchange, invalid: bool) -> int:
    """The invalid-cell reset in rounds (module docstring, step 3); returns the nodes reset."""
    resets = 0
    while invalid:
        own = _same(actors, "reset_own")
        done = _each(actors, "reset_remote", exchange.union(own))
        resets += sum(d[0] for d in done)
        invalid = any(d[1] for d in done)
    return resets


class PartitionedState:
    """The phases' step API (:class:`hepsmooth.mesh.phases.SmoothingState`) over the parts
    (module docstring): every phase runs on it as on one process's ``MeshState``.
    ``sequential``: the driver's GETMe sequential, ``(state, parameters, log) -> (steps,
    converged)``."""

    def __init__(self, actors: list, exchange: _Exchange, sequential: Any) -> None:
        self.actors, self.exchange = actors, exchange
        self._sequential = sequential
        self._quality: tuple[float, float] | None = None
        self._best_is_current = False

    def quality(self) -> tuple[float, float]:
        if self._quality is None:
            self._quality = _quality(self.actors)
        return self._quality

    def begin_phase(self, iterated: bool) -> None:
        """Nothing to mark: the parts slide no nodes and keep no origin."""

    def keep_best(self) -> None:
        _same(self.actors, "keep_best")
        self._best_is_current = True

    def restore_best(self) -> None:
        if not self._best_is_current:
            _same(self.actors, "restore_best")
            self.moved()
        self._best_is_current = True

    def cell_step(self, kernel: str, args: tuple) -> int:
        self.moved()
        partial = _same(self.actors, "node_sums", kernel, args)
        moved = _each(self.actors, "move", self.exchange.totals(partial))
        return _resets(self.actors, self.exchange, any(moved))

    def laplace_step(self) -> int:
        """The neighbours' sums, then the cells' test, both completed across parts."""
        self.moved()
        sums = self.exchange.totals(_same(self.actors, "neighbour_sums"))
        tests = self.exchange.totals(_each(self.actors, "laplace_test", sums), valid_column=2)
        return _resets(self.actors, self.exchange, any(_each(self.actors, "laplace_move", tests)))

    def sequential(self, p: SequentialParameters, log: Log) -> tuple[int, bool]:
        return self._sequential(self, p, log)

    def moved(self) -> None:
        """The parts' positions changed (after a step, or a pass outside the step API)."""
        self._quality, self._best_is_current = None, False


def _sequential(run, state: PartitionedState, p, cells, node_ids, log: Log):
    """GETMe sequential per part (shared nodes held), then once over the shared nodes."""
    steps = sum(n for n, _ in _same(state.actors, "sequential", p))
    log.history.kept = None  # the parts' cycles have no entries; the pass below may keep one
    A = run.state.A
    whole = _gather(A, run.state.P, state.actors, cells, node_ids)
    interface = np.zeros(A.num_points, dtype=bool)
    keys = state.exchange.keys
    interface[keys.astype(np.int64)] = True
    client_state = MeshState(A, whole.P, run.state.free & interface)
    more, converged = client_state.sequential(p, log)
    _scatter(state.actors, client_state.P, node_ids)
    state.moved()
    return steps + more, converged


def _scatter(actors, P: np.ndarray, node_ids) -> None:
    """Every part's nodes to ``P`` (after the client-side interface pass)."""
    _each(actors, "set_points", [P[ids] for ids in node_ids])


def _gather(A: MeshArrays, P0: np.ndarray, actors, cells, node_ids) -> _Gathered:
    P = P0.copy()
    q = np.empty(A.num_cells)
    valid = np.empty(A.num_cells, dtype=bool)
    for (Pp, qp, vp), c, ids in zip(_same(actors, "result"), cells, node_ids, strict=True):
        P[ids] = Pp
        q[c], valid[c] = qp, vp
    return _Gathered(A, P, q, valid)
