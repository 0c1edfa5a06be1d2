"""Smoothing for a solver metric (docs/spec.md §9.5): after a method's phases, a greedy local
search moves the free nodes of the worst cells by a registered metric
(:data:`hepsmooth.mesh.metrics.METRICS`: non-orthogonality, skewness, scaled Jacobian, ...)
or by several at once (each scaled to its worst value when a round starts, the worst of
them), with the normalized quality as a guard.

Each round evaluates the metric on every cell, takes the worst cells (``fraction`` of them,
at least one), and makes their live nodes (free, not sliding, not retired) candidates, the
worst cell's first (at most ``MAX_CANDIDATES``). The candidates are split into
*independent sets*: no two nodes of a set share a cell of their *metric neighbourhood* (the
node's cells and their face neighbours, whose values change when the node moves:
finite-volume metrics use neighbour centres), so the nodes of a set are tried all at once.
Per set a few trial displacements (toward the mean of a node's edge neighbours, toward its
GETMe simultaneous image, and ± a step along one axis, x, y, z in turn by round, scaled by
its edge length and halved when a node finds no move) are evaluated with one metric
evaluation each. A node keeps its best trial in the *leximax* order of its neighbourhood's
values (the worst first; the worst may stay as it is, a face of held nodes, while the next
improves) that keeps every cell of its own valid with quality at least the mesh's minimum
before the phase; a node without a move ``RETIRE`` times in a row is retired.

The trials of a set are evaluated on the cells they can change only (:class:`LocalTrials`: a
small mesh of the set's neighbourhoods and their face neighbours), the whole mesh once a
round; a mesh's finite-volume metrics re-evaluate cheaply: the face table and the kernels'
tables are built once, only the geometry and value kernels run again at new positions
(:class:`MovingCache`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import InputError
from ..methods import MESH_SIGMA
from .facetable import face_table
from .loops import MeshState
from .metrics import METRICS, MetricCache
from .model import Mesh

#: Keys of :class:`MetricCache` that depend on the topology only (kept between evaluations).
TOPOLOGY_KEYS = ("face_table", "table_cells", "verdict_cells")
#: Trial steps toward the edge neighbours' mean and toward the GETMe image (fractions).
LAPLACE_STEPS = (1.0, 0.5)
GETME_STEPS = (1.0, 0.5)
#: The axis steps start at this fraction of a node's mean edge length.
AXIS_STEP = 0.1
#: Most candidate nodes per round (the worst cells' nodes first).
MAX_CANDIDATES = 96
#: Tries in a row without a move after which a node is no longer a candidate.
RETIRE = 3


def check_objective(name: Any) -> str | None:
    """``name`` as registered metric names, comma-separated (``"non-orthogonality,skewness"``;
    None: no objective); else ``InputError``."""
    if name is None:
        return None
    names = [n.strip() for n in name.split(",")] if isinstance(name, str) else [name]
    for n in names:
        if not isinstance(n, str) or n not in METRICS:
            raise InputError(f"unknown objective {n!r}; known: {', '.join(METRICS)}")
    if len(set(names)) < len(names):
        raise InputError(f"objective {name!r} names a metric twice; expected distinct names")
    return ",".join(names)


class MovingCache(MetricCache):
    """A :class:`MetricCache` of one mesh at changing node positions: the topology's parts
    (face table, Verdict's cell lists, the finite-volume kernels' face tables) are kept;
    the finite-volume geometry is recomputed in place at the new points."""

    def __init__(self, mesh: Mesh, keep: dict[str, Any]) -> None:
        super().__init__(mesh)
        self.keep = keep

    def shared(self, key: str, make) -> Any:
        if key in TOPOLOGY_KEYS:
            if key not in self.keep:
                self.keep[key] = make(self.mesh)
            return self.keep[key]
        if key == "fv_tables":
            if key not in self.values:
                self.values[key] = self._fv_tables(make)
            return self.values[key]
        return super().shared(key, make)

    def _fv_tables(self, make) -> Any:
        from ..kernels.metrics import finite_volume as K
        from .metrics.finite_volume import FVTables

        P = np.ascontiguousarray(self.mesh.points, dtype=np.float64)
        t = self.keep.get("fv_tables")
        if t is None or t.points.dtype != P.dtype:
            t = self.keep["fv_tables"] = make(self.mesh)
            return t
        K.face_geometry(P, t.faces, t.face_geometry)
        K.cell_geometry(t.cell_faces, t.face_geometry, t.cell_geometry)
        return FVTables(P, t.faces, t.cell_faces, t.face_geometry, t.cell_geometry)


class MetricEvaluator:
    """The objective's metrics of ``mesh`` at any node positions. :meth:`values` ``(k,
    num_cells)``; :meth:`badness` ``(num_cells,)``, lower is better whatever the metrics'
    directions, NaN where no metric is defined.

    One metric: its value, negated for "higher". Several (docs/spec.md §9.5): each one's
    badness ``b`` mapped to ``(b - b_ideal) / (b_worst - b_ideal)`` with the constants
    ``scales`` (:meth:`calibrate`: the ideal value, else the median, and the worst value
    when the round starts), so 1 is each metric's worst, then the largest of them."""

    def __init__(self, mesh: Mesh, names: str, scales: np.ndarray | None = None) -> None:
        self.mesh, self.names = mesh, names
        self.metrics = [METRICS[n] for n in names.split(",")]
        self.signs = np.array([1.0 if m.better == "lower" else -1.0 for m in self.metrics])
        self.scales = scales
        self.keep: dict[str, Any] = {}

    def values(self, P: np.ndarray) -> np.ndarray:
        cache = MovingCache(self.mesh.with_points(P), self.keep)
        return np.stack([np.asarray(m.compute(cache), dtype=np.float64) for m in self.metrics])

    def calibrate(self, V: np.ndarray) -> None:
        """Set the scales of several metrics from their values ``V`` (a round starts)."""
        if len(self.metrics) == 1:
            return
        self.scales = np.zeros((len(self.metrics), 2))
        for k, (m, b) in enumerate(zip(self.metrics, self.signs[:, None] * V, strict=True)):
            b = b[np.isfinite(b)]
            if not len(b):
                self.scales[k] = 0.0, 1.0
                continue
            lo = self.signs[k] * m.ideal if m.ideal is not None else float(np.median(b))
            hi = float(b.max())
            self.scales[k] = lo, hi if hi > lo else lo + 1.0

    def combine(self, V: np.ndarray) -> np.ndarray:
        """The badness of values ``V`` ``(k, cells)``."""
        b = self.signs[:, None] * V
        if len(self.metrics) == 1:
            return b[0]
        lo, hi = self.scales[:, :1], self.scales[:, 1:]
        z = (b - lo) / (hi - lo)
        none = np.isnan(z).all(axis=0)
        z = np.where(np.isnan(z), -np.inf, z).max(axis=0)
        z[none] = np.nan
        return z

    def badness(self, P: np.ndarray) -> np.ndarray:
        return self.combine(self.values(P))


