"""General polyhedra in the mesh passes (docs/spec.md §4.6): tables read at run time.

A cell type's tables are compile-time constants (``cell``); general polyhedra each have
their own faces, so their tables travel as one run-time ``PolyTables`` record ``POLY``
(built by ``hepsmooth.mesh.polycells``), the ``poly`` field of ``topo``. Polyhedron ``p``
is internal cell ``c = POLY.first_cell + p``; its ``k`` real nodes are loaded into
``ext[0, :k]`` as for any cell, its virtual nodes (face centroids, then the cell centroid)
after them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .. import blocks
from ..geometry import JIT, PJIT, point, tet_energy, tet_mean_ratio, tet_volume6
from ..transforms import add_tet_moves
from .cell import load_real, scale_and_relax, store_cell, weight
from .frames import from_frame, size_goal, to_frame


class PolyTables(NamedTuple):
    """The run-time tables of a mesh's general polyhedra, read by name (``POLY.face_nodes``).
    Arrays are int64 and C-contiguous; ``p`` numbers the polyhedra from 0, ``f`` their
    faces, local node indices ``0 .. k-1`` are positions in the cell's node list."""

    first_cell: int
    """Internal cell index of polyhedron 0 (the polyhedra come last, ``POLY_TYPE``)."""
    ext_size: int
    """Largest extended element (real + virtual nodes) of any polyhedron: scratch size."""
    max_nodes: int
    """Most real nodes of any polyhedron: scratch size."""
    cell_faces: np.ndarray
    """``(M + 1,)`` CSR: the faces of polyhedron ``p`` are ``cell_faces[p] ..
    cell_faces[p + 1] - 1``."""
    face_ptr: np.ndarray
    """``(F + 1,)`` CSR into ``face_nodes``: face ``f``'s nodes are
    ``face_nodes[face_ptr[f] : face_ptr[f + 1]]``."""
    face_nodes: np.ndarray
    """Each face's local node cycle, oriented outward."""
    face_virtual: np.ndarray
    """``(F,)``: the extended-element index of face ``f``'s centroid, ``-1`` for a triangle
    (which has none)."""
    centroid: np.ndarray
    """``(M,)``: the extended-element index of polyhedron ``p``'s vertex centroid."""
    corner_ptr: np.ndarray
    """``(M + 1,)`` CSR into ``corners``."""
    corners: np.ndarray
    """``(Nc, 4)``: corner tets, local ``(v, a, b, d)`` (vertices on exactly three faces)."""
    edge_ptr: np.ndarray
    """``(M + 1,)`` CSR into ``edges``."""
    edges: np.ndarray
    """``(E, 2)``: each polyhedron's edges, local node pairs (mean edge length)."""
    image_ptr: np.ndarray
    """``(M + 1,)`` CSR into ``images``: polyhedron ``p``'s entries start at
    ``image_ptr[p]``, one per real node."""
    images: np.ndarray
    """Decomposition tets per real node (GETMe averages that many images)."""
    q_ref: float
    """The quality normalization (dimensionless): the cube's mean decomposition-tet mean
    ratio, so a cube scores 1."""


@njit(**JIT)
def add_virtual(ext, p, k, POLY):
    """Face centroids of the polygons and the vertex centroid of polyhedron ``p``, after its
    ``k`` real nodes in ``ext``."""
    CFACE, FPTR, FLOC = POLY.cell_faces, POLY.face_ptr, POLY.face_nodes
    FVIRT, CG = POLY.face_virtual, POLY.centroid
    for f in range(CFACE[p], CFACE[p + 1]):
        v = FVIRT[f]
        if v < 0:
            continue
        s0, s1 = FPTR[f], FPTR[f + 1]
        for d in range(3):
            acc = 0.0
            for r in range(s0, s1):
                acc += ext[0, FLOC[r], d]
            ext[0, v, d] = acc / (s1 - s0)
    g = CG[p]
    for d in range(3):
        acc = 0.0
        for j in range(k):
            acc += ext[0, j, d]
        ext[0, g, d] = acc / k


@njit(**JIT)
def face_tets(FPTR, f):
    """Number of decomposition tets of face ``f``: one for a triangle, one per edge else."""
    m = FPTR[f + 1] - FPTR[f]
    return 1 if m == 3 else m


@njit(**JIT)
def face_tet(FPTR, FLOC, FVIRT, f, i, g):
    """Tet ``i`` of face ``f`` as ext indices: ``(p_{i+1}, p_i, f, g)``, a triangle
    ``(p_0, p_2, p_1, g)`` (the face walked backwards, then the cell centroid)."""
    s0 = FPTR[f]
    m = FPTR[f + 1] - s0
    if m == 3:
        return FLOC[s0], FLOC[s0 + 2], FLOC[s0 + 1], g
    j = i + 1 if i + 1 < m else 0
    return FLOC[s0 + j], FLOC[s0 + i], FVIRT[f], g


@njit(**JIT)
def _points(ext, t):
    return point(ext, 0, t[0]), point(ext, 0, t[1]), point(ext, 0, t[2]), point(ext, 0, t[3])


