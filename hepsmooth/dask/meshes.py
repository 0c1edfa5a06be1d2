"""Partitioned mesh smoothing on Dask: GETMe with the mesh split into parts on the workers.

The client prepares the run exactly as :func:`hepsmooth.smooth_mesh` does (the same
checks, held nodes and start state), splits the kernels' cells into ``parts`` by recursive
coordinate bisection and gives each part to a Dask actor (:class:`Part`) on a worker,
which keeps its cells, nodes and quality between iterations. Per GETMe simultaneous
iteration (docs/spec.md §4 steps 1-3):

1. every part transforms its cells and sums ``Σ w Y`` and ``Σ w`` at its nodes; only the
   sums of the nodes shared between parts travel: the client adds them, in part order,
   and sends each part the totals of its shared nodes;
2. every part divides, moves its free nodes and measures its cells;
3. the invalid-cell reset runs in rounds: every part resets the free nodes of its invalid
   cells, the reset shared nodes are passed on, every part re-measures the cells touching
   any node reset in that round; until no part has an invalid cell;
4. the mean and minimum quality are reductions, and the stop rule and the best-mesh rule
   are ``smooth_mesh``'s.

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

import contextlib
import inspect
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..mesh import passes
from ..mesh.arrays import MeshArrays
from ..mesh.loops import MeshState, run_sequential, start_phase
from ..mesh.partition import rcb
from ..mesh.results import MeshHistory
from ..mesh.smoothing import OPTIONS, finish, prepare
from ..mesh.smoothing import smooth_mesh as _single
from ..methods import DEFAULT_MESH_METHOD, METHODS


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

    def node_sums(self, sigma: float, relaxation: float, eta: float) -> np.ndarray:
        """Step 1: ``(Σ w Y, Σ w)`` at every node; returns the shared nodes' ``(S, 4)``."""
        from ..kernels.mesh.mixed import node_sums

        s, A = self.state, self.state.A
        Y, w, _ = s._buffers()
        for t, (c0, c1) in A.type_ranges.items():
            passes.range_kernels(A, t).getme(s.P, c0, c1, A.cptr, A.cnodes, s.q, sigma,
                                             relaxation, eta, Y, w)  # fmt: skip
        node_sums(Y, w, A.topo, self.sums)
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
        sums = passes.mixed_passes(s.A).laplace_sums
        sums(s.P, self.cand, count, s.A.topo, s.free, s.q, self.test)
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

    def sequential(self, sigma: float, relaxation: float, max_steps: int, tol: float) -> int:
        """GETMe sequential on this part with its shared nodes held; returns the steps."""
        s = self.state
        free = s.free.copy()
        s.free[self.shared] = False
        try:
            steps, _ = run_sequential(s, sigma, relaxation, max_steps, tol, MeshHistory(), None)
        finally:
            s.free = free
        return steps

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


