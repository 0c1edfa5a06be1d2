"""Collapsed cells: cells written with repeated node ids, recognised as the cell they are.

Exporters (Tecplot, many FE pre-processors, VTK's own unstructured-grid writers fed by
them) store a wedge as a hexahedron ``(0, 1, 2, 2, 4, 5, 6, 6)``, a pyramid as a hexahedron
whose top face is one node, a tet as a wedge with a collapsed top, and so on. Judged as
the cell type they are stored as, their collapsed corners have zero volume and every one
of them would be invalid. This module finds the type they really are from the cell table
alone: collapse the stored type's outward faces (repeated nodes merged, faces left with
fewer than three distinct nodes dropped) and look for a table type whose outward faces are
the same oriented cycles under some assignment of the distinct nodes (docs/spec.md §4.4).

The mesh keeps the original node lists, so writers give them back unchanged; only the
kernels' arrays (:mod:`hepsmooth.mesh.arrays`) see the recognised cell.
"""

from __future__ import annotations

from functools import cache
from itertools import permutations

import numpy as np

from ..elements.cells import CELL_TYPES


def first_equal(cells: np.ndarray) -> np.ndarray:
    """``(M, k)``: for each local slot, the first slot holding the same node id."""
    eq = cells[:, :, None] == cells[:, None, :]  # eq[m, j, i]: slot j repeats slot i
    return np.argmax(eq, axis=2).astype(np.int64)


def _cycle(face: tuple[int, ...], pattern: tuple[int, ...]) -> tuple[int, ...] | None:
    """A face's node cycle after merging repeated slots (consecutive repeats dropped); None
    if a node comes back after another (the face folds over itself)."""
    nodes = [pattern[i] for i in face]
    out = [n for j, n in enumerate(nodes) if n != nodes[j - 1]]
    if len(out) > 1 and out[0] == out[-1]:  # a one-node face
        out = out[:1]
    return tuple(out) if len(set(out)) == len(out) else None


def _canonical(cycle: tuple[int, ...]) -> tuple[int, ...]:
    """The rotation of ``cycle`` that starts at its smallest node (orientation kept)."""
    j = cycle.index(min(cycle))
    return cycle[j:] + cycle[:j]


def _collapsed_faces(name: str, pattern: tuple[int, ...]) -> frozenset | None:
    """The oriented faces left after the collapse, or None if a face folds onto another."""
    cycles = [_cycle(f, pattern) for f in CELL_TYPES[name].faces]
    if any(c is None for c in cycles):
        return None
    faces = [c for c in cycles if len(c) >= 3]
    keys = [frozenset(f) for f in faces]
    if len(set(keys)) != len(keys):
        return None  # two faces merged (a flat cell): no volume cell is left
    return frozenset(_canonical(f) for f in faces)


@cache
def recognise(name: str, pattern: tuple[int, ...]) -> tuple[str, tuple[int, ...]] | None:
    """``(real type, slots)`` of a ``name`` cell whose slot ``j`` repeats slot ``pattern[j]``.

    ``slots[i]`` is the stored slot that becomes node ``i`` of the real type, whose outward
    faces are exactly the collapsed outward faces (so orientation is kept). None when the
    collapsed cell is no table type (a flat or knife-shaped cell).
    """
    faces = _collapsed_faces(name, pattern)
    if faces is None:
        return None
    distinct = sorted(set(pattern))
    for target, t in CELL_TYPES.items():
        if t.num_nodes != len(distinct) or len(t.faces) != len(faces):
            continue
        for perm in permutations(distinct):
            mapped = {_canonical(tuple(perm[i] for i in f)) for f in t.faces}
            if mapped == faces:
                return target, perm
    return None


def split_collapsed(
    name: str, cells: np.ndarray
) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Separate a block's collapsed cells from the others.

    Returns ``(keep, found)``: ``keep (M,)`` bool, the rows that stay cells of ``name``
    (regular ones and collapsed ones that are no table type, which stay invalid);
    ``found[type] = (rows, node lists (R, k_type))`` of the recognised ones.
    """
    keep = np.ones(len(cells), dtype=bool)
    s = np.sort(cells, axis=1)
    collapsed = np.flatnonzero((s[:, 1:] == s[:, :-1]).any(axis=1))  # cheap test first
    if not len(collapsed):
        return keep, {}
    found: dict[str, tuple[list, list]] = {}
    patterns, inverse = np.unique(first_equal(cells[collapsed]), axis=0, return_inverse=True)
    for p, pattern in enumerate(patterns):
        hit = recognise(name, tuple(int(i) for i in pattern))
        if hit is None:
            continue
        target, slots = hit
        rows = collapsed[inverse.ravel() == p]
        keep[rows] = False
        acc = found.setdefault(target, ([], []))
        acc[0].append(rows)
        acc[1].append(cells[rows][:, list(slots)])
    return keep, {t: (np.concatenate(r), np.concatenate(c)) for t, (r, c) in found.items()}
