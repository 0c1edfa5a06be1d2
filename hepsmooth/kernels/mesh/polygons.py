"""Polygons in the mesh passes (docs/spec.md §4.12): triangles, quads and n-gons, planar or on
a surface, with tables read at run time.

A polygon run (a mesh without volume cells, or ``surface_only``) puts its polygons where a
volume run puts its general polyhedra: the last kernel type, their tables the ``poly`` field
of ``topo`` as one ``PolygonTables`` record (built by ``hepsmooth.mesh.polygonal``), which
the generated dispatch (``dispatch.quality_of``) tells from ``PolyTables`` by its type, at
compile time. Polygon ``p`` is internal cell ``c = POLY.first_cell + p``; its ``k`` nodes,
in their cycle, are loaded into ``ext[0, :k]`` as for any cell.

Each polygon is measured against a fixed unit *reference normal* (``POLY.normals[p]``: the
plane's normal of a planar mesh, the input surface's normal at the polygon on a surface):

* corner ``j`` (``u = x_{j+1} - x_j``, ``v = x_{j-1} - x_j``) has ``d_j = n · (u × v)``, twice
  its signed area about ``n``; the polygon is valid when every ``d_j > 0``;
* the quality is the harmonic mean over the corners of the GETMe book's corner mean ratio
  ``2 t_j = 2 det(S_j) / tr(S_j^T S_j)`` (the summands of its eq. 2.6) with
  ``S_j = D_j W_k^{-1}`` against the corner of the regular k-gon: 1 for a regular polygon,
  in (0, 1] for a valid one, 0 for an invalid one; the book's arithmetic mean lets a
  smoother flatten one corner for three good ones (docs/spec.md §4.12);
* the GETMe step is the book's generalized polygon transformation (eq. 5.26),
  ``x'_j = c1 R(x_{j+1} - x_{j-1}) + c2 (x_{j-1} + x_{j+1}) + c3 x_j`` with ``R(d) = d × n``
  (the in-plane rotation by -90°), then scaled about its (unchanged) centroid back to the
  old mean edge length and relaxed, as every cell's step (docs/spec.md §4 step 1). The
  decomposition step size ``σ`` of the volume cells does not apply.

Computed in the points' type, as every pass.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .. import blocks
from ..geometry import JIT, PJIT, cross, dot, point, sub
from .cell import load_real, scale_and_relax, store_cell, weight
from .frames import size_goal


class PolygonTables(NamedTuple):
    """The run-time tables of a polygon run's polygons, read by name (``POLY.normals``)."""

    first_cell: int
    """Internal cell index of polygon 0 (the polygons come last)."""
    ext_size: int
    """Most nodes of any polygon: the scratch size (polygons have no virtual node)."""
    max_nodes: int
    """Most nodes of any polygon (equal to ``ext_size``)."""
    normals: np.ndarray
    """``(M, 3)`` float64: each polygon's unit reference normal."""
    coefficients: np.ndarray
    """``(K + 1, 3)`` float64: ``(c1, c2, c3)`` of the k-gon's transformation (row ``k``)."""
    edges: np.ndarray
    """``(K + 1, K, 2)`` int64: row ``k`` holds the k-gon's cycle edges ``(j, j + 1 mod k)``
    in its first ``k`` entries (the mean edge length of the step's scaling)."""
    corner: np.ndarray
    """``(K + 1, 2)`` float64: ``(a, b)`` of the regular k-gon's corner, ``a = cos(2π/k) - 1``,
    ``b = sin(2π/k)`` (row ``k``; ``W_k = [[a, a], [b, -b]]``)."""


@njit(**JIT)
def _normal(POLY, p):
    N = POLY.normals
    return (N[p, 0], N[p, 1], N[p, 2])


@njit(**JIT)
def corner_det(ext, j, k, n):
    """``d_j = n · (u × v)`` of corner ``j`` of the polygon in ``ext[0, :k]``."""
    c = point(ext, 0, j)
    u = sub(point(ext, 0, (j + 1) % k), c)
    v = sub(point(ext, 0, (j + k - 1) % k), c)
    return dot(n, cross(u, v))


def is_polygon_tables(POLY) -> bool:
    """Whether the numba type ``POLY`` (the ``poly`` field of ``topo``) is ``PolygonTables``:
    the dispatch's compile-time test."""
    return getattr(POLY, "instance_class", None) is PolygonTables