def _csr_rows(ptr: np.ndarray, idx: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The concatenated rows ``rows`` of a CSR."""
    if not len(rows):
        return idx[:0]
    return np.concatenate([idx[ptr[r] : ptr[r + 1]] for r in rows])


class Neighbourhoods:
    """The cells of every node (mesh-global ids, the kernels' cells only), the kernels'
    cells (``state`` indices) and the face neighbours of every cell (global)."""

    def __init__(self, mesh: Mesh, state: MeshState, table) -> None:
        A = state.A
        self.gid = A.global_ids
        slot_cell = A.slot_cell[A.ns_slot]
        self.ns_ptr, self.node_cells = A.ns_ptr, slot_cell  # state-index cells of each node
        inner = table.neighbour >= 0
        a, b = table.owner[inner], table.neighbour[inner]
        pairs = np.concatenate([np.column_stack([a, b]), np.column_stack([b, a])])
        pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        C = mesh.num_cells
        self.adj_ptr = np.zeros(C + 1, dtype=np.int64)
        np.cumsum(np.bincount(pairs[:, 0], minlength=C), out=self.adj_ptr[1:])
        self.adj = np.ascontiguousarray(pairs[:, 1])
        self.local = np.full(C, -1, dtype=np.int64)
        self.local[self.gid] = np.arange(len(self.gid))

    def cells(self, node: int) -> np.ndarray:
        """The node's cells (state indices)."""
        return self.node_cells[self.ns_ptr[node] : self.ns_ptr[node + 1]]

    def around(self, node: int) -> np.ndarray:
        """The node's metric neighbourhood: its cells and their face neighbours (global)."""
        own = self.gid[self.cells(node)]
        return np.unique(np.concatenate([own, _csr_rows(self.adj_ptr, self.adj, own)]))

    def cell_nodes(self, state: MeshState, cells: np.ndarray) -> np.ndarray:
        """The nodes of global cells ``cells`` (those the kernels have)."""
        loc = self.local[cells]
        loc = loc[loc >= 0]
        return _csr_rows(state.A.cptr, state.A.cnodes, loc)


def _worst_cells(bad: np.ndarray, fraction: float) -> np.ndarray:
    """The worst ``ceil(fraction × defined cells)`` cells (at least one), worst first."""
    defined = np.flatnonzero(np.isfinite(bad))
    k = max(1, int(np.ceil(fraction * len(defined)))) if len(defined) else 0
    return defined[np.argsort(-bad[defined], kind="stable")[:k]]


def _candidates(state, hoods: Neighbourhoods, bad: np.ndarray, live: np.ndarray,
                fraction: float) -> np.ndarray:  # fmt: skip
    """The live nodes of the worst ``fraction`` of cells, the nodes of worse cells first, each
    once, at most ``MAX_CANDIDATES``: held and retired nodes are passed over, so a worst cell
    that cannot improve does not use up the round."""
    nodes = hoods.cell_nodes(state, _worst_cells(bad, fraction))
    nodes = nodes[live[nodes]]
    _, first = np.unique(nodes, return_index=True)
    return nodes[np.sort(first)][:MAX_CANDIDATES]


def _independent_sets(nodes: np.ndarray, hoods: Neighbourhoods,
                      num_cells: int) -> tuple[list[np.ndarray], dict]:  # fmt: skip
    """Greedy independent sets of ``nodes`` in order: no two nodes of a set share a cell of
    their neighbourhoods; also each node's neighbourhood."""
    around = {int(n): hoods.around(int(n)) for n in nodes}
    left, sets = [int(n) for n in nodes], []
    mark = np.zeros(num_cells, dtype=np.int64)
    stamp = 0
    while left:
        stamp += 1
        chosen, rest = [], []
        for n in left:
            h = around[n]
            if (mark[h] == stamp).any():
                rest.append(n)
            else:
                mark[h] = stamp
                chosen.append(n)
        sets.append(np.array(chosen, dtype=np.int64))
        left = rest
    return sets, around


def _targets(state: MeshState, sigma: float) -> tuple:
    """Each node's edge neighbours' mean and GETMe simultaneous image (``(P, 3)`` each),
    and its mean edge length ``(P,)``."""
    nn_ptr, nn = state.A.neighbours
    P = state.P.astype(np.float64)
    counts = np.diff(nn_ptr)
    sums = np.add.reduceat(P[nn], nn_ptr[:-1], axis=0) if len(nn) else np.zeros_like(P)
    sums[counts == 0] = 0.0
    lap = sums / np.maximum(counts, 1)[:, None]
    src = np.repeat(np.arange(len(P)), counts)
    length = np.bincount(src, np.linalg.norm(P[nn] - P[src], axis=1), minlength=len(P))
    length /= np.maximum(counts, 1)
    state.transform_cells("getme", (sigma, 1.0, 0.0))
    acc = np.zeros((len(P), 4))
    state.node_sums(acc)
    image = np.where(acc[:, 3:] > 0, acc[:, :3] / np.where(acc[:, 3:] > 0, acc[:, 3:], 1), P)
    return lap, image, length


def improve_metric(mesh: Mesh, state: MeshState, name: str, rounds: int, fraction: float,
                   tol: float) -> dict[str, Any]:  # fmt: skip
    """Run the phase on ``state`` (in place); returns the report ``MeshInfo.objective``."""
    t0 = time.perf_counter()
    ev = MetricEvaluator(mesh, name)
    table = ev.keep["face_table"] = face_table(mesh)
    hoods = Neighbourhoods(mesh, state, table)
    movable = state.free.copy()
    if state.slider is not None:
        movable[state.slider.nodes] = False
    # min(a cell's quality, the mesh minimum) is the mesh minimum: one floor for every cell
    floor = state.min if len(state.q) else 0.0
    before = current = ev.values(state.P)
    ev.calibrate(before)
    bad = ev.combine(before)
    ok0 = np.isfinite(bad)
    step = None
    fails = np.zeros(len(state.P), dtype=np.int64)
    local: dict[tuple, LocalTrials] = {}  # a set's small mesh, kept for later rounds
    moves = done = 0
    evaluations = 1
    for _ in range(rounds if ok0.any() else 0):
        live = movable & (fails < RETIRE)
        cands = _candidates(state, hoods, np.where(ok0, bad, np.nan), live, fraction)
        if not len(cands):  # every node of the worst cells is held or retired
            break
        done += 1  # a round without a move goes on: other axes, shorter steps
        lap, image, length = _targets(state, MESH_SIGMA)
        if step is None:
            step = AXIS_STEP * length
        sets, around = _independent_sets(cands, hoods, mesh.num_cells)
        for S in sets:
            moved = _try_set(state, ev, S, around, hoods, bad, ok0, floor, lap, image,
                             step, done, tol, local)  # fmt: skip
            fails[S] = np.where(moved, 0, fails[S] + 1)
            moves += int(moved.sum())
            evaluations += 1 + len(LAPLACE_STEPS) + len(GETME_STEPS) + 2
        current = ev.values(state.P)  # the whole mesh once a round: the next candidates
        ev.calibrate(current)
        bad = ev.combine(current)
        state.evaluate()
        evaluations += 1
    after = current  # no move since the last evaluation
    per = [_summary(m, b, a) for m, b, a in zip(ev.metrics, before, after, strict=True)]
    return {
        **per[0],
        "name": name,
        "metrics": per,
        "rounds": done,
        "moves": moves,
        "evaluations": evaluations,
        "seconds": time.perf_counter() - t0,
    }


def _summary(metric, before: np.ndarray, after: np.ndarray) -> dict[str, Any]:
    """One metric's worst and mean before and after the phase (its defined cells)."""
    ok = np.isfinite(before)
    mean = (lambda v: float(np.mean(v[ok]))) if ok.any() else (lambda v: np.nan)
    return {
        "name": metric.name,
        "better": metric.better,
        "worst_before": _worst(before, ok, metric.better),
        "mean_before": mean(before),
        "worst_after": _worst(after, ok, metric.better),
        "mean_after": mean(after),
    }


def _worst(values: np.ndarray, ok: np.ndarray, better: str) -> float:
    if not ok.any():
        return float("nan")
    v = values[ok]
    return float(v.max() if better == "lower" else v.min())


class LocalTrials:
    """The cells the trial moves of one independent set ``S`` can change, evaluated on their
    own: the metric on a small mesh of the set's metric neighbourhoods (``hood_cells``,
    global ids: the values read) and their face neighbours, so that every face of a
    neighbourhood cell keeps the cell on its other side and its finite-volume values equal
    the whole mesh's (the ring's own values, which lack neighbours, are not read); the
    guard on a :class:`MeshState` of the nodes' own cells. A trial then costs a few hundred
    cells, not the mesh (measured: whole-mesh trials took 160 s of a 1 343-cell dual's
    phase, five kernels of 10 ms each per trial)."""

    def __init__(self, mesh: Mesh, state: MeshState, hoods: Neighbourhoods, S: np.ndarray,
                 hood_cells: np.ndarray, own: np.ndarray,
                 ev: MetricEvaluator) -> None:  # fmt: skip
        from .partition import piece

        ring = np.unique(np.concatenate([hood_cells, _csr_rows(hoods.adj_ptr, hoods.adj,
                                                               hood_cells)]))  # fmt: skip
        part = np.zeros(mesh.num_cells, dtype=np.int64)
        part[ring] = 1
        local = piece(mesh.with_points(state.P), part, 1)
        self.node_ids = local.node_ids
        self.points = np.array(local.mesh.points)
        self.ev = MetricEvaluator(local.mesh, ev.names, ev.scales)
        self.read = np.searchsorted(local.cell_ids, hood_cells)  # piece's ids ascend
        self.nodes = np.searchsorted(local.node_ids, S)
        cells = np.unique(own)
        sub, sub_nodes = state.A.subset(cells)
        self.guard = MeshState(sub, state.P[sub_nodes], np.zeros(len(sub_nodes), dtype=bool))
        self.guard_cells = np.searchsorted(cells, own)
        self.guard_nodes = np.searchsorted(sub_nodes, S)
        self.sub_nodes = sub_nodes

    def refresh(self, state: MeshState, ev: MetricEvaluator) -> None:
        """Take the current positions of ``state`` and scales of ``ev`` (the same set, in a
        later round)."""
        self.ev.scales = ev.scales
        self.points[:] = state.P[self.node_ids]
        self.guard.P[:] = state.P[self.sub_nodes]

    def badness(self, x: np.ndarray) -> np.ndarray:
        """The metric's badness of the neighbourhood cells with the set's nodes at ``x``."""
        self.points[self.nodes] = x
        return self.ev.badness(self.points)[self.read]

    def guarded(self, x: np.ndarray, floor: float) -> np.ndarray:
        """Per cell of the nodes' own cells (as ``own``): valid, quality at least ``floor``."""
        self.guard.P[self.guard_nodes] = x
        self.guard.evaluate()
        c = self.guard_cells
        return self.guard.valid[c] & (self.guard.q[c] >= floor)


def _try_set(state: MeshState, ev: MetricEvaluator, S: np.ndarray, around: dict,
             hoods: Neighbourhoods, bad: np.ndarray, ok0: np.ndarray, floor: float,
             lap: np.ndarray, image: np.ndarray, step: np.ndarray, axis_of: int,
             tol: float, cache: dict) -> np.ndarray:  # fmt: skip
    """Try the trial moves of the independent set ``S`` at once (on :class:`LocalTrials`);
    apply each node's best, and update ``bad`` on the cells they changed. Returns which
    nodes of ``S`` moved (``(len(S),)`` bool; the others' axis steps halve)."""
    x = state.P[S].astype(np.float64)
    hood = [around[int(n)] for n in S]
    hptr = np.r_[0, np.cumsum([len(h) for h in hood])].astype(np.int64)
    hcat = np.concatenate(hood)
    own = [hoods.cells(int(n)) for n in S]
    optr = np.r_[0, np.cumsum([len(c) for c in own])].astype(np.int64)
    key = tuple(S.tolist())
    trials_of = cache.get(key)
    if trials_of is None:
        trials_of = cache[key] = LocalTrials(ev.mesh, state, hoods, S, hcat,
                                             np.concatenate(own), ev)  # fmt: skip
    else:
        trials_of.refresh(state, ev)

    def ranked(b: np.ndarray) -> np.ndarray:  # ``b`` on ``hcat``: each hood's values, worst first
        v = np.where(ok0[hcat], b, -np.inf)
        v = np.where(np.isnan(v), np.inf, v)  # a defined value that became NaN: refused
        return _ranked(v, hptr)

    best, choice = ranked(bad[hcat]), np.full(len(S), -1)
    trials = [s * (lap[S] - x) for s in LAPLACE_STEPS]
    trials += [s * (image[S] - x) for s in GETME_STEPS]
    axis = axis_of % 3
    for sign in (1.0, -1.0):
        d = np.zeros_like(x)
        d[:, axis] = sign * step[S]
        trials.append(d)
    for i, d in enumerate(trials):
        passes = np.logical_and.reduceat(trials_of.guarded(x + d, floor), optr[:-1])
        value = ranked(trials_of.badness(x + d))
        better = passes & _lex_less(value, best, tol)
        best[better], choice[better] = value[better], i
    moved = choice >= 0
    new = x.copy()
    for j in np.flatnonzero(moved):
        new[j] += trials[choice[j]][j]
    state.P[S] = new.astype(state.P.dtype)  # ``state.q`` is refreshed once a round
    bad[hcat] = trials_of.badness(new)
    step[S[~moved]] *= 0.5
    return moved


def _ranked(v: np.ndarray, ptr: np.ndarray) -> np.ndarray:
    """Rows ``v[ptr[j]:ptr[j + 1]]`` sorted worst first, padded with -inf: ``(len(ptr) - 1,
    max row length)``."""
    n = np.diff(ptr)
    out = np.full((len(n), int(n.max()) if len(n) else 0), -np.inf)
    row = np.repeat(np.arange(len(n)), n)
    col = np.arange(len(v)) - np.repeat(ptr[:-1], n)
    out[row, col] = v
    return -np.sort(-out, axis=1)


def _lex_less(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Per row: ``a`` better than ``b`` in the leximax order. Both sorted worst first, the
    values are compared in turn: ``a`` must be no worse (1e-12 relative) at each one until
    one is better by more than ``tol`` relative. So a neighbourhood's worst cell never gets
    worse, yet a move that leaves it as it is (a face of held nodes) may improve the next."""
    scale = np.maximum(np.abs(np.where(np.isfinite(b), b, 0.0)), 1.0)
    with np.errstate(invalid="ignore"):  # inf - inf: equal values, caught by ``a == b``
        worse = (a > b + 1e-12 * scale) & (a != b)
        better = (a < b - tol * scale) & (a != b)
    decided = worse | better
    first = np.argmax(decided, axis=1)
    rows = np.arange(len(a))
    return decided.any(axis=1) & better[rows, first]
