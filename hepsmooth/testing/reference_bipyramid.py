"""Plain-NumPy reference for n-gonal bipyramids (the tests' oracle for ``family="bipyramid"``).

Written from the text of docs/bipyramids.md (and docs/spec.md §2-§3) only, independently of
the numba kernels and of the element tables (no ``hepsmooth.elements`` import): index
shifts by ``np.roll``, the volume by the divergence theorem over the 2n boundary
triangles, the best-fit plane by ``np.linalg.svd``. The per-tet measures and the tet
GETMe step are those of :mod:`hepsmooth.testing.reference`. Vectorized over elements,
float64, clarity over speed.

Conventions: ``X`` has shape ``(N, n+2, 3)``: base ``b_0 .. b_{n-1}`` (counter-clockwise
seen from the top apex), top apex ``a`` (index ``n``), bottom apex ``a'`` (index
``n + 1``); base indices mod n; ``n >= 3``. BDAMe: ``c`` = base vertex centroid (or
given centres), top tets ``(b_i, b_{i+1}, c, a)`` then bottom tets ``(b_{i+1}, b_i, c, a')``.
"""

from __future__ import annotations

import numpy as np

from .reference import tet_energy, tet_getme, tet_mean_ratio


def _f64(X) -> np.ndarray:
    return np.asarray(X, dtype=np.float64)


def _split(X):
    """``(b, b shifted by +1, top apex (N, 3), bottom apex (N, 3))``."""
    X = _f64(X)
    b = X[:, :-2]
    return b, np.roll(b, -1, axis=1), X[:, -2], X[:, -1]


def decompose(X, centers=None) -> np.ndarray:
    """The 2n BDAMe tets, shape ``(N, 2n, 4, 3)``: rows ``i < n`` are ``(b_i, b_{i+1}, c, a)``,
    rows ``n + i`` are ``(b_{i+1}, b_i, c, a')``."""
    b, b1, top, bottom = _split(X)
    c = b.mean(axis=1) if centers is None else _f64(centers).reshape(-1, 3)
    C = np.broadcast_to(c[:, None], b.shape)
    T = np.broadcast_to(top[:, None], b.shape)
    B = np.broadcast_to(bottom[:, None], b.shape)
    upper = np.stack([b, b1, C, T], axis=2)
    lower = np.stack([b1, b, C, B], axis=2)
    return np.concatenate([upper, lower], axis=1)


def _per_tet(fn, X, centers):
    tets = decompose(X, centers)
    N, m = tets.shape[:2]
    return fn(tets.reshape(N * m, 4, 3)).reshape(N, m)


def energy(X, centers=None) -> np.ndarray:
    """``(1/2n) Σ e(T)`` over the 2n BDAMe tets (paper Theorem 2.1, docs/spec.md §2.2)."""
    return _per_tet(tet_energy, X, centers).mean(axis=1)


def mean_ratio(X, centers=None) -> np.ndarray:
    """``(1/2n) Σ q(T)`` over the 2n BDAMe tets (docs/spec.md §2.3)."""
    return _per_tet(tet_mean_ratio, X, centers).mean(axis=1)


def _det_of_tets(T) -> np.ndarray:
    p0 = T[:, 0]
    return np.einsum("mi,mi->m", T[:, 1] - p0, np.cross(T[:, 2] - p0, T[:, 3] - p0))


def valid(X, centers=None) -> np.ndarray:
    """True where all 2n BDAMe tets have positive volume (no extra corners for bipyramids)."""
    return (_per_tet(_det_of_tets, X, centers) > 0.0).all(axis=1)


def volume(X) -> np.ndarray:
    """Signed volume by the divergence theorem: ``Σ det[p, q, r] / 6`` over the outward boundary
    triangles ``(b_i, b_{i+1}, a)`` and ``(b_{i+1}, b_i, a')``.

    The BDAMe tets' internal faces cancel in pairs, so this equals the sum of their signed
    volumes for any (also non-planar or inverted) element. Computed relative to the node
    centroid (the sum is translation invariant; this keeps rounding small).
    """
    X = _f64(X)
    b, b1, top, bottom = _split(X - X.mean(axis=1, keepdims=True))
    T = np.broadcast_to(top[:, None], b.shape)
    B = np.broadcast_to(bottom[:, None], b.shape)
    up = np.einsum("nki,nki->nk", b, np.cross(b1, T))
    down = np.einsum("nki,nki->nk", b1, np.cross(b, B))
    return (up.sum(axis=1) + down.sum(axis=1)) / 6.0


