"""Plain-NumPy reference implementation of hepsmooth's element math (the tests' oracle).

Written independently of the numba kernels in :mod:`hepsmooth.kernels`, from
docs/spec.md §1–§3 only, with deliberately different formulations where natural
(``np.roll`` index shifts, circumcenters via ``np.linalg.solve``, the mean ratio
via the explicit ``W`` matrix, the best-fit plane via ``np.linalg.svd``).
Everything is vectorized over elements and computed in float64; speed is not a
goal, clarity is.

Conventions: ``X`` has shape ``(N, n+1, 3)``; base nodes ``b_0..b_{n-1}`` in
cyclic order, apex ``a`` last (index ``n``); indices mod ``n``; ``n >= 3``.
"""

from __future__ import annotations

import numpy as np

#: docs/spec.md §2.3: columns are the edge vectors of the regular unit tet from vertex 0.
W = np.array(
    [
        [1.0, 0.5, 0.5],
        [0.0, np.sqrt(3.0) / 2.0, np.sqrt(3.0) / 6.0],
        [0.0, 0.0, np.sqrt(2.0) / np.sqrt(3.0)],
    ]
)
W_INV = np.linalg.inv(W)


def _f64(X) -> np.ndarray:
    return np.asarray(X, dtype=np.float64)


def _parts(X):
    """``(b, b shifted by +1, b shifted by +2, a)``: ``b_{k}``, ``b_{k+1}``, ``b_{k+2}``, ``a``."""
    X = _f64(X)
    b = X[:, :-1]
    return b, np.roll(b, -1, axis=1), np.roll(b, -2, axis=1), X[:, -1:]


def normals(X, orientation: str = "consistent") -> np.ndarray:
    """Unscaled face normal ``n_k`` assigned to node ``k``, shape ``(N, n+1, 3)`` (docs/spec.md
    §1.1)."""
    b, b1, b2, a = _parts(X)
    n = b.shape[1]
    lateral = np.cross(a - b1, b2 - b1)  # n_k = (a - b_{k+1}) x (b_{k+2} - b_{k+1})
    base = np.cross(b[:, 0] - b[:, n - 1], b[:, n - 2] - b[:, n - 1])
    if orientation == "paper":
        if n != 6:
            raise ValueError('orientation="paper" is defined for n = 6 only')
        A = a[:, 0]
        lateral[:, 4] = np.cross(b[:, 5] - A, b[:, 0] - A)
        lateral[:, 5] = np.cross(b[:, 0] - A, b[:, 1] - A)
        base = np.cross(b[:, 4] - b[:, 5], b[:, 0] - b[:, 5])
    elif orientation != "consistent":
        raise ValueError(f"unknown orientation {orientation!r}")
    return np.concatenate([lateral, base[:, None]], axis=1)


def face_centroids(X) -> np.ndarray:
    """Centroid ``c_k`` of face ``k``: lateral ``(b_{k+1}, b_{k+2}, a)``, base last (docs/spec.md
    §1.3)."""
    b, b1, b2, a = _parts(X)
    return np.concatenate([(b1 + b2 + a) / 3.0, b.mean(axis=1, keepdims=True)], axis=1)


def scaled(nrm: np.ndarray, scaling: str = "sqrt") -> np.ndarray:
    """``ν = n/sqrt|n|`` ("sqrt") or ``n/|n|`` ("unit"); ``ν = 0`` where ``n = 0`` (docs/spec.md
    §1.2)."""
    length = np.linalg.norm(nrm, axis=-1, keepdims=True)
    denom = {"sqrt": np.sqrt(length), "unit": length}[scaling]
    safe = np.where(length > 0.0, denom, 1.0)
    return np.where(length > 0.0, nrm / safe, 0.0)


def _face_normal(X, C, step):
    return X + step  # (1): every node along its assigned face normal


def _apex(X, C, step):
    out = X.copy()
    out[:, -1] += step[:, -1]  # (2): only the apex
    return out


