"""A ``.pvtu`` smoothed piece by piece: every worker reads and writes its own piece.

:func:`smooth_pvtu` is :func:`hepsmooth.dask.smooth_mesh` for a mesh that is already in
pieces, run so that no process ever holds the whole mesh: the client reads only the
``.pvtu`` summary, each Dask actor (:class:`PieceRun`) reads one ``.vtu`` piece, and what
``smooth_mesh``'s setup needs of the whole mesh travels as small exchanges:

* the region array to use (each piece's distinct values of the candidate arrays);
* the faces on each piece's border (sorted global node ids and the region of their cell),
  so that faces two pieces share are no boundary, and are an interface where the regions
  on the two sides differ (``node_roles(elsewhere=...)``);
* the global ids of the pieces' nodes (which are shared), whether a shared node is held
  in any piece (it is then held in all), and the edges between shared nodes (each summed
  by the lowest piece for the Laplacian).

The iterations are then the partitioned ones (:mod:`hepsmooth.dask.meshes`). GETMe
sequential runs on every piece with its shared nodes held; the pass over the shared nodes
that ``smooth_mesh`` in parts makes on the client is left out here (it would need the
whole mesh). Each actor writes its piece with the new points; the client writes the
summary and renames the folder into place.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputTypeError
from ..io.pvtu import piece_paths, read_piece
from ..mesh.constraints import REGION_ARRAYS, cell_regions, single_faces
from ..mesh.phases import Log, execute
from ..mesh.results import MeshHistory, MeshInfo, TypeStats
from ..mesh.smoothing import RunOptions, TangledMeshError, prepare, run_info
from ..methods import DEFAULT_MESH_METHOD
from .cluster import local_client
from .meshes import (
    Part,
    PartitionedState,
    _Exchange,
    _same,
    edge_keys,
    lowest_owner,
    refuse_sliding,
    run_options,
)


class PieceRun(Part):
    """One ``.vtu`` piece on a worker: read there, prepared there, smoothed there."""

    def __init__(self, path: str, threads: int = 1) -> None:  # Part.__init__ runs in start
        self.threads = threads
        self.piece = read_piece(Path(path))
        self.mesh = self.piece.mesh
        self.faces = single_faces(self.mesh.faces())

    # -- the setup's exchanges ----------------------------------------------------------------

    def region_values(self) -> dict[str, np.ndarray]:
        """Distinct values of each candidate region array in this piece."""
        out = {}
        for name in REGION_ARRAYS:
            if name in self.mesh.cell_data:
                values = cell_regions(self.mesh, name)
                out[name] = np.unique(values[np.isfinite(values)])
        return out

    def border(self, region: str | None) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """This piece's single faces: ``{s: (sorted global node ids (F, s), region (F,))}``."""
        values = cell_regions(self.mesh, region) if region else None
        out = {}
        for s, (nodes, cell) in self.faces.items():
            keys = np.sort(self.piece.node_ids[nodes], axis=1)
            out[s] = (keys, values[cell] if values is not None else np.zeros(len(cell)))
        return out

    def prepare(self, options: RunOptions, elsewhere: dict) -> tuple[np.ndarray, bool]:
        """``smooth_mesh``'s setup on this piece (``options.policy.hold``: global node ids);
        returns its nodes' global ids and whether it has sliding nodes."""
        hold = options.policy.hold
        if hold is not None:
            hold = np.isin(self.piece.node_ids, np.asarray(hold).ravel())
            options = replace(options, policy=replace(options.policy, hold=hold))
        try:
            self.run = prepare(self.mesh, options, elsewhere)
        except TangledMeshError as exc:
            raise TangledMeshError(
                f"{exc}; a .pvtu is not untangled piece by piece (the pieces share nodes): "
                "smooth it in one process (without --parts) first"
            ) from None
        return self.piece.node_ids, self.run.roles.slider is not None

    def before(self) -> dict[str, tuple]:
        return self.stats_before

    def held(self, shared: np.ndarray) -> np.ndarray:
        """Which of the shared nodes this piece holds."""
        return ~self.run.state.free[shared]

    def shared_edges(self, shared: np.ndarray) -> np.ndarray:
        """Global keys ``i * num_points_total + j`` of the edges between two shared nodes,
        in ``A.edge_pairs`` order (the others are this piece's alone)."""
        e = self.run.state.A.edge_pairs
        both = np.isin(e, shared).all(axis=1)
        self.shared_edge_rows = np.flatnonzero(both)
        return self.piece.node_ids[e[both]]

    def start(self, shared, owned, owned_shared_edges, held_elsewhere) -> None:
        """Become a :class:`Part`: shared nodes held anywhere held here too."""
        s = self.run.state
        free = s.free.copy()
        free[shared[held_elsewhere]] = False
        edges = np.ones(len(s.A.edge_pairs), dtype=bool)
        edges[self.shared_edge_rows] = owned_shared_edges
        self.stats_before = _stats(s.q, s.valid, s.A.ranges_by_name)
        Part.__init__(self, s.A, s.P, free, shared, owned, edges, self.threads)

    # -- results -----------------------------------------------------------------------------

    def stats(self) -> dict[str, tuple]:
        s = self.state
        return _stats(s.q, s.valid, s.A.ranges_by_name)

    def counts(self) -> tuple[int, dict[str, int]]:
        """Held nodes this piece counts (its own) and its held-node reasons (all its nodes)."""
        return int((self.owned & ~self.state.free).sum()), dict(self.run.roles.counts)

    def write(self, folder: str, target: str, index: int) -> tuple:
        """Write this piece with its new points into ``folder``; returns its arrays for the
        summary (``io.pvtu.write_piece``)."""
        from ..io.pvtu import write_piece
        from ..io.registry import WriteOptions
        from ..mesh.partition import Piece

        target = Path(target)
        pc = Piece(self.mesh.with_points(self.state.P), self.piece.node_ids, self.piece.cell_ids)
        path = Path(folder) / f"{target.stem}_{index}.vtu"
        return write_piece(path, target, pc, WriteOptions())


