"""Untangling: free nodes moved until no corner or decomposition tet is inverted (spec §4.8).

A cell is valid when every decomposition tet and every Jacobian corner of it has a
positive determinant ``d_k`` (six times a signed tet volume, §4.1). Untangling minimises,
node by node, the *untangling energy* of the cells around the node,

    F(x) = Σ_cells Σ_k max(0, 1 - d_k(x) / θ_k)²,      θ_k = τ · mean_k |d_k|,

the squared hinge of Mesquite's untangle-beta objective (Knupp 2001), with the threshold
``θ`` of each cell taken from the cell's own mean absolute determinant over its
decomposition tets (and, separately, its corners) when the node visit starts: scale-free,
defined for every cell type and for general polyhedra alike, and positive on an inverted
cell. With the thresholds held during a visit each ``d_k`` is affine in the node (a
corner, a tet of real nodes) or nearly so (tets through face and cell centroids), so
``F`` is convex or nearly so in the node's position, zero exactly when every determinant
of those cells is at least its threshold. A visit takes a few steepest-descent steps
(central-difference gradient, a halving line search from a move of the node's mean edge
length); every accepted move lowers ``F``, so the valid cells around the node stay at or
above their thresholds unless an inverted one gains more.

Serial Gauss-Seidel over a node list (the free nodes near invalid cells, chosen by the
driver, ``hepsmooth.mesh.untangle``): a tangle is local, and the list is short.
Computed in float64 whatever the points' type.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.extending import overload

from ..geometry import JIT, named, point, tet_volume6
from . import polygons, polyhedra
from .cell import _tet, add_virtual, ext_size, load_moved, load_real
from .dispatch import by_type, poly_sizes

#: Descent steps per node visit, halvings of the line search before a visit gives up.
DESCENT_STEPS = 3
HALVINGS = 30
#: Central-difference step of the gradient, relative to the node's mean edge length.
FD_STEP = 1e-5


@njit(**JIT)
def hinge(d, theta):
    """``max(0, 1 - d / θ)²`` (0 for ``θ <= 0``: the scale probe)."""
    if not theta > 0.0:
        return 0.0
    r = 1.0 - d / theta
    return r * r if r > 0.0 else 0.0


@njit(**JIT)
def untangle_terms(ext, theta_tet, theta_corner, TAB):
    """``(F, mean |d| of the decomposition tets, mean |d| of the corners)`` of one cell of a
    table type (real nodes loaded in ``ext``; ``F`` with thresholds ``θ``)."""
    add_virtual(ext, TAB)
    TETS = TAB.tets
    f = 0.0
    st = 0.0
    for i in range(TETS.shape[0]):
        p0, p1, p2, p3 = _tet(ext, TETS, i)
        d = tet_volume6(p0, p1, p2, p3)
        st += abs(d)
        f += hinge(d, theta_tet)
    NC, CORNERS = TAB.num_corners, TAB.corners
    sc = 0.0
    for i in range(NC):
        pc = point(ext, 0, CORNERS[i, 0])
        d = tet_volume6(
            pc, point(ext, 0, CORNERS[i, 1]), point(ext, 0, CORNERS[i, 2]),
            point(ext, 0, CORNERS[i, 3]),
        )  # fmt: skip
        sc += abs(d)
        f += hinge(d, theta_corner)
    return f, st / TETS.shape[0], sc / max(NC, 1)


@njit(**JIT)
def poly_untangle_terms(ext, p, k, theta_tet, theta_corner, POLY):
    """``untangle_terms`` of general polyhedron ``p`` (docs/spec.md §4.6 decomposition)."""
    polyhedra.add_virtual(ext, p, k, POLY)
    CFACE, FPTR, FLOC = POLY.cell_faces, POLY.face_ptr, POLY.face_nodes
    FVIRT, CG = POLY.face_virtual, POLY.centroid
    CPTR, CORNERS = POLY.corner_ptr, POLY.corners
    f = 0.0
    st = 0.0
    n = 0
    for fc in range(CFACE[p], CFACE[p + 1]):
        for i in range(polyhedra.face_tets(FPTR, fc)):
            t = polyhedra.face_tet(FPTR, FLOC, FVIRT, fc, i, CG[p])
            p0, p1, p2, p3 = polyhedra._points(ext, t)
            d = tet_volume6(p0, p1, p2, p3)
            st += abs(d)
            f += hinge(d, theta_tet)
            n += 1
    sc = 0.0
    for r in range(CPTR[p], CPTR[p + 1]):
        t = (CORNERS[r, 0], CORNERS[r, 1], CORNERS[r, 2], CORNERS[r, 3])
        p0, p1, p2, p3 = polyhedra._points(ext, t)
        d = tet_volume6(p0, p1, p2, p3)
        sc += abs(d)
        f += hinge(d, theta_corner)
    return f, st / max(n, 1), sc / max(CPTR[p + 1] - CPTR[p], 1)


@njit(**JIT)
def polygon_untangle_terms(ext, p, k, theta_tet, theta_corner, POLY):
    """``untangle_terms`` of polygon ``p`` (docs/spec.md §4.12): its corners' ``d_j``
    (``polygons.corner_det``) take the decomposition tets' part, threshold ``theta_tet``."""
    n = (POLY.normals[p, 0], POLY.normals[p, 1], POLY.normals[p, 2])
    f = 0.0
    s = 0.0
    for j in range(k):
        d = polygons.corner_det(ext, j, k, n)
        s += abs(d)
        f += hinge(d, theta_tet)
    return f, s / k, s / k