def _centroid(X, C, step):
    return C + step  # (3): every node to its face centroid, plus the normal


def _apex_centroid(X, C, step):
    out = C.copy()  # (4): base nodes to their face centroids (no normal) ...
    out[:, -1] = C[:, -1] + step[:, -1]  # ... the apex to the base centroid plus the normal
    return out


def _apex_centroid_fixed_base(X, C, step):
    out = X.copy()  # (5): the base stays
    out[:, -1] = C[:, -1] + step[:, -1]
    return out


#: The paper's transformations (1)-(5), by the method table's names.
PAPER_TRANSFORMS = {
    "face-normal": _face_normal,
    "apex": _apex,
    "centroid": _centroid,
    "apex-centroid": _apex_centroid,
    "apex-centroid-fixed-base": _apex_centroid_fixed_base,
}


def transform(X, method: str, sigma: float = 0.1, orientation="consistent", scaling="sqrt"):
    """One step of ``method``: a paper transformation (eq. (1)–(5), docs/spec.md §1.3) or
    ``"decomposition"`` (§1.4, which ignores ``orientation`` and ``scaling``)."""
    if method == "decomposition":
        return decomposition_transform(X, sigma)
    if method not in PAPER_TRANSFORMS:
        raise ValueError(f"unknown method {method!r}")
    X = _f64(X)
    step = sigma * scaled(normals(X, orientation), scaling)
    return PAPER_TRANSFORMS[method](X, face_centroids(X), step)


def decompose(X, centers=None) -> np.ndarray:
    """BDAMe tets ``(b_i, b_{i+1}, c, a)``, shape ``(N, n, 4, 3)`` (docs/spec.md §2.1).

    ``c`` = base vertex centroid when ``centers`` is None, else ``centers`` ``(N, 3)``.
    A tetrahedron (n = 3) is its own decomposition: ``(N, 1, 4, 3)``, centers ignored
    (``elements.pyramids.bdame_tets``).
    """
    b, b1, _, a = _parts(X)
    if b.shape[1] == 3:
        return _f64(X)[:, None].copy()
    c = b.mean(axis=1) if centers is None else _f64(centers).reshape(-1, 3)
    c = np.broadcast_to(c[:, None], b.shape)
    return np.stack([b, b1, c, np.broadcast_to(a, b.shape)], axis=2)


