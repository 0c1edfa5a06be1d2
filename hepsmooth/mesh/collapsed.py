"""Collapsed cells: cells written with repeated node ids, recognised as the cell they are.

Exporters (Tecplot, many FE pre-processors, VTK's own unstructured-grid writers fed by
them) store a wedge as a hexahedron ``(0, 1, 2, 2, 4, 5, 6, 6)``, a pyramid as a hexahedron
whose top face is one node, a tet as a wedge with a collapsed top, a pentagonal or
hexagonal pyramid as a pentagonal or hexagonal prism with a collapsed base (VTK's
``PentaHexa.vtk``), and so on. Judged as the cell type they are stored as, their collapsed
corners have zero volume and every one of them would be invalid. This module finds the
type they really are from the cell table alone: collapse the stored type's outward faces
(repeated nodes merged, faces left with fewer than three distinct nodes dropped) and look
for a table type whose outward faces are the same oriented cycles under some assignment
of the distinct nodes (docs/spec.md §4.4). A collapsed cell that is no table type is
*degenerate* (:func:`degenerate`): zero volume whatever its node positions, so it is
reported as such, never as a tangle to undo.

The mesh keeps the original node lists, so writers give them back unchanged; only the
kernels' arrays (:mod:`hepsmooth.mesh.arrays`) see the recognised cell.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..elements.cells import CELL_TYPES
from .polytypes import matches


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
    collapsed cell is no table type (a flat or knife-shaped cell: degenerate). The type is
    found by the face walk of :func:`hepsmooth.mesh.polytypes.matches` (orientation kept);
    of the type's symmetric assignments the smallest ``slots`` is returned, the first one a
    search over the permutations of the distinct slots in order would find.
    """
    faces = _collapsed_faces(name, pattern)
    if faces is None:
        return None
    distinct = sorted(set(pattern))
    local = {slot: i for i, slot in enumerate(distinct)}
    cycles = tuple(tuple(local[n] for n in f) for f in sorted(faces))
    found = [(t, tuple(distinct[i] for i in order))
             for t, order in matches(cycles, tuple(CELL_TYPES), directed=True)]  # fmt: skip
    if not found:
        return None
    target, slots = min(found, key=lambda hit: hit[1])
    assert {_canonical(tuple(slots[i] for i in f)) for f in CELL_TYPES[target].faces} == faces
    return target, slots


def degenerate(name: str, cells: np.ndarray) -> np.ndarray:
    """``(M,)`` bool: the ``name`` cells with repeated node ids that are no table type
    (:func:`recognise` is None). Their collapsed corners have zero volume whatever the node
    positions, so no node move can make them valid (docs/spec.md §4.4)."""
    out = np.zeros(len(cells), dtype=bool)
    if name not in CELL_TYPES or not len(cells):
        return out
    s = np.sort(cells, axis=1)
    collapsed = np.flatnonzero((s[:, 1:] == s[:, :-1]).any(axis=1))
    if not len(collapsed):
        return out
    patterns, inverse = np.unique(first_equal(cells[collapsed]), axis=0, return_inverse=True)
    for p, pattern in enumerate(patterns):
        if recognise(name, tuple(int(i) for i in pattern)) is None:
            out[collapsed[inverse.ravel() == p]] = True
    return out


def degenerate_cells(mesh) -> np.ndarray:
    """Indices (in the mesh) of its degenerate cells (:func:`degenerate`), ascending."""
    offsets = mesh.block_offsets()
    parts = [offsets[i] + np.flatnonzero(degenerate(b.type, b.cells))
             for i, b in enumerate(mesh.blocks) if b.type in CELL_TYPES]  # fmt: skip
    return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, dtype=np.int64)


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


def describe_degenerate(mesh, cells: np.ndarray, shown: int = 5) -> str:
    """``"12 cells are degenerate (penta_prism cells 0, 1, ...): ..."``: the mesh's degenerate
    ``cells`` (:func:`degenerate_cells`) in one sentence, the first ``shown`` named."""
    offsets = mesh.block_offsets()
    blocks = np.searchsorted(offsets, cells, side="right") - 1
    types = sorted({mesh.blocks[b].type for b in blocks})
    ids = ", ".join(str(int(c)) for c in cells[:shown]) + (", ..." if len(cells) > shown else "")
    n = len(cells)
    return (
        f"{n} cell{'s are' if n > 1 else ' is'} degenerate ({'/'.join(types)} cell"
        f"{'s' if n > 1 else ''} {ids}): {'their' if n > 1 else 'its'} repeated node ids form"
        " no cell type, so the collapsed corners have zero volume wherever the nodes are"
    )