@njit(**JIT)
def quality(ext, p, k, POLY):
    """``(quality, valid)`` of polygon ``p`` (module docstring: the corners' harmonic mean), its
    ``k`` nodes loaded in ``ext``; ``(0, False)`` as soon as a corner is not positive."""
    n = _normal(POLY, p)
    a, b = POLY.corner[k, 0], POLY.corner[k, 1]
    det_w = 2.0 * abs(a) * b
    b4, a4 = 4.0 * b * b, 4.0 * a * a
    inverse_sum = 0.0
    for j in range(k):
        c = point(ext, 0, j)
        u = sub(point(ext, 0, (j + 1) % k), c)
        v = sub(point(ext, 0, (j + k - 1) % k), c)
        d = dot(n, cross(u, v))
        if not d > 0.0:
            return d * 0.0, False
        m = sub(u, v)
        s = (u[0] + v[0], u[1] + v[1], u[2] + v[2])
        inverse_sum += (dot(m, m) / b4 + dot(s, s) / a4) / (2.0 * d / det_w)  # 1 / (2 t_j)
    return k / inverse_sum, True


@njit(**JIT)
def transform(ext, p, k, sigma, relaxation, goal, out, POLY):
    """The polygon GETMe step of polygon ``p`` (module docstring, eq. 5.26) into ``out[0, :k]``:
    transformed, then scaled about its (unchanged) centroid to the mean edge length ``goal``
    (0: the old one) and relaxed as every cell's step (``cell.scale_and_relax``, over the
    k-gon's cycle edges ``POLY.edges[k, :k]``). ``sigma``: unused (the volume cells' step
    size)."""
    n = _normal(POLY, p)
    c1, c2, c3 = POLY.coefficients[k, 0], POLY.coefficients[k, 1], POLY.coefficients[k, 2]
    for j in range(k):
        x = point(ext, 0, j)
        a = point(ext, 0, (j + k - 1) % k)
        b = point(ext, 0, (j + 1) % k)
        r = cross(sub(b, a), n)
        for d in range(3):
            out[0, j, d] = c1 * r[d] + c2 * (a[d] + b[d]) + c3 * x[d]
    scale_and_relax(ext, out, k, POLY.edges[k, :k], relaxation, goal)


# --- passes over the polygons c0 .. c1-1 (the same arguments as the cell passes + POLY) ----


@njit(**PJIT)
def evaluate(P, c0, c1, cptr, cnodes, q, valid, FR, POLY):
    """Mean ratio ``q[c]`` and validity ``valid[c]`` of polygons ``c0 .. c1-1`` (``FR``: the
    regular target only, which polygon runs always have)."""
    n = c1 - c0
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        ext = np.empty((1, POLY.ext_size, 3), dtype=P.dtype)  # per block, not per cell
        for i in range(start, start + m):
            c = c0 + i
            k = load_real(P, cptr, cnodes, c, ext)
            q[c], valid[c] = quality(ext, c - POLY.first_cell, k, POLY)


@njit(**PJIT)
def evaluate_energy(P, c0, c1, cptr, cnodes, out, POLY):
    """No BDAMe energy is defined for polygons: ``out[c] = NaN``."""
    for c in prange(c0, c1):
        out[c] = np.nan


@njit(**PJIT)
def getme(P, c0, c1, cptr, cnodes, q, sigma, relaxation, eta, Y, w, FR, POLY):
    """The polygon GETMe step of polygons ``c0 .. c1-1``: new node positions into ``Y[slot]``,
    averaging weights ``(1 - q)^η`` into ``w[c]``."""
    n = c1 - c0
    goal = size_goal(FR)
    for b in prange(blocks.n_blocks(n)):
        start, m = blocks.block_span(b, n)
        ext = np.empty((1, POLY.ext_size, 3), dtype=P.dtype)
        out = np.empty((1, POLY.max_nodes, 3), dtype=P.dtype)
        for i in range(start, start + m):
            c = c0 + i
            k = load_real(P, cptr, cnodes, c, ext)
            transform(ext, c - POLY.first_cell, k, sigma, relaxation, goal, out, POLY)
            store_cell(Y, cptr[c], out, k)
            w[c] = weight(q[c], eta)
