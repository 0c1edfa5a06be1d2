"""Closest points on a triangulated patch near where each node was (docs/spec.md §4.3).

A sliding node moves less than an edge length per smoothing step, so its closest point on
its patch lies among the triangles around its previous one: ``closest_near`` searches the
triangles touching the vertices of the triangles around the node's *anchor* vertex (its
two-ring), then moves the anchor to the nearest vertex of the triangle found and searches
again until the anchor stays (a walk), so the search follows the node across the patch.
Against a search of the whole patch (trimesh's R-tree query) this costs about a hundred
triangle tests per node instead of a tree walk and a Python pass per step (the query took
0.45 s of a 0.5 s GETMe iteration on a 10⁴-node sphere; this takes 0.02 s), and it never
jumps to another sheet of the surface that happens to be nearer (the other side of a thin
wall).
"""

from __future__ import annotations

import math

from numba import njit, prange

from .geometry import JIT, PJIT, add, dot, scale, sub

#: Most walks of a search from anchor to nearer anchor (each a two-ring search): a node that
#: moved far since its last projection (back to the best mesh of a phase) walks there.
MAX_WALK = 64


@njit(**JIT)
def closest_on_triangle(p, a, b, c):
    """The point of triangle ``abc`` closest to ``p`` (Ericson, *Real-Time Collision
    Detection*, §5.1.5: the Voronoi regions of the vertices, edges and face in turn)."""
    ab, ac, ap = sub(b, a), sub(c, a), sub(p, a)
    d1, d2 = dot(ab, ap), dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = sub(p, b)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        den = d1 - d3
        return add(a, scale(ab, d1 / den if den != 0.0 else 0.0))
    cp = sub(p, c)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        den = d2 - d6
        return add(a, scale(ac, d2 / den if den != 0.0 else 0.0))
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        den = (d4 - d3) + (d5 - d6)
        return add(b, scale(sub(c, b), (d4 - d3) / den if den != 0.0 else 0.0))
    den = va + vb + vc
    if den == 0.0:  # a degenerate triangle: its nearest vertex
        return a
    v, w = vb / den, vc / den
    return add(a, add(scale(ab, v), scale(ac, w)))


@njit(**JIT)
def _vertex(V, i):
    return (V[i, 0], V[i, 1], V[i, 2])


@njit(**PJIT)
def closest_near(P, nodes, anchor, V, F, vf_ptr, vf_idx, out, tri):
    """For each ``r``: the point of the patch ``(V (Nv, 3), F (T, 3))`` closest to
    ``P[nodes[r]]`` among the triangles of the two-ring of vertex ``anchor[r]`` into
    ``out[r]`` and its triangle into ``tri[r]``; ``anchor[r]`` becomes the triangle's vertex
    nearest to that point. ``vf_ptr``/``vf_idx``: the triangles of each vertex (CSR)."""
    for r in prange(nodes.shape[0]):
        i = nodes[r]
        x = (P[i, 0], P[i, 1], P[i, 2])
        a = anchor[r]
        for _ in range(MAX_WALK):  # until the nearest vertex is the anchor searched from
            bt, y = _closest_in_ring(x, a, V, F, vf_ptr, vf_idx)
            near = _nearest_vertex(y, bt, a, V, F)
            if near == a:
                break
            a = near
        out[r, 0], out[r, 1], out[r, 2] = y[0], y[1], y[2]
        tri[r] = bt
        anchor[r] = a


@njit(**JIT)
def _closest_in_ring(x, a, V, F, vf_ptr, vf_idx):
    """``(triangle, point)``: the point closest to ``x`` on the two-ring of vertex ``a``."""
    best = math.inf
    bt = -1
    bp = x
    for s in range(vf_ptr[a], vf_ptr[a + 1]):
        t0 = vf_idx[s]
        for k in range(3):
            v = F[t0, k]
            for s2 in range(vf_ptr[v], vf_ptr[v + 1]):
                t = vf_idx[s2]
                y = closest_on_triangle(
                    x, _vertex(V, F[t, 0]), _vertex(V, F[t, 1]), _vertex(V, F[t, 2])
                )
                d = sub(y, x)
                dd = dot(d, d)
                if dd < best:
                    best, bt, bp = dd, t, y
    return bt, bp


@njit(**JIT)
def _nearest_vertex(y, t, a, V, F):
    """The vertex of triangle ``t`` nearest to ``y`` (``a`` when there is no triangle)."""
    if t < 0:
        return a
    near, nd = a, math.inf
    for k in range(3):
        v = F[t, k]
        e = sub(_vertex(V, v), y)
        de = dot(e, e)
        if de < nd:
            near, nd = v, de
    return near