def _given(method: str, options: dict[str, Any]) -> dict[str, Any]:
    """``smooth_mesh``'s keyword options with its defaults filled in (unknown ones refused)."""
    params = inspect.signature(_single).parameters
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(f"smooth_mesh got unexpected options {', '.join(unknown)}")
    given = {k: params[k].default for k in OPTIONS}
    given.update(options)
    if given["layers"] == "auto":  # the parts cannot slide nodes: boundary layers are held
        given["layers"] = "hold"
    return given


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
    (see the module docstring); sliding nodes (``boundary="slide"``, sliding interfaces or
    tagged nodes) raise ``NotImplementedError``.
    """
    if isinstance(mesh, (str,)) or hasattr(mesh, "__fspath__"):
        from ..io import read

        mesh = read(mesh)
    if isinstance(parts, bool) or not isinstance(parts, int) or parts < 1:
        raise InputError(f"parts must be a whole number >= 1, got {parts!r}")
    run = prepare(mesh, method, _given(method, options))
    if parts > run.state.A.num_cells:
        raise InputError(f"parts must be at most the {run.state.A.num_cells} cells, got {parts}")
    if run.roles.slider is not None:
        raise NotImplementedError("sliding nodes are not partitioned; use hepsmooth.smooth_mesh")
    with _client(client, parts) as c:
        return _smooth(run, parts, c, threads, options.get("progress"), return_info)


@contextlib.contextmanager
def _client(client: Any, parts: int):
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=parts, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as c:  # fmt: skip
        yield c


def _smooth(run, parts: int, client: Any, threads: int, progress: Any, want: bool):
    import time

    A, s = run.state.A, run.settings
    cells, subs, node_ids, shared = _split(A, run.state.P, parts)
    owned = lowest_owner(node_ids)
    pairs = [ids[sub.edge_pairs] for sub, ids in zip(subs, node_ids, strict=True)]
    edges_owned = lowest_owner([edge_keys(e, A.num_points) for e in pairs])
    futures = [
        client.submit(
            Part,
            sub,
            run.state.P[ids],
            run.state.free[ids],
            sh,
            owned[p],
            edges_owned[p],
            threads,
            actor=True,
        )
        for p, (sub, ids, sh) in enumerate(zip(subs, node_ids, shared, strict=True))
    ]
    actors = client.gather(futures)
    setup = time.perf_counter() - run.t0  # the client's preparation, the split, the actors
    shared_global = [ids[sh] for ids, sh in zip(node_ids, shared, strict=True)]
    exchange = _Exchange(shared_global)
    history = run.history  # the start and the untangling rounds (done in this process)
    iterations = steps = resets = 0
    converged = True
    phases = () if run.untangled.invalid_after else METHODS[s.method].phases
    for phase in phases:
        if phase in STEPS:
            iterations, converged, more = _iterate(actors, exchange, phase, s, history, progress)
            resets += more
        else:
            steps, converged = _sequential(run, actors, cells, node_ids, shared_global, history,
                                           progress)  # fmt: skip
    state = _gather(A, run.state.P, actors, cells, node_ids)
    out = finish(run, state, (iterations, steps, converged, resets), history, want)
    if want:
        out[1].parts, out[1].exchanged_bytes = parts, exchange.bytes_per_iteration
        out[1].setup_seconds = setup
    return out


def _split(A: MeshArrays, P: np.ndarray, parts: int):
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


def _getme_step(actors, exchange: _Exchange, s) -> int:
    """One GETMe simultaneous iteration over the parts; returns the nodes reset."""
    partial = _same(actors, "node_sums", s.sigma, s.relaxation, s.eta)
    return _resets(actors, exchange, any(_each(actors, "move", exchange.totals(partial))))


def _laplace_step(actors, exchange: _Exchange, s) -> int:
    """One smart-Laplacian sweep over the parts: the neighbours' sums, then the cells'
    test, both completed across parts; returns the nodes reset."""
    sums = exchange.totals(_same(actors, "neighbour_sums"))
    tests = exchange.totals(_each(actors, "laplace_test", sums), valid_column=2)
    return _resets(actors, exchange, any(_each(actors, "laplace_move", tests)))


STEPS = {"simultaneous": _getme_step, "laplace": _laplace_step}


def _iterate(actors, exchange: _Exchange, phase: str, s, history: MeshHistory, progress):
    """``run_iterations`` over the parts (its stop and best-mesh rules); ``(iterations,
    converged, node resets)``."""
    start_phase(progress, phase)
    best_mean = prev = _quality(actors)[0]
    best_is_current, it, converged, resets = True, 0, False, 0
    while it < s.max_iter:
        resets += STEPS[phase](actors, exchange, s)
        it += 1
        mean, minimum = _quality(actors)
        history.add(phase, it, mean, minimum)
        if progress is not None:
            progress(it, mean, minimum)
        best_is_current = False
        if mean > best_mean:
            best_mean, best_is_current = mean, True
            _same(actors, "keep_best")
            history.keep()
        if mean - prev <= s.tol:
            converged = True
            break
        prev = mean
    if not best_is_current and it:
        _same(actors, "restore_best")
    return it, converged, resets


def _sequential(run, actors, cells, node_ids, shared_global, history, progress):
    """GETMe sequential per part (shared nodes held), then once over the shared nodes."""
    s = run.settings
    steps = sum(_same(actors, "sequential", s.sigma, s.sequential_relaxation, s.max_steps,
                      s.sequential_tol))  # fmt: skip
    history.kept = None  # the parts' cycles have no entries; the pass below may keep one
    A = run.state.A
    whole = _gather(A, run.state.P, actors, cells, node_ids)
    free = run.state.free.copy()
    interface = np.zeros(A.num_points, dtype=bool)
    if shared_global:
        interface[np.concatenate(shared_global)] = True
    state = MeshState(A, whole.P, free & interface)
    more, converged = run_sequential(state, s.sigma, s.sequential_relaxation, s.max_steps,
                                     s.sequential_tol, history, progress)  # fmt: skip
    _scatter(actors, state.P, node_ids)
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
