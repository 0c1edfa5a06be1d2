"""The polyhedron recogniser: which polyhedra are really a table type (docs/spec.md §4.4).

A heptahedron (a hexagonal pyramid) read from a face stream, a tet, pyramid, pentagonal
pyramid, wedge, hexahedron or prism stored as a VTK polyhedron: a polyhedron matches a
type when some assignment of its nodes to the type's nodes maps the type's faces onto its
faces (as node cycles, either direction). The readers (``hepsmooth.io.polyhedra``: the
heptahedra) and the kernels' arrays (:mod:`~hepsmooth.mesh.arrays`: the other types) both
ask :func:`recognise_polyhedra`, the one recogniser, and it answers from the cell table.

The search is a face walk, not a permutation search: fix one face of the type on one face
of the polyhedron (every rotation and direction), then every face sharing a mapped edge has
only one candidate, and the walk either covers all faces or fails. :func:`matches` walks
one face list (the specification, and what collapsed cells use);
:func:`recognise_polyhedra` runs the same walk vectorised over the cells of a block, and
cells listed exactly as hepsmooth writes the type (its
:attr:`~hepsmooth.elements.cells.CellType.faces` in order) skip even that: the walk would
map them one to one. A left-handed match (faces listed inward) is mirrored
(:meth:`~hepsmooth.elements.cells.CellType.mirrored`).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..elements.cells import CELL_TYPES
from .polyfaces import PolyFaces
from .topology import fixed_volumes, pyramid_volumes

#: Types a polyhedron may turn out to be: every table type but the heptahedron, which the
#: readers already turn into heptahedron blocks (``hepsmooth.io.polyhedra``).
_CANDIDATES = tuple(n for n in CELL_TYPES if n != "heptahedron")


def _edge(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a < b else (b, a)


def _align(
    f: tuple[int, ...], g: tuple[int, ...], m: dict[int, int], directions: tuple[int, ...]
) -> dict[int, int] | None:
    """The mapping ``m`` extended so that cycle ``f`` maps onto cycle ``g`` (in one of
    ``directions``, any rotation) consistently with ``m``; None if impossible."""
    s = len(f)
    for direction in directions:
        for r in range(s):
            trial = dict(m)
            ok = True
            for i, node in enumerate(f):
                target = g[(r + direction * i) % s]
                if trial.setdefault(node, target) != target:
                    ok = False
                    break
            if ok and len(set(trial.values())) == len(trial):
                return trial
    return None


def _walk(name: str, pfaces, by_edge, m: dict[int, int], directions) -> dict[int, int] | None:
    """Map every face of type ``name`` from the seed mapping ``m`` of its first face, in the
    order of :func:`_walk_plan` (each next face shares a mapped edge)."""
    tfaces = CELL_TYPES[name].faces
    for i, ia in _walk_plan(name):
        f = tfaces[i]
        a, b = f[ia], f[(ia + 1) % len(f)]
        found = None
        for j in by_edge.get(_edge(m[a], m[b]), ()):
            if len(pfaces[j]) == len(f):
                found = _align(f, pfaces[j], m, directions)
                if found is not None:
                    break
        if found is None:
            return None
        m = found
    return m


@cache
def recognise_polyhedron(faces: tuple[tuple[int, ...], ...]) -> tuple[str, tuple[int, ...]] | None:
    """``(type, order)`` of a polyhedron given by its faces over local nodes ``0 .. k-1``:
    local node ``order[i]`` plays node ``i`` of ``type``. None if it is no table type."""
    return next(matches(faces, _CANDIDATES), None)


def matches(faces: tuple[tuple[int, ...], ...], names: tuple[str, ...], directed: bool = False):
    """Every ``(type, order)`` among the types ``names`` whose faces ``order`` maps onto
    ``faces`` (over local nodes ``0 .. k-1``; local node ``order[i]`` plays node ``i``), as
    cycles in either direction, or with ``directed`` in the same direction only (a match
    that keeps the orientation). Each type's matches are its symmetries; the first type
    with a match is the only one (no two table types have the same face sizes)."""
    k = len({n for f in faces for n in f})
    sizes = sorted(len(f) for f in faces)
    directions = (1,) if directed else (1, -1)
    by_edge: dict[tuple[int, int], list[int]] = {}
    for j, g in enumerate(faces):
        for a, b in zip(g, g[1:] + g[:1], strict=True):
            by_edge.setdefault(_edge(a, b), []).append(j)
    for name in names:
        t = CELL_TYPES[name]
        if t.num_nodes != k or sorted(len(f) for f in t.faces) != sizes:
            continue
        for g in faces:
            if len(g) != len(t.faces[0]):
                continue
            for seed in _alignments(t.faces[0], g, directions):
                m = _walk(name, faces, by_edge, seed, directions)
                if m is not None and len(m) == k:
                    yield name, tuple(m[i] for i in range(k))


def _alignments(f: tuple[int, ...], g: tuple[int, ...], directions: tuple[int, ...]):
    """Every way to lay cycle ``f`` on cycle ``g`` (rotations, in ``directions``)."""
    s = len(f)
    for direction in directions:
        for r in range(s):
            yield {node: g[(r + direction * i) % s] for i, node in enumerate(f)}


def local_faces(cells: np.ndarray, faces, c: int) -> tuple[tuple[int, ...], ...]:
    """Cell ``c``'s faces (``PolyFaces``) over its local node positions in ``cells[c]``."""
    where = {int(n): i for i, n in enumerate(cells[c])}
    lo, hi = faces.cell_offsets[c], faces.cell_offsets[c + 1]
    out = []
    for f in range(lo, hi):
        cyc = faces.nodes[faces.face_offsets[f] : faces.face_offsets[f + 1]]
        out.append(tuple(where[int(n)] for n in cyc))
    return tuple(out)


