"""Polyhedra that are really a table type (a tet, pyramid, pentagonal pyramid, wedge,
hexahedron or prism stored as a VTK polyhedron), recognised from their faces (docs/spec.md
§4.4).

A polyhedron matches a type when some assignment of its nodes to the type's nodes maps
the type's faces onto its faces (as node cycles, either direction). The search is a face
walk, not a permutation search: fix one face of the type on one face of the polyhedron
(every rotation and direction), then every face sharing a mapped edge has only one
candidate, and the walk either covers all faces or fails. Cells with the same face lists
in local numbering (one writer writes them all alike) share one search. The mesh keeps
the polyhedra and writes them back with their face lists; only the kernels' arrays see
the recognised type, and a left-handed match (faces listed inward) is mirrored.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..elements.cells import CELL_TYPES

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


def _walk(tfaces, pfaces, by_edge, m: dict[int, int], directions) -> dict[int, int] | None:
    """Map every face of the type from the seed mapping ``m`` (faces sharing mapped edges)."""
    done = {0}
    progress = True
    while progress and len(done) < len(tfaces):
        progress = False
        for i, f in enumerate(tfaces):
            if i in done:
                continue
            pairs = [(a, b) for a, b in zip(f, f[1:] + f[:1], strict=True) if a in m and b in m]
            if not pairs:
                continue
            a, b = pairs[0]
            found = None
            for j in by_edge.get(_edge(m[a], m[b]), ()):
                if len(pfaces[j]) == len(f):
                    found = _align(f, pfaces[j], m, directions)
                    if found is not None:
                        break
            if found is None:
                return None
            m, progress = found, True
            done.add(i)
    return m if len(done) == len(tfaces) else None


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
                m = _walk(t.faces, faces, by_edge, seed, directions)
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
    points: np.ndarray, cells: np.ndarray, faces
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{type: (rows, node lists (R, k))}`` of the polyhedra of a block that are table
    types, node lists positively oriented (mirrored where the faces were listed inward)."""
    found: dict[str, tuple[list[int], list[np.ndarray]]] = {}
    shapes = {(t.num_nodes, len(t.faces)) for t in (CELL_TYPES[n] for n in _CANDIDATES)}
    k, per_cell = cells.shape[1], faces.faces_per_cell()
    maybe = [c for c in range(len(cells)) if (k, int(per_cell[c])) in shapes]  # cheap filter
    for c in maybe:
        hit = recognise_polyhedron(local_faces(cells, faces, c))
        if hit is None:
            continue
        name, order = hit
        acc = found.setdefault(name, ([], []))
        acc[0].append(c)
        acc[1].append(cells[c, list(order)])
    out = {}
    for name, (rows, lists) in found.items():
        nodes = np.array(lists, dtype=np.int64)
        out[name] = (np.array(rows, dtype=np.int64), _positive(points, name, nodes))
    return out


def _positive(points: np.ndarray, name: str, nodes: np.ndarray) -> np.ndarray:
    """``nodes`` with the left-handed rows mirrored (signed volume by the type's faces)."""
    from .model import CellBlock, Mesh

    vol = Mesh(points, [CellBlock(name, nodes)]).block_volumes(0)
    flip = vol < 0
    nodes[flip] = nodes[flip][:, CELL_TYPES[name].mirror]
    return nodes