#: ``untangle_terms(ext, θ_tet, θ_corner, TABS[t])``.
untangle_any = by_type(untangle_terms, "ext, theta_tet, theta_corner", "untangle_any")


def untangle_of(t, c, k, ext, theta_tet, theta_corner, TABS, POLY):
    """``untangle_terms`` of cell ``c`` of type ``t`` (a table type or a general polyhedron,
    as ``dispatch.quality_of``). Callable only inside numba kernels."""
    raise NotImplementedError("only callable inside numba kernels")


@overload(untangle_of, inline="always")
def _untangle_of(t, c, k, ext, theta_tet, theta_corner, TABS, POLY):
    if isinstance(POLY, types.NoneType):
        return lambda t, c, k, ext, theta_tet, theta_corner, TABS, POLY: untangle_any(
            t, ext, theta_tet, theta_corner, TABS
        )
    terms = polygon_untangle_terms if polygons.is_polygon_tables(POLY) else poly_untangle_terms

    def impl(t, c, k, ext, theta_tet, theta_corner, TABS, POLY):
        if t == len(TABS):
            return terms(ext, c - POLY.first_cell, k, theta_tet, theta_corner, POLY)
        return untangle_any(t, ext, theta_tet, theta_corner, TABS)

    return impl


INLINE = dict(JIT, inline="always")


@njit(**INLINE)
def node_energy(P, i, x, cells, POLY, ext, theta, TABS):
    """``F`` over node ``i``'s cells with the node at ``x``, thresholds ``theta (cells, 2)``."""
    cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell = cells
    f = 0.0
    for r in range(ns_ptr[i], ns_ptr[i + 1]):
        s = ns_slot[r]
        c = slot_cell[s]
        k = load_moved(P, cptr, cnodes, c, s, x[0], x[1], x[2], ext)
        j = r - ns_ptr[i]
        f += untangle_of(ctype[c], c, k, ext, theta[j, 0], theta[j, 1], TABS, POLY)[0]
    return f


@njit(**INLINE)
def node_thresholds(P, i, length, cells, POLY, ext, theta, tau, TABS):
    """``θ = τ · mean |d|`` of node ``i``'s cells at the current positions into ``theta``."""
    cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell = cells
    floor = 1e-3 * length * length * length  # a collapsed cell still has a scale
    for r in range(ns_ptr[i], ns_ptr[i + 1]):
        c = slot_cell[ns_slot[r]]
        k = load_real(P, cptr, cnodes, c, ext)
        _, st, sc = untangle_of(ctype[c], c, k, ext, 0.0, 0.0, TABS, POLY)
        j = r - ns_ptr[i]
        theta[j, 0] = tau * max(st, floor)
        theta[j, 1] = tau * max(sc, floor)