def _stats(q: np.ndarray, valid: np.ndarray, ranges: dict) -> dict[str, tuple]:
    """``{type: (count, invalid, min, sum, max)}`` of this piece (combined by the client)."""
    out = {}
    for name, (a, b) in ranges.items():
        if b > a:
            out[name] = (b - a, int((~valid[a:b]).sum()), float(q[a:b].min()),
                         float(q[a:b].sum()), float(q[a:b].max()))  # fmt: skip
    return out


def _combine(parts: list[dict[str, tuple]]) -> dict[str, TypeStats]:
    totals: dict[str, list] = {}
    for p in parts:
        for name, (n, bad, lo, total, hi) in p.items():
            for key in (name, "all"):
                t = totals.setdefault(key, [0, 0, np.inf, 0.0, -np.inf])
                t[0] += n
                t[1] += bad
                t[2] = min(t[2], lo)
                t[3] += total
                t[4] = max(t[4], hi)
    nan = float("nan")
    return {k: TypeStats(n, bad, lo, total / max(n, 1), hi, nan, nan, nan)
            for k, (n, bad, lo, total, hi) in totals.items()}  # fmt: skip


def _match_borders(borders: list[dict]) -> list[dict]:
    """Per piece, ``{s: (shared with another piece, region on the other side)}``."""
    out = [{} for _ in borders]
    sizes = sorted({s for b in borders for s in b})
    for s in sizes:
        keys, region, piece, row = [], [], [], []
        for p, b in enumerate(borders):
            k, r = b.get(s, (np.zeros((0, s), np.int64), np.zeros(0)))
            keys.append(k)
            region.append(r)
            piece.append(np.full(len(k), p))
            row.append(np.arange(len(k)))
        K, R = np.concatenate(keys), np.concatenate(region)
        Pc, Rw = np.concatenate(piece), np.concatenate(row)
        order = np.lexsort(K.T[::-1]) if len(K) else np.zeros(0, dtype=np.int64)
        same = (K[order][1:] == K[order][:-1]).all(axis=1) if len(K) > 1 else np.zeros(0, bool)
        first = order[:-1][same]
        second = order[1:][same]
        for p, b in enumerate(borders):
            n = len(b.get(s, (np.zeros((0, s)),))[0])
            out[p][s] = (np.zeros(n, dtype=bool), np.zeros(n))
        for a, c in ((first, second), (second, first)):
            for i, j in zip(a, c, strict=True):
                out[Pc[i]][s][0][Rw[i]] = True
                out[Pc[i]][s][1][Rw[i]] = R[j]
    return out


def _region_name(values: list[dict[str, np.ndarray]], regions: Any) -> Any:
    """The region array every piece uses: the caller's, else the first candidate with more
    than one value over all pieces (False: none)."""
    if regions is False or isinstance(regions, str):
        return regions
    for name in REGION_ARRAYS:
        present = [v[name] for v in values if name in v]
        if present and len(np.unique(np.concatenate(present))) > 1:
            return name
    return False


