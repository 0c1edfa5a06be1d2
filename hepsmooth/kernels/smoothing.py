"""One fused iteration of the element smoothing loop (``hepsmooth.smooth``, docs/spec.md §3).

For each still-active element: transform, normalize (restore vertex centroid
and mean edge length), relax, then evaluate the termination test — all while
the element is in cache, in a single pass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import blocks
from .decomposition import mean_edge, node_centroid
from .geometry import JIT, PJIT, named
from .quality import edge_measures, plane_measures, pyramid_volume6
from .transforms import getme_block, paper_block


@njit(**JIT)
def normalize_element(X, e, edges, new, ni):
    """Move ``new[ni] (k, 3)`` to the vertex centroid of ``X[e]`` and scale it to its mean
    edge."""
    k = X.shape[1]
    c_old, l_old = node_centroid(X, e, k), mean_edge(X, e, edges)
    c_new, l_new = node_centroid(new, ni, k), mean_edge(new, ni, edges)
    s = l_old / l_new if l_new > 0.0 else 1.0
    for j in range(k):
        for d in range(3):
            new[ni, j, d] = c_old[d] + s * (new[ni, j, d] - c_new[d])


@njit(**JIT)
def finish_step(X, e, new, ni, finish, regmax, done, i):
    """Normalize and relax the transformed element ``new[ni]``, store it in ``X[e]``, and
    test it.

    ``finish = (normalize, edges, relaxation, n, target_ratio, tol, exact)``: ``edges``
    the element's edge table, ``n`` its base size (nodes ``n ..`` are apexes).
    ``regmax[i]``: its largest regularity measure; ``done[i] = regmax[i] < tol``
    and positive volume (the termination test of ``smooth``). Unless ``exact``,
    the plane measures are skipped while the edge measures already fail the test
    (``regmax`` is then a lower bound): they cost as much as all the others.
    """
    normalize, edges, relaxation, n, target_ratio, tol, exact = finish
    if normalize:
        normalize_element(X, e, edges, new, ni)
    for j in range(X.shape[1]):
        for d in range(3):
            X[e, j, d] = (1.0 - relaxation) * X[e, j, d] + relaxation * new[ni, j, d]
    r0, r1, r2, r3, mean_edge = edge_measures(X, e, n, target_ratio)
    m = max(max(r0, r1), max(r2, r3))
    if exact or m < tol:
        r4, r5 = plane_measures(X, e, n, mean_edge)
        m = max(m, max(r4, r5))
    if math.isnan(m):
        m = math.inf
    regmax[i] = m
    done[i] = m < tol and pyramid_volume6(X, e, n) > 0.0


def make_step(node_rule, name):
    """The smoothing iteration of a transformation (``transforms.make_transform``'s
    ``node_rule``: ``None`` for decomposition GETMe), its node rule compiled in.

    ``step(X, active, tables, sigma, unit, finish, regmax, done)``: one fused iteration
    on the elements ``X[active]``, in place (see ``finish_step``). The transformation runs
    SIMD across a block of active elements (``kernels.blocks``), the normalization,
    relaxation and test per element while the block is in cache.
    """
    GETME = node_rule is None
    BC, BN, AC, AN = (False,) * 4 if GETME else node_rule

    def step(X, active, tables, sigma, unit, finish, regmax, done):
        k = X.shape[1]
        for b in prange(blocks.n_blocks(active.shape[0])):
            start, m = blocks.block_span(b, active.shape[0])
            rows = blocks.scratch(k, X.dtype)  # per block, not per element
            new = blocks.scratch(k, X.dtype)
            moved = np.empty((blocks.BLOCK, k, 3), dtype=X.dtype)
            blocks.gather(X, active, start, m, rows)
            if GETME:
                blocks.centroid_center(rows, k, tables[0], tables[1], m)
                getme_block(rows, tables, sigma, new, m)
            else:
                paper_block(rows, tables, sigma, unit, new, m, BC, BN, AC, AN)
            blocks.store(new, k, moved, 0, m)
            for i in range(m):
                finish_step(X, active[start + i], moved, i, finish, regmax, done, start + i)

    return njit(**PJIT)(named(step, "step_" + name.replace("-", "_")))