@njit(**INLINE)
def visit(P, i, length, cells, POLY, ext, theta, tau, TABS):
    """Lower ``F`` at free node ``i`` (module docstring); returns ``F`` after the visit."""
    node_thresholds(P, i, length, cells, POLY, ext, theta, tau, TABS)
    x = (np.float64(P[i, 0]), np.float64(P[i, 1]), np.float64(P[i, 2]))
    f0 = node_energy(P, i, x, cells, POLY, ext, theta, TABS)
    h = FD_STEP * length
    for _ in range(DESCENT_STEPS):
        if f0 == 0.0:
            break
        g0 = node_energy(P, i, (x[0] + h, x[1], x[2]), cells, POLY, ext, theta, TABS)
        g0 -= node_energy(P, i, (x[0] - h, x[1], x[2]), cells, POLY, ext, theta, TABS)
        g1 = node_energy(P, i, (x[0], x[1] + h, x[2]), cells, POLY, ext, theta, TABS)
        g1 -= node_energy(P, i, (x[0], x[1] - h, x[2]), cells, POLY, ext, theta, TABS)
        g2 = node_energy(P, i, (x[0], x[1], x[2] + h), cells, POLY, ext, theta, TABS)
        g2 -= node_energy(P, i, (x[0], x[1], x[2] - h), cells, POLY, ext, theta, TABS)
        gn = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        if not gn > 0.0:
            break
        step = length / gn
        moved = False
        for _ in range(HALVINGS):
            y = (x[0] - step * g0, x[1] - step * g1, x[2] - step * g2)
            f = node_energy(P, i, y, cells, POLY, ext, theta, TABS)
            if f < f0:
                x, f0, moved = y, f, True
                break
            step *= 0.5
        if not moved:
            break
    P[i, 0] = x[0]
    P[i, 1] = x[1]
    P[i, 2] = x[2]
    return f0


@njit(**INLINE)
def mean_edge_at(P, i, nn_ptr, nn_idx):
    """Mean distance from node ``i`` to its edge neighbours."""
    length = 0.0
    for r in range(nn_ptr[i], nn_ptr[i + 1]):
        n = nn_idx[r]
        dx = P[n, 0] - P[i, 0]
        dy = P[n, 1] - P[i, 1]
        dz = P[n, 2] - P[i, 2]
        length += math.sqrt(dx * dx + dy * dy + dz * dz)
    return length / max(nn_ptr[i + 1] - nn_ptr[i], 1)


class UntanglePasses(NamedTuple):
    """The untangling kernels of one set of cell types (``make_untangle_passes``)."""

    sweeps: object
    cell_energy: object


def make_untangle_passes(TABS, name: str) -> UntanglePasses:
    """The untangling sweep with the cell types' tables ``TABS`` compiled in (a closure, for
    the cache key: see ``kernels.mesh.mixed.make_mixed_passes``)."""
    EXT = ext_size(TABS)

    def sweeps(P, free, nodes, topo, neighbours, tau, count):
        """``count`` Gauss-Seidel sweeps over ``nodes`` (free ones moved); returns the sum of
        the visited nodes' ``F`` in the last sweep (0: every threshold met around them)."""
        ns_ptr, POLY = topo.ns_ptr, topo.poly
        cells = (topo.cptr, topo.cnodes, topo.ctype, topo.ns_ptr, topo.ns_slot, topo.slot_cell)
        nn_ptr, nn_idx = neighbours
        most = 1
        for j in range(nodes.shape[0]):
            i = nodes[j]
            most = max(most, ns_ptr[i + 1] - ns_ptr[i])
        theta = np.empty((most, 2))
        ext = np.empty((1, max(EXT, poly_sizes(POLY)[0]), 3))
        total = 0.0
        for _ in range(count):
            total = 0.0
            for j in range(nodes.shape[0]):
                i = nodes[j]
                if not free[i] or nn_ptr[i + 1] == nn_ptr[i]:
                    continue
                length = mean_edge_at(P, i, nn_ptr, nn_idx)
                if length > 0.0:
                    total += visit(P, i, length, cells, POLY, ext, theta, tau, TABS)
        return total

    def cell_energy(P, topo, tau, out):
        """``F`` of every cell with its own thresholds (``τ`` times its mean ``|d|``), ``(C,)``:
        0 for a cell whose determinants all reach them."""
        cptr, cnodes, ctype, POLY = topo.cptr, topo.cnodes, topo.ctype, topo.poly
        ext = np.empty((1, max(EXT, poly_sizes(POLY)[0]), 3))
        for c in range(ctype.shape[0]):
            k = load_real(P, cptr, cnodes, c, ext)
            _, st, sc = untangle_of(ctype[c], c, k, ext, 0.0, 0.0, TABS, POLY)
            k = load_real(P, cptr, cnodes, c, ext)
            out[c] = untangle_of(ctype[c], c, k, ext, tau * st, tau * sc, TABS, POLY)[0]

    return UntanglePasses(
        njit(**JIT)(named(sweeps, f"untangle_sweeps_{name}")),
        njit(**JIT)(named(cell_energy, f"untangle_cell_energy_{name}")),
    )