def diagonal_centers(X) -> np.ndarray:
    """Least-squares point nearest to the long diagonals ``b_i b_{i+n/2}``, ``i < n/2`` (§2.1).

    Minimizes ``Σ_i |(I - d_i d_iᵀ)(x - b_i)|²`` (``d_i`` unit directions): solves
    ``(Σ P_i) x = Σ P_i b_i`` with the projectors ``P_i = I - d_i d_iᵀ``.
    """
    X = _f64(X)
    n = X.shape[1] - 1
    if n % 2:
        raise ValueError("diagonal centers need an even n")
    p, q = X[:, : n // 2], X[:, n // 2 : n]
    d = q - p
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    P = np.eye(3) - d[..., :, None] * d[..., None, :]  # (N, n/2, 3, 3)
    lhs = P.sum(axis=1)
    rhs = np.einsum("nkij,nkj->ni", P, p)
    return np.linalg.solve(lhs, rhs[..., None])[..., 0]


def _edge_matrix(T) -> np.ndarray:
    """``A = [p1-p0, p2-p0, p3-p0]`` with the edge vectors as columns, shape ``(M, 3, 3)``."""
    T = _f64(T)
    return np.swapaxes(T[:, 1:] - T[:, :1], 1, 2)


def tet_mean_ratio(T) -> np.ndarray:
    """``q = 3 det(S)^(2/3) / ||S||_F²``, ``S = A W⁻¹``; 0 when ``det A <= 0`` (docs/spec.md
    §2.3)."""
    S = _edge_matrix(T) @ W_INV
    det = np.linalg.det(S)
    frob2 = np.einsum("mij,mij->m", S, S)
    ok = det > 0.0
    q = 3.0 * np.cbrt(np.where(ok, det, 0.0)) ** 2 / np.where(ok, frob2, 1.0)
    return np.where(ok, q, 0.0)


def tet_energy(T) -> np.ndarray:
    """``max_v |h(v, T)| / R(T)`` per tet (docs/spec.md §2.2); 1 (the limit) when ``det A == 0``.

    Circumcentre ``C = p0 + x`` with ``2 (p_j - p0)·x = |p_j - p0|²`` (``np.linalg.solve``),
    ``R = |x|``; ``h(v)`` = distance from ``C`` to the plane of the facet opposite ``v``.
    """
    T = _f64(T)
    E = T[:, 1:] - T[:, :1]  # rows p_j - p0
    flat = np.linalg.det(E) == 0.0
    lhs = np.where(flat[:, None, None], np.eye(3), 2.0 * E)
    x = np.linalg.solve(lhs, np.einsum("mij,mij->mi", E, E)[..., None])[..., 0]
    C, R = T[:, 0] + x, np.linalg.norm(x, axis=-1)
    ratios = []
    for v in range(4):  # loop over the 4 vertices, vectorized over tets
        f0, f1, f2 = (T[:, j] for j in range(4) if j != v)
        m = np.cross(f1 - f0, f2 - f0)
        h = np.einsum("mi,mi->m", C - f0, m) / np.linalg.norm(m, axis=-1)
        ratios.append(np.abs(h))
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.max(ratios, axis=0) / R
    return np.where(flat, 1.0, e)


def _per_tet(fn, X, centers):
    tets = decompose(X, centers)
    N, n = tets.shape[:2]
    return fn(tets.reshape(N * n, 4, 3)).reshape(N, n)


def energy(X, centers=None) -> np.ndarray:
    """Element energy ``(1/n) Σ_i tet_energy(T_i)`` over the BDAMe tets (docs/spec.md §2.2)."""
    return _per_tet(tet_energy, X, centers).mean(axis=1)


def mean_ratio(X, centers=None) -> np.ndarray:
    """Element mean ratio ``(1/n) Σ_i q(T_i)`` over the BDAMe tets (docs/spec.md §2.3)."""
    return _per_tet(tet_mean_ratio, X, centers).mean(axis=1)


def _tet_dets(T) -> np.ndarray:
    return np.linalg.det(_edge_matrix(T))


def volume(X) -> np.ndarray:
    """Signed volume ``Σ_i det[b_{i+1}-b_i, c-b_i, a-b_i] / 6``, ``c`` = base centroid (§1)."""
    b, b1, _, a = _parts(X)
    c = b.mean(axis=1, keepdims=True)
    M = np.stack([b1 - b, np.broadcast_to(c, b.shape) - b, a - b], axis=-2)  # rows
    return np.linalg.det(M).sum(axis=1) / 6.0


def valid(X, centers=None) -> np.ndarray:
    """True where every BDAMe tet has ``det > 0`` and, for square pyramids, the four base
    corners ``det[b_{i+1} - b_i, b_{i-1} - b_i, a - b_i] > 0`` too (docs/spec.md §4)."""
    ok = (_per_tet(_tet_dets, X, centers) > 0.0).all(axis=1)
    X = _f64(X)
    if X.shape[1] == 5:
        b, a = X[:, :4], X[:, 4:]
        edges = np.stack([np.roll(b, -1, axis=1) - b, np.roll(b, 1, axis=1) - b, a - b], axis=-1)
        ok &= (np.linalg.det(edges) > 0.0).all(axis=1)
    return ok


def _cv(lengths: np.ndarray) -> np.ndarray:
    return lengths.std(axis=1) / lengths.mean(axis=1)


def regularity(X) -> np.ndarray:
    """docs/spec.md §2.4 measures, shape ``(N, 6)``: CV of base edges, short diagonals, lateral
    edges,
    diagonal-ratio deviation, base planarity, apex offset (lengths / mean base edge)."""
    b, b1, b2, a = _parts(X)
    n = b.shape[1]
    edge = np.linalg.norm(b1 - b, axis=-1)
    diag = np.linalg.norm(b2 - b, axis=-1)
    lat = np.linalg.norm(a - b, axis=-1)
    L = edge.mean(axis=1)
    ratio = np.abs(diag.mean(axis=1) / L / (2.0 * np.cos(np.pi / n)) - 1.0)
    c = b.mean(axis=1, keepdims=True)
    _, _, vt = np.linalg.svd(b - c)  # plane normal: right singular vector of smallest s
    nrm = vt[:, -1]
    planarity = np.abs(np.einsum("nki,ni->nk", b - c, nrm)).max(axis=1) / L
    ac = a[:, 0] - c[:, 0]
    in_plane = ac - np.einsum("ni,ni->n", ac, nrm)[:, None] * nrm
    offset = np.linalg.norm(in_plane, axis=-1) / L
    return np.stack([_cv(edge), _cv(diag), _cv(lat), ratio, planarity, offset], axis=1)


def tet_getme(T, sigma: float) -> np.ndarray:
    """Classic tet GETMe: ``p_j + σ n_j/sqrt|n_j|``, ``n_j`` inward normal opposite ``p_j``."""
    p0, p1, p2, p3 = (T[..., j, :] for j in range(4))
    nrm = np.stack(
        [
            np.cross(p3 - p1, p2 - p1),
            np.cross(p2 - p0, p3 - p0),
            np.cross(p3 - p0, p1 - p0),
            np.cross(p1 - p0, p2 - p0),
        ],
        axis=-2,
    )
    return T + sigma * scaled(nrm, "sqrt")


def decomposition_transform(X, sigma: float) -> np.ndarray:
    """Decomposition GETMe (docs/spec.md §1.4): tet GETMe on each BDAMe tet, nodes = mean of
    images.

    Base node ``b_i`` is vertex 0 of tet ``i`` and vertex 1 of tet ``i-1``; the apex is
    vertex 3 of all ``n`` tets; the moved center (vertex 2) is discarded. For n = 3 this
    is the classic tetrahedral GETMe on the element itself.
    """
    moved = tet_getme(decompose(X), sigma)  # (N, n, 4, 3), (N, 1, 4, 3) for n = 3
    if _f64(X).shape[1] == 4:
        return moved[:, 0]
    base = 0.5 * (moved[:, :, 0] + np.roll(moved[:, :, 1], 1, axis=1))
    apex = moved[:, :, 3].mean(axis=1, keepdims=True)
    return np.concatenate([base, apex], axis=1)


def _centroid_and_size(X):
    b, b1, _, a = _parts(X)
    c = _f64(X).mean(axis=1, keepdims=True)
    edges = np.concatenate([b1 - b, a - b], axis=1)  # n base + n lateral edges
    return c, np.linalg.norm(edges, axis=-1).mean(axis=1)[:, None, None]


def normalize(X_new, X_old) -> np.ndarray:
    """docs/spec.md §3: move ``X_new`` to ``X_old``'s vertex centroid and mean edge length (2n
    edges)."""
    c_new, L_new = _centroid_and_size(X_new)
    c_old, L_old = _centroid_and_size(X_old)
    return c_old + (_f64(X_new) - c_new) * (L_old / L_new)


def smooth_step(X, method: str, sigma: float, normalize: bool = True, relaxation: float = 1.0):
    """One smoothing iteration (docs/spec.md §3): transform, optionally normalize, then relax.

    ``method`` is a paper method (consistent orientation, sqrt scaling) or
    ``"decomposition"``. Returns ``(1-ρ) X + ρ T``.
    """
    X = _f64(X)
    T = transform(X, method, sigma)
    if normalize:
        T = _normalize(T, X)
    return (1.0 - relaxation) * X + relaxation * T


_normalize = normalize
