"""Topology helpers of the mesh model, vectorised with NumPy: runs, distinct rows, volumes."""

from __future__ import annotations

import itertools

import numpy as np

from .polyfaces import PolyFaces


def runs(keys: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of the maximal runs of equal consecutive ``keys``."""
    if len(keys) == 0:
        return []
    cuts = np.flatnonzero(keys[1:] != keys[:-1]) + 1
    bounds = np.concatenate([[0], cuts, [len(keys)]])
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


def _sorted_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(order, differs)``: an order that groups equal rows of an int64 ``(F, s)`` array,
    and ``differs (F-1,)``: whether sorted row ``i+1`` differs from row ``i``."""
    m = int(a.max()) + 1 if a.size else 1
    if m ** a.shape[1] < 2**62:
        # One int64 key per row (base-m digits): one argsort instead of lexsort's s
        # passes, ~3x faster on the faces of a large tet mesh.
        key = a[:, 0].copy()
        for j in range(1, a.shape[1]):
            key = key * m + a[:, j]
        order = np.argsort(key, kind="stable")
        srt = key[order]
        return order, srt[1:] != srt[:-1]
    # lexsort over the columns is ~10x faster than np.unique(axis=0) (which compares
    # rows as opaque byte strings) for the millions of faces of a large mesh.
    order = np.lexsort(a.T[::-1])
    srt = a[order]
    return order, (srt[1:] != srt[:-1]).any(axis=1)


def unique_rows_count(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct rows of an int64 ``(F, s)`` array: ``(rows (D, s), inverse (F,), counts (D,))``."""
    order, differs = _sorted_rows(a)
    new = np.ones(len(a), dtype=bool)
    new[1:] = differs
    group = np.cumsum(new) - 1
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = group
    return a[order[new]], inverse, np.bincount(group, minlength=int(new.sum()))


def singleton_rows(a: np.ndarray) -> np.ndarray:
    """Indices of the rows of an int64 ``(F, s)`` array that occur exactly once."""
    order, differs = _sorted_rows(a)
    alone = np.ones(len(a), dtype=bool)
    alone[1:] &= differs
    alone[:-1] &= differs
    return order[alone]


def polyhedron_volumes(points: np.ndarray, pf: PolyFaces, ref: np.ndarray) -> np.ndarray:
    """Signed volumes ``(M,)`` of closed polyhedra with outward faces (``ref (M, 3)``: any)."""
    sizes = pf.face_sizes()
    fcell = pf.face_cells()
    x = points[pf.nodes]  # (S, 3)
    centroid = np.add.reduceat(x, pf.face_offsets[:-1], axis=0) / sizes[:, None] if len(x) else x
    # Fan every face from its centroid: triangles (c_f, p_j, p_{j+1}), cyclic within the face.
    nxt = np.arange(len(x)) + 1
    nxt[pf.face_offsets[1:] - 1] = pf.face_offsets[:-1]
    face_of_node = np.repeat(np.arange(pf.num_faces), sizes)
    r = ref[fcell[face_of_node]]
    a = centroid[face_of_node] - r
    b = x - r
    c = x[nxt] - r
    tet6 = np.einsum("ij,ij->i", a, np.cross(b, c))
    per_face = np.bincount(face_of_node, weights=tet6, minlength=pf.num_faces)
    return np.bincount(fcell, weights=per_face, minlength=pf.num_cells) / 6.0


def pyramid_volumes(X: np.ndarray) -> np.ndarray:
    """Signed volumes ``(N,)`` of n-gonal pyramids ``X (N, n+1, 3)``: the sum of the BDAMe
    tets ``(b_i, b_{i+1}, c, a)``, ``c`` the base vertex centroid (docs/spec.md §2.1).

    ``Σ_i det[b_i - c, b_{i+1} - c, a - c] = (Σ_i u_i × u_{i+1}) · (a - c)`` with
    ``u_i = b_i - c``, accumulated one base edge at a time over contiguous ``(N,)``
    columns (5x faster than ``np.cross`` on the ``(N, n, 3)`` array, measured).
    """
    n = X.shape[1] - 1
    c = X[:, :n].mean(axis=1)
    u = [np.ascontiguousarray(X[:, i] - c) for i in range(n)]
    area = np.zeros_like(c)  # Σ u_i × u_{i+1}
    for i in range(n):
        p, q = u[i], u[(i + 1) % n]
        area[:, 0] += p[:, 1] * q[:, 2] - p[:, 2] * q[:, 1]
        area[:, 1] += p[:, 2] * q[:, 0] - p[:, 0] * q[:, 2]
        area[:, 2] += p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    return np.einsum("ij,ij->i", area, X[:, n] - c) / 6.0


#: Cells per chunk of :func:`fixed_volumes` (bounds its temporaries to a few MB).
VOLUME_CHUNK = 1 << 12


def fixed_volumes(
    points: np.ndarray, cells: np.ndarray, faces: tuple[tuple[int, ...], ...] | PolyFaces
) -> np.ndarray:
    """Signed volumes ``(M,)`` float64 of cells ``(M, k)`` of one type (``faces``: its
    outward local faces) or of polyhedra (``faces``: their :class:`PolyFaces`).

    Divergence theorem over the outward faces, each face fanned from its node centroid
    (:func:`polyhedron_volumes`), in chunks of :data:`VOLUME_CHUNK` cells: the fan arrays
    are ~7 ``(S, 3)`` floats per face slot, which for a whole block made the conformity
    check need 8x the memory of smoothing.
    """
    out = np.empty(len(cells))
    for a in range(0, len(cells), VOLUME_CHUNK):
        z = min(a + VOLUME_CHUNK, len(cells))
        if isinstance(faces, PolyFaces):
            pf = faces.slice(a, z)
        else:
            pf = PolyFaces.from_fixed(cells[a:z], faces)
        ref = points[cells[a:z]].mean(axis=1)  # any point works; a near one is stable
        out[a:z] = polyhedron_volumes(points, pf, ref)
    return out


def _rotated_to_min(cycles: np.ndarray) -> np.ndarray:
    """Each cycle of ``cycles (F, s)`` rotated to start at its smallest node id."""
    start = np.argmin(cycles, axis=1)
    cols = (start[:, None] + np.arange(cycles.shape[1])) % cycles.shape[1]
    return np.take_along_axis(cycles, cols, axis=1)


def folded_faces(faces: dict[int, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Pairs of cells ``(K, 2)`` (global ids, each pair once, ascending) that overlap by
    their topology: they hold a face with the *same* orientation (two positive cells then lie
    on the same side of it), or a face that a third cell holds too.

    ``faces``: :meth:`Mesh.faces` (outward cycles and their cells). In a conforming mesh of
    positive cells every interior face is held twice, once in each direction.
    """
    pairs = []
    for nodes, cell in faces.values():
        if len(nodes) < 2:
            continue
        order, differs = _sorted_rows(np.sort(nodes, axis=1))
        first = np.concatenate([[True], differs])  # a group of equal faces starts here
        if first.all():
            continue
        group = np.cumsum(first) - 1
        size = np.bincount(group)[group]
        lead = np.maximum.accumulate(np.where(first, np.arange(len(order)), 0))
        later = np.flatnonzero(~first)
        # the node after the smallest one gives a cycle's direction
        turn = _rotated_to_min(nodes[order[later]])[:, 1]
        turn_lead = _rotated_to_min(nodes[order[lead[later]]])[:, 1]
        bad = later[(turn == turn_lead) | (size[later] > 2)]
        pairs.append(np.sort(np.stack([cell[order[lead[bad]]], cell[order[bad]]], axis=1), 1))
    if not pairs:
        return np.zeros((0, 2), dtype=np.int64)
    return np.unique(np.concatenate(pairs), axis=0).astype(np.int64)


def mirrored_cells(faces: dict, pairs: np.ndarray) -> np.ndarray:
    """The cells of ``pairs`` (:func:`folded_faces`) whose every shared face is held the same
    way by the one neighbour across it: a cell with a mirrored node order (its outward faces
    all point in), ascending. A cell with a face held three times is none."""
    if not len(pairs):
        return np.zeros(0, dtype=np.int64)
    shared, crowded = [], []
    for nodes, cell in faces.values():
        if len(nodes) < 2:
            continue
        order, differs = _sorted_rows(np.sort(nodes, axis=1))
        first = np.concatenate([[True], differs])
        group = np.cumsum(first) - 1
        size = np.bincount(group)[group]
        shared.append(cell[order[size >= 2]])
        crowded.append(cell[order[size > 2]])
    n = int(pairs.max()) + 1
    count = lambda cells: np.bincount(np.concatenate(cells), minlength=n)[:n]  # noqa: E731
    folded = np.bincount(pairs.ravel(), minlength=n)
    mirrored = (folded > 0) & (folded == count(shared)) & (count(crowded) == 0)
    return np.flatnonzero(mirrored).astype(np.int64)


def distinct_polygons(polygons: list[np.ndarray]) -> list[np.ndarray]:
    """``polygons`` without repeats (the same node set once, first cycle kept), by size."""
    by_size: dict[int, list[np.ndarray]] = {}
    for p in polygons:
        if len(p):
            by_size.setdefault(p.shape[1], []).append(np.asarray(p, dtype=np.int64))
    out = []
    for parts in by_size.values():
        faces = np.concatenate(parts)
        _, inverse, _ = unique_rows_count(np.sort(faces, axis=1))
        _, first = np.unique(inverse, return_index=True)
        out.append(faces[np.sort(first)])
    return out