def smooth_pvtu(
    src: str | os.PathLike,
    dst: str | os.PathLike,
    client: Any = None,
    method: str = DEFAULT_MESH_METHOD,
    *,
    threads: int = 1,
    **options: Any,
) -> MeshInfo:
    """Smooth the mesh of the ``.pvtu`` ``src`` piece by piece into the ``.pvtu`` ``dst``
    (same pieces); see the module docstring. ``client``: default a ``LocalCluster`` of one
    worker per piece. Returns the run's :class:`~hepsmooth.MeshInfo`."""
    import time

    t0 = time.perf_counter()
    src, dst = Path(src), Path(dst)
    paths = piece_paths(src)
    options = run_options(method, options)
    hold = options.policy.hold
    if isinstance(hold, np.ndarray) and hold.dtype == bool:
        raise InputTypeError("smooth_pvtu takes hold= as global node ids, not a mask")
    progress = options.flags.progress  # the client reports, not the pieces
    # A piece cannot move the nodes it shares: a tangled piece is refused.
    options = replace(options, flags=replace(options.flags, progress=None, untangle="off"))
    with local_client(client, len(paths)) as c:
        actors = c.gather([c.submit(PieceRun, str(p), threads, actor=True) for p in paths])
        regions = _region_name(_same(actors, "region_values"), options.policy.regions)
        options = replace(options, policy=replace(options.policy, regions=regions))
        borders = _same(actors, "border", regions or None)
        elsewhere = _match_borders(borders)
        prepared = [a.prepare(options, e).result() for a, e in zip(actors, elsewhere, strict=True)]
        node_ids = [ids for ids, _ in prepared]
        refuse_sliding(any(sliding for _, sliding in prepared))
        shared, owned, shared_global = _shared(node_ids)
        keys = np.unique(np.concatenate(shared_global)) if shared_global else np.zeros(0)
        held = np.zeros(len(keys), dtype=bool)
        for g, h in zip(
            shared_global,
            [a.held(sh).result() for a, sh in zip(actors, shared, strict=True)],
            strict=True,
        ):
            held[np.searchsorted(keys, g)] |= h
        edges = [a.shared_edges(sh).result() for a, sh in zip(actors, shared, strict=True)]
        span = 1 + max(int(ids.max()) for ids in node_ids if len(ids))
        owned_edges = lowest_owner([edge_keys(e, span) for e in edges])
        for a, sh, ow, oe, g in zip(
            actors, shared, owned, owned_edges, shared_global, strict=True
        ):
            a.start(sh, ow, oe, held[np.searchsorted(keys, g)]).result()
        before = _combine(_same(actors, "before"))
        state = PartitionedState(actors, _Exchange(shared_global), _sequential_pieces)
        history = MeshHistory()
        history.add("start", 0, before["all"].mean, before["all"].min)
        outcome = execute(options.settings, state, Log(history, progress))
        after = _combine(_same(actors, "stats"))
        counts = _same(actors, "counts")
        _write(actors, dst, len(paths))
    held_by: dict[str, int] = {}
    for _, by in counts:
        for k, v in by.items():
            held_by[k] = held_by.get(k, 0) + v
    return run_info(options.settings, outcome, before, after, history, t0,
                    fixed_nodes=sum(n for n, _ in counts), held=held_by, parts=len(paths),
                    exchanged_bytes=state.exchange.bytes_per_iteration)  # fmt: skip


def _sequential_pieces(state: PartitionedState, p, log: Log) -> tuple[int, bool]:
    """GETMe sequential on every piece with its shared nodes held (no pass over the shared
    nodes: it would need the whole mesh)."""
    done = _same(state.actors, "sequential", p)
    log.history.kept = None  # the pieces' cycles have no entries
    state.moved()
    return sum(steps for steps, _ in done), all(converged for _, converged in done)


def _shared(node_ids: list[np.ndarray]):
    """Shared nodes (local, per piece), the nodes each piece counts, and the shared global ids."""
    keys, counts = np.unique(np.concatenate(node_ids), return_counts=True)
    multi = keys[counts > 1]
    shared = [np.flatnonzero(np.isin(ids, multi)) for ids in node_ids]
    shared_global = [ids[sh] for ids, sh in zip(node_ids, shared, strict=True)]
    return shared, lowest_owner(node_ids), shared_global


def _write(actors, dst: Path, k: int) -> None:
    """Every actor writes its piece into a private folder; the summary and the rename last."""
    from ..io.atomic import atomic_output
    from ..io.pvtu import move_folder, write_summary

    folder = Path(tempfile.mkdtemp(prefix=f".{dst.stem}.", dir=dst.parent))
    try:
        calls = [a.write(str(folder), str(dst), p) for p, a in enumerate(actors)]
        described = [c.result() for c in calls]
        with atomic_output(dst) as tmp:
            write_summary(tmp, dst.stem, described[0], k)
            move_folder(folder, dst)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
