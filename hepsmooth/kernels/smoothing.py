"""One fused iteration of the element smoothing loop (``hepsmooth.smooth``, docs/spec.md §3).

For each still-active element: transform, normalize (restore vertex centroid
and mean edge length), relax, then evaluate the termination test — all while
the element is in cache, in a single pass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .decomposition import chunk_range, mean_edge, n_chunks, node_centroid
from .geometry import JIT, PJIT, named
from .quality import edge_measures, plane_measures, pyramid_volume6
from .transforms import getme_rule, paper_rule


@njit(**JIT)
def normalize_element(X, e, edges, new):
    """Move ``new (1, k, 3)`` to the vertex centroid of ``X[e]`` and scale it to its mean edge."""
    k = X.shape[1]
    c_old, l_old = node_centroid(X, e, k), mean_edge(X, e, edges)
    c_new, l_new = node_centroid(new, 0, k), mean_edge(new, 0, edges)
    s = l_old / l_new if l_new > 0.0 else 1.0
    for j in range(new.shape[1]):
        for d in range(3):
            new[0, j, d] = c_old[d] + s * (new[0, j, d] - c_new[d])


@njit(**JIT)
def finish_step(X, e, new, finish, regmax, done, i):
    """Normalize and relax the transformed element ``new``, store it in ``X[e]``, and test it.

    ``finish = (normalize, edges, relaxation, n, target_ratio, tol, exact)``: ``edges``
    the element's edge table, ``n`` its base size (nodes ``n ..`` are apexes).
    ``regmax[i]``: its largest regularity measure; ``done[i] = regmax[i] < tol``
    and positive volume (the termination test of ``smooth``). Unless ``exact``,
    the plane measures are skipped while the edge measures already fail the test
    (``regmax`` is then a lower bound): they cost as much as all the others.
    """
    normalize, edges, relaxation, n, target_ratio, tol, exact = finish
    if normalize:
        normalize_element(X, e, edges, new)
    for j in range(X.shape[1]):
        for d in range(3):
            X[e, j, d] = (1.0 - relaxation) * X[e, j, d] + relaxation * new[0, j, d]
    r0, r1, r2, r3, mean_edge = edge_measures(X, e, n, target_ratio)
    m = max(max(r0, r1), max(r2, r3))
    if exact or m < tol:
        r4, r5 = plane_measures(X, e, n, mean_edge)
        m = max(m, max(r4, r5))
    if math.isnan(m):
        m = math.inf
    regmax[i] = m
    done[i] = m < tol and pyramid_volume6(X, e, n) > 0.0


def make_paper_step(node_rule, name):
    """The smoothing iteration of one of the paper's transformations, its node rule compiled in.

    ``step(X, active, tables, sigma, unit, finish, regmax, done)``: one fused iteration
    on the elements ``X[active]``, in place (see ``finish_step``).
    """
    BC, BN, AC, AN = node_rule

    def step(X, active, tables, sigma, unit, finish, regmax, done):
        for chunk in prange(n_chunks(active.shape[0])):
            start, stop = chunk_range(chunk, active.shape[0])
            new = np.empty((1, X.shape[1], 3), dtype=X.dtype)  # per chunk, not per element
            for i in range(start, stop):
                paper_rule(X, active[i], tables, sigma, unit, new, 0, BC, BN, AC, AN)
                finish_step(X, active[i], new, finish, regmax, done, i)

    return njit(**PJIT)(named(step, "step_" + name.replace("-", "_")))


@njit(**PJIT)
def step_decomposition(X, active, tables, sigma, unit, finish, regmax, done):
    """The smoothing iteration of decomposition GETMe (``getme_rule``)."""
    for chunk in prange(n_chunks(active.shape[0])):
        start, stop = chunk_range(chunk, active.shape[0])
        new = np.empty((1, X.shape[1], 3), dtype=X.dtype)
        for i in range(start, stop):
            getme_rule(X, active[i], tables, sigma, unit, new, 0)
            finish_step(X, active[i], new, finish, regmax, done, i)
