"""One fused iteration of the element smoothing loop (``hepsmooth.smooth``, docs/spec.md §3).

For each still-active element: transform, normalize (restore vertex centroid
and mean edge length), relax, then evaluate the termination test — all while
the element is in cache, in a single pass, SIMD across blocks of active elements
(``kernels.blocks``) but for the plane measures of the test.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import blocks
from .geometry import JIT, PJIT, named
from .quality import EDGE_ROWS, edge_rows, plane_measures, pyramid_volume6
from .transforms import getme_block, paper_block


@njit(**JIT)
def normalize_rows(rows, new, k, edges, tmp, m):
    """Move each lane of ``new`` to the vertex centroid of ``rows`` and scale it to its
    mean edge length (the smoothing loop's normalization, docs/spec.md §3)."""
    blocks.size_ratio(rows, new, k, edges, tmp, m)
    for j in range(k):
        for d in range(3):
            for i in range(m):
                new[3 * j + d, i] = tmp[d, i] + tmp[3, i] * (new[3 * j + d, i] - tmp[4 + d, i])


@njit(**JIT)
def finish_block(X, active, start, m, rows, new, tmp, finish, regmax, done):
    """Normalize and relax the transformed block ``new``, store it in ``X[active]``, and
    test each element.

    ``finish = (normalize, edges, relaxation, n, target_ratio, tol, exact)``: ``edges``
    the element's edge table, ``n`` its base size (nodes ``n ..`` are apexes).
    ``regmax[i]``: its largest regularity measure; ``done[i] = regmax[i] < tol``
    and positive volume (the termination test of ``smooth``). Unless ``exact``,
    the plane measures are skipped while the edge measures already fail the test
    (``regmax`` is then a lower bound): they cost as much as all the others. Everything
    but the plane measures and the volume runs SIMD across the block.
    """
    normalize, edges, relaxation, n, target_ratio, tol, exact = finish
    k = X.shape[1]
    if normalize:
        normalize_rows(rows, new, k, edges, tmp, m)
    for r in range(3 * k):
        for i in range(m):
            rows[r, i] = (1.0 - relaxation) * rows[r, i] + relaxation * new[r, i]
    edge_rows(rows, k, n, target_ratio, tmp, m)
    blocks.scatter(rows, k, X, active, start, m)
    for i in range(m):
        e = active[start + i]
        worst = max(max(tmp[0, i], tmp[1, i]), max(tmp[2, i], tmp[3, i]))
        if exact or worst < tol:
            r4, r5 = plane_measures(X, e, n, tmp[4, i])
            worst = max(worst, max(r4, r5))
        if math.isnan(worst):
            worst = math.inf
        regmax[start + i] = worst
        done[start + i] = worst < tol and pyramid_volume6(X, e, n) > 0.0


def make_step(node_rule, name):
    """The smoothing iteration of a transformation (``transforms.make_transform``'s
    ``node_rule``: ``None`` for decomposition GETMe), its node rule compiled in.

    ``step(X, active, tables, sigma, unit, finish, regmax, done)``: one fused iteration
    on the elements ``X[active]``, in place (see ``finish_step``). The transformation runs
    SIMD across a block of active elements (``kernels.blocks``), then ``finish_block``
    while the block is in cache.
    """
    GETME = node_rule is None
    BC, BN, AC, AN = (False,) * 4 if GETME else node_rule

    def step(X, active, tables, sigma, unit, finish, regmax, done):
        k = X.shape[1]
        for b in prange(blocks.n_blocks(active.shape[0])):
            start, m = blocks.block_span(b, active.shape[0])
            rows = blocks.scratch(k, X.dtype)  # per block, not per element
            new = blocks.scratch(k, X.dtype)
            tmp = np.empty((EDGE_ROWS, blocks.BLOCK), dtype=np.float64)
            blocks.gather(X, active, start, m, rows)
            if GETME:
                blocks.centroid_center(rows, k, tables[0], tables[1], m)
                getme_block(rows, tables, sigma, new, m)
            else:
                paper_block(rows, tables, sigma, unit, new, m, BC, BN, AC, AN)
            finish_block(X, active, start, m, rows, new, tmp, finish, regmax, done)

    return njit(**PJIT)(named(step, "step_" + name.replace("-", "_")))