def split_polyhedra(
    points: np.ndarray, cells: np.ndarray, faces: PolyFaces
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{type: (rows, node lists (R, k))}`` of the polyhedra of a block ``(cells (M, k),
    faces)`` that are table types other than the heptahedron, node lists positively
    oriented (mirrored where the faces were listed inward)."""
    return recognise_polyhedra(points, faces, _CANDIDATES, num_nodes=cells.shape[1])


def recognise_polyhedra(
    points: np.ndarray, faces: PolyFaces, names: tuple[str, ...], num_nodes: int | None = None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{type: (rows, node lists (R, k))}``: the polyhedra among ``faces`` that are one of
    the table types ``names``, in the type's node order and positively oriented.

    ``rows`` ascending; node lists are point ids, node ``i`` the one playing node ``i`` of
    the type (the first match of :func:`matches`; where the signed volume is negative, its
    mirror). ``num_nodes``: the polyhedra's node count as their block stores it (only types
    with that many nodes are tried); None: any. NumPy only, vectorised over cells (reading
    a file compiles no kernel).
    """
    per_cell, sizes = faces.faces_per_cell(), faces.face_sizes()
    stream_len = np.diff(faces.face_offsets[faces.cell_offsets])  # (M,) nodes in the stream
    taken = np.zeros(faces.num_cells, dtype=bool)
    out = {}
    for name in names:
        t = CELL_TYPES[name]
        tnodes, tsizes = t.face_stream
        if num_nodes is not None and num_nodes != t.num_nodes:
            continue
        cand = np.flatnonzero((per_cell == len(tsizes)) & (stream_len == len(tnodes)) & ~taken)
        if not len(cand):
            continue
        fsizes = sizes[faces.cell_offsets[cand, None] + np.arange(len(tsizes))]  # (C, F)
        same = (np.sort(fsizes, axis=1) == np.sort(tsizes)).all(axis=1)
        cand, fsizes = cand[same], fsizes[same]
        start = faces.face_offsets[faces.cell_offsets[cand]]
        stream = faces.nodes[start[:, None] + np.arange(len(tnodes))]  # (C, S) point ids
        rows, nodes = _as_written(t, fsizes, stream)
        walked = np.flatnonzero(~np.isin(np.arange(len(cand)), rows))
        if len(walked):
            more_rows, more_nodes = _walked(name, fsizes[walked], stream[walked])
            rows = np.concatenate([rows, walked[more_rows]])
            nodes = np.concatenate([nodes, more_nodes])
        if not len(rows):
            continue
        order = np.argsort(rows, kind="stable")
        rows, nodes = cand[rows[order]], nodes[order]
        taken[rows] = True
        out[name] = (rows, _positive(points, name, nodes))
    return out


def _as_written(t, fsizes: np.ndarray, stream: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The candidates whose faces are exactly the type's faces in order (as hepsmooth writes
    them): ``(rows, node lists (R, k))``; node ``i`` is where the stream first names it."""
    tnodes, tsizes = t.face_stream
    first = np.array([int(np.argmax(tnodes == i)) for i in range(t.num_nodes)])
    nodes = stream[:, first]
    ok = (fsizes == tsizes).all(axis=1) & (nodes[:, tnodes] == stream).all(axis=1)
    srt = np.sort(nodes, axis=1)
    ok &= (srt[:, 1:] != srt[:, :-1]).all(axis=1)
    rows = np.flatnonzero(ok)
    return rows, nodes[rows]


#: Cells per chunk of :func:`_walked` (its ``(C, F, k)`` position tables stay a few MB).
WALK_CHUNK = 1 << 13


def _walked(name: str, fsizes: np.ndarray, stream: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The candidates that are ``name`` by the face walk: ``(rows, node lists (R, k))``.

    The walk of :func:`matches`, vectorised over cells: the type's first face laid on the
    cell's first face of that size (no rotation, same direction), then every face of
    :func:`_walk_plan` onto the first unused face of its size that holds its mapped edge
    and agrees with the mapping so far. Every table type's symmetries take its first face
    onto any face of that size in any rotation and direction, so when this first seed fails
    no seed succeeds: the result is :func:`matches`' first match, cell by cell.
    """
    k = CELL_TYPES[name].num_nodes
    srt = np.sort(stream, axis=1)
    first = np.ones(srt.shape, dtype=bool)
    first[:, 1:] = srt[:, 1:] != srt[:, :-1]
    rows = np.flatnonzero(first.sum(axis=1) == k)  # exactly the type's number of nodes
    found, nodes = [], []
    for a in range(0, len(rows), WALK_CHUNK):
        part = rows[a : a + WALK_CHUNK]
        ids = srt[part][first[part]].reshape(-1, k)  # (C, k) the cells' point ids, sorted
        # every stream entry as its rank among the cell's ids (a local node number)
        row = np.arange(len(part))[:, None]
        shift = row * (int(ids.max()) + 1)
        local = np.searchsorted((ids + shift).ravel(), stream[part] + shift) - row * k
        ok, m = _walk_chunk(name, fsizes[part], local)
        found.append(part[ok])
        nodes.append(np.take_along_axis(ids[ok], m[ok], axis=1))
    if not found:
        return rows, np.zeros((0, k), dtype=np.int64)
    return np.concatenate(found), np.concatenate(nodes)


def _walk_chunk(name: str, fsizes: np.ndarray, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_walked` on ``C`` cells whose face streams are ``local (C, S)`` node numbers
    ``0 .. k-1``: ``(ok (C,), the local node playing each type node (C, k))``."""
    t = CELL_TYPES[name]
    k, (n, nf) = t.num_nodes, fsizes.shape
    c = np.arange(n)
    smax = int(fsizes.max())
    starts = np.cumsum(fsizes, axis=1) - fsizes  # (C, F) each face's start in the stream
    slot = np.arange(smax)
    valid = slot < fsizes[:, :, None]
    at = np.minimum(starts[:, :, None] + slot, local.shape[1] - 1)
    dense = np.where(valid, local[c[:, None, None], at], -1)  # (C, F, smax)
    pos = np.full((n, nf, k), -1, dtype=np.int64)  # where each local node is in each face
    cc, ff, qq = np.nonzero(valid)
    pos[cc, ff, dense[cc, ff, qq]] = qq
    m = np.full((n, k), -1, dtype=np.int64)
    taken = np.zeros((n, k), dtype=bool)  # local nodes mapped already
    f0 = t.faces[0]
    j0 = np.argmax(fsizes == len(f0), axis=1)
    m[:, list(f0)] = dense[c, j0, : len(f0)]
    taken[c[:, None], m[:, list(f0)]] = True
    used = np.zeros((n, nf), dtype=bool)
    used[c, j0] = True
    ok = np.ones(n, dtype=bool)
    for i, ia in _walk_plan(name):
        f = t.faces[i]
        s = len(f)
        ring = np.array([f[(ia + q) % s] for q in range(s)])  # the face from its mapped edge
        pu = np.take_along_axis(pos, np.broadcast_to(m[:, ring[0], None, None], (n, nf, 1)), 2)
        pv = np.take_along_axis(pos, np.broadcast_to(m[:, ring[1], None, None], (n, nf, 1)), 2)
        pu, pv = pu[:, :, 0], pv[:, :, 0]  # (C, F)
        forward, backward = (pv - pu) % s == 1, (pu - pv) % s == 1
        holds = (fsizes == s) & ~used & (pu >= 0) & (pv >= 0) & (forward | backward)
        step = np.where(forward, 1, -1)
        # the first face holding the edge; the others only where it does not agree
        chosen = np.argmax(holds, axis=1)
        img = _image(dense, pu, step, c, chosen, s)
        good = holds[c, chosen] & _agrees(m, taken, ring, img)
        retry = np.flatnonzero(~good & (holds.sum(axis=1) > 1))
        for j in range(nf):
            r = retry[holds[retry, j] & (chosen[retry] < j)]
            if not len(r):
                continue
            trial = _image(dense[r], pu[r], step[r], np.arange(len(r)), np.full(len(r), j), s)
            fine = _agrees(m[r], taken[r], ring, trial)
            chosen[r[fine]], img[r[fine]], good[r[fine]] = j, trial[fine], True
            retry = retry[~good[retry]]
        ok &= good
        hit = np.flatnonzero(ok)
        m[hit[:, None], ring] = img[hit]
        taken[hit[:, None], img[hit]] = True
        used[hit, chosen[hit]] = True
    srt = np.sort(m, axis=1)
    return ok & (srt[:, 1:] != srt[:, :-1]).all(axis=1), m


def _image(dense, pu, step, c, chosen, s: int) -> np.ndarray:
    """``(C, s)``: the nodes of face ``chosen`` of every cell from the mapped edge's first
    node on, in the edge's direction."""
    q = (pu[c, chosen][:, None] + step[c, chosen][:, None] * np.arange(s)) % s
    return dense[c, chosen][np.arange(len(c))[:, None], q]


def _agrees(m: np.ndarray, taken: np.ndarray, ring: np.ndarray, img: np.ndarray) -> np.ndarray:
    """``(C,)``: mapping the face's nodes ``ring`` onto ``img`` agrees with ``m`` and keeps
    it injective (a newly mapped node takes no local node mapped already, nor one twice)."""
    old = m[:, ring]
    same = ((old < 0) | (old == img)).all(axis=1)
    clash = (np.take_along_axis(taken, img, axis=1) & (old < 0)).any(axis=1)
    srt = np.sort(img, axis=1)
    return same & ~clash & (srt[:, 1:] != srt[:, :-1]).all(axis=1)


@cache
def _walk_plan(name: str) -> tuple[tuple[int, int], ...]:
    """The order in which :func:`matches`' walk maps the faces of ``name`` after its first:
    ``((face, position of its first mapped edge's first node), ...)``. It depends on the
    type alone (which of its nodes are mapped), not on the cell."""
    faces = CELL_TYPES[name].faces
    mapped, done, plan = set(faces[0]), {0}, []
    progress = True
    while progress and len(done) < len(faces):
        progress = False
        for i, f in enumerate(faces):
            if i in done:
                continue
            pairs = [
                a for a, b in zip(f, f[1:] + f[:1], strict=True) if a in mapped and b in mapped
            ]
            if not pairs:
                continue
            plan.append((i, f.index(pairs[0])))
            mapped |= set(f)
            done.add(i)
            progress = True
    assert len(done) == len(faces), name
    return tuple(plan)


def _positive(points: np.ndarray, name: str, nodes: np.ndarray) -> np.ndarray:
    """``nodes`` with the left-handed rows mirrored (signed volume by the type's faces)."""
    t = CELL_TYPES[name]
    if t.pyramid_base is not None:
        volumes = pyramid_volumes(points[nodes])
    else:
        volumes = fixed_volumes(points, nodes, t.faces)
    return t.mirrored(nodes, volumes < 0)