def _cv(lengths: np.ndarray) -> np.ndarray:
    return lengths.std(axis=1) / lengths.mean(axis=1)


def regularity(X) -> np.ndarray:
    """The six docs/spec.md §2.4 measures, ``(N, 6)``, for bipyramids (docs/bipyramids.md).

    Base-edge CV, short-diagonal CV, CV of the 2n lateral edges to both apexes,
    diagonal-ratio deviation, base planarity, the larger apex offset (the last two
    relative to the mean base edge).
    """
    b, b1, top, bottom = _split(X)
    n = b.shape[1]
    edge = np.linalg.norm(b1 - b, axis=-1)
    diag = np.linalg.norm(np.roll(b, -2, axis=1) - b, axis=-1)
    lat = np.concatenate(
        [np.linalg.norm(top[:, None] - b, axis=-1), np.linalg.norm(bottom[:, None] - b, axis=-1)],
        axis=1,
    )
    L = edge.mean(axis=1)
    ratio = np.abs(diag.mean(axis=1) / L / (2.0 * np.cos(np.pi / n)) - 1.0)
    c = b.mean(axis=1)
    _, _, vt = np.linalg.svd(b - c[:, None])
    u = vt[:, -1]  # unit normal of the least-squares base plane
    planarity = np.abs(np.einsum("nki,ni->nk", b - c[:, None], u)).max(axis=1) / L
    offsets = []
    for apex in (top, bottom):
        d = apex - c
        offsets.append(np.linalg.norm(d - np.einsum("ni,ni->n", d, u)[:, None] * u, axis=-1))
    offset = np.maximum(*offsets) / L
    return np.stack([_cv(edge), _cv(diag), _cv(lat), ratio, planarity, offset], axis=1)


def decomposition_transform(X, sigma: float) -> np.ndarray:
    """Decomposition GETMe (docs/spec.md §1.4) on the 2n BDAMe tets; nodes = mean of images.

    Base node ``b_i`` has four images: vertex 0 of top tet i, vertex 1 of top tet i-1,
    vertex 1 of bottom tet i, vertex 0 of bottom tet i-1. Each apex has n images
    (vertex 3 of its n tets); the moved centre (vertex 2) is discarded.
    """
    X = _f64(X)
    n = X.shape[1] - 2
    moved = tet_getme(decompose(X), sigma)  # (N, 2n, 4, 3)
    up, down = moved[:, :n], moved[:, n:]
    base = (
        up[:, :, 0]
        + np.roll(up[:, :, 1], 1, axis=1)
        + down[:, :, 1]
        + np.roll(down[:, :, 0], 1, axis=1)
    ) / 4.0
    top = up[:, :, 3].mean(axis=1, keepdims=True)
    bottom = down[:, :, 3].mean(axis=1, keepdims=True)
    return np.concatenate([base, top, bottom], axis=1)


def _centroid_and_size(X):
    """Vertex centroid of all n + 2 nodes and the mean length of the 3n edges."""
    b, b1, top, bottom = _split(X)
    edges = np.concatenate([b1 - b, top[:, None] - b, bottom[:, None] - b], axis=1)
    return _f64(X).mean(axis=1, keepdims=True), np.linalg.norm(edges, axis=-1).mean(axis=1)


def normalize(X_new, X_old) -> np.ndarray:
    """docs/spec.md §3 for bipyramids: ``X_new`` moved to ``X_old``'s vertex centroid (n + 2
    nodes) and scaled to its mean length of the 3n edges."""
    c_new, L_new = _centroid_and_size(X_new)
    c_old, L_old = _centroid_and_size(X_old)
    return c_old + (_f64(X_new) - c_new) * (L_old / L_new)[:, None, None]


def smooth_step(X, sigma: float, normalize: bool = True, relaxation: float = 1.0) -> np.ndarray:
    """One iteration of ``smooth(family="bipyramid")``: decomposition GETMe, optionally
    normalize, then relax ``(1 - ρ) X + ρ T``."""
    X = _f64(X)
    T = decomposition_transform(X, sigma)
    if normalize:
        T = _normalize(T, X)
    return (1.0 - relaxation) * X + relaxation * T


_normalize = normalize