@njit(**JIT)
def quality(ext, p, k, POLY):
    """``(normalized quality, valid)`` of polyhedron ``p`` (real nodes loaded in ``ext``).

    Quality: the mean decomposition-tet mean ratio over ``QREF``. Valid: every
    decomposition tet and every corner tet positive (docs/spec.md §4.6).
    """
    add_virtual(ext, p, k, POLY)
    CFACE, FPTR, FLOC = POLY.cell_faces, POLY.face_ptr, POLY.face_nodes
    FVIRT, CG = POLY.face_virtual, POLY.centroid
    CPTR, CORNERS = POLY.corner_ptr, POLY.corners
    acc = 0.0
    worst = math.inf
    n = 0
    for f in range(CFACE[p], CFACE[p + 1]):
        for i in range(face_tets(FPTR, f)):
            p0, p1, p2, p3 = _points(ext, face_tet(FPTR, FLOC, FVIRT, f, i, CG[p]))
            m = tet_mean_ratio(p0, p1, p2, p3)
            acc += m
            worst = min(worst, m)
            n += 1
    for r in range(CPTR[p], CPTR[p + 1]):
        c = (CORNERS[r, 0], CORNERS[r, 1], CORNERS[r, 2], CORNERS[r, 3])
        p0, p1, p2, p3 = _points(ext, c)
        if not tet_volume6(p0, p1, p2, p3) > 0.0:
            worst = 0.0
    return acc / n / POLY.q_ref, worst > 0.0


@njit(**JIT)
def energy(ext, p, k, POLY):
    """Mean tet energy (docs/spec.md §2.2) over polyhedron ``p``'s decomposition tets."""
    add_virtual(ext, p, k, POLY)
    CFACE, FPTR, FLOC = POLY.cell_faces, POLY.face_ptr, POLY.face_nodes
    FVIRT, CG = POLY.face_virtual, POLY.centroid
    acc = 0.0
    n = 0
    for f in range(CFACE[p], CFACE[p + 1]):
        for i in range(face_tets(FPTR, f)):
            p0, p1, p2, p3 = _points(ext, face_tet(FPTR, FLOC, FVIRT, f, i, CG[p]))
            acc += tet_energy(p0, p1, p2, p3)
            n += 1
    return acc / n


@njit(**JIT)
def transform(ext, p, k, sigma, relaxation, goal, out, POLY):
    """docs/spec.md §4 step 1 of polyhedron ``p`` into ``out[0, :k]``: decomposition GETMe
    (each real node to the mean of its tet images), scaling to the mean edge length ``goal``
    (``0``: the old one), relaxation."""
    add_virtual(ext, p, k, POLY)
    CFACE, FPTR, FLOC = POLY.cell_faces, POLY.face_ptr, POLY.face_nodes
    FVIRT, CG = POLY.face_virtual, POLY.centroid
    EPTR, EDGES, IPTR, IMAGES = POLY.edge_ptr, POLY.edges, POLY.image_ptr, POLY.images
    for j in range(k):
        out[0, j, 0] = 0.0
        out[0, j, 1] = 0.0
        out[0, j, 2] = 0.0
    for f in range(CFACE[p], CFACE[p + 1]):
        for i in range(face_tets(FPTR, f)):
            t = face_tet(FPTR, FLOC, FVIRT, f, i, CG[p])
            p0, p1, p2, p3 = _points(ext, t)
            add_tet_moves(out, 0, k, t[0], t[1], t[2], t[3], p0, p1, p2, p3)
    i0 = IPTR[p]
    for j in range(k):
        s = sigma / IMAGES[i0 + j]
        for d in range(3):
            out[0, j, d] = ext[0, j, d] + s * out[0, j, d]
    scale_and_relax(ext, out, k, EDGES[EPTR[p] : EPTR[p + 1]], relaxation, goal)


# --- passes over the polyhedra c0 .. c1-1 (the same arguments as the cell passes + POLY) ----


@njit(**PJIT)
def evaluate(P, c0, c1, cptr, cnodes, q, valid, FR, POLY):
    """Normalized quality ``q[c]`` and validity ``valid[c]`` of polyhedra ``c0 .. c1-1``, each
    against its target (``FR``, ``kernels.mesh.frames``)."""
    n = c1 - c0
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        stop = start + m
        ext = np.empty((1, POLY.ext_size, 3), dtype=P.dtype)  # per block, not per cell
        for i in range(start, stop):
            c = c0 + i
            k = load_real(P, cptr, cnodes, c, ext)
            to_frame(ext, k, FR, c)
            q[c], valid[c] = quality(ext, c - POLY.first_cell, k, POLY)


@njit(**PJIT)
def evaluate_energy(P, c0, c1, cptr, cnodes, out, POLY):
    """Mean tet energy of polyhedra ``c0 .. c1-1``."""
    n = c1 - c0
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        stop = start + m
        ext = np.empty((1, POLY.ext_size, 3), dtype=P.dtype)
        for i in range(start, stop):
            c = c0 + i
            k = load_real(P, cptr, cnodes, c, ext)
            out[c] = energy(ext, c - POLY.first_cell, k, POLY)


@njit(**PJIT)
def getme(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, FR, POLY):
    """docs/spec.md §4 step 1 for polyhedra ``c0 .. c1-1``, each in its target frame (``FR``):
    new node positions into ``Y[slot]``, averaging weights ``(1 - q)^η`` into ``w[c]``."""
    n = c1 - c0
    goal = size_goal(FR)
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        stop = start + m
        ext = np.empty((1, POLY.ext_size, 3), dtype=P.dtype)
        out = np.empty((1, POLY.max_nodes, 3), dtype=P.dtype)
        for i in range(start, stop):
            c = c0 + i
            k = load_real(P, cptr, cnodes, c, ext)
            to_frame(ext, k, FR, c)
            transform(ext, c - POLY.first_cell, k, sigma, relaxation, goal, out, POLY)
            from_frame(out, k, FR, c, P, cnodes[cptr[c]])
            store_cell(Y, cptr[c], out, k)
            w[c] = weight(q[c], eta)
