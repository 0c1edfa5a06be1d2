"""Plain-NumPy reference implementation of the polygon mathematics (issue 28; the oracle).

Polygons (triangles, quads, general n-gons) as smoothable cells: the polygon mean ratio and
the generalized polygon transformation of the GETMe book (D. Vartziotis, J. Wipper, *The
GETMe Mesh Smoothing Framework*, CRC Press 2019, doi:10.1201/9780429399626), written from the
book's published equations as docs/spec.md §4.12 states them. Equation numbers are the
book's; they were checked against the comments of the authors' reference implementation
(github.com/twt-gmbh/getme, ``Cpp/Mathematics``, ``Cpp/Smoothing``), which was read, not
copied. Independent of :mod:`hepsmooth.kernels`; everything float64, vectorised over many
polygons with the same number of nodes; clarity over speed.

Conventions
-----------
``X`` has shape ``(M, n, 3)`` (``M`` polygons of ``n >= 3`` nodes ``x_0..x_{n-1}``, listed
counter-clockwise about the polygon's normal) with ``normals`` ``(M, 3)`` (normalised here, so
they need not be unit), or ``(M, n, 2)``: planar polygons, normal ``+z``, ``normals`` not
needed. Node indices are taken mod ``n``. Lengths are in the units of ``X``; angles in
radians. The 2-D and 3-D paths are separate formulations (2-D cross product and the rotation
``(dx, dy) -> (dy, -dx)`` there; ``n·(u × v)`` and ``d × n`` in 3-D), so they check each other.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "corner_dets",
    "corner_terms",
    "default_parameters",
    "eigenvalues",
    "harmonic_mean_ratio",
    "is_regularizing",
    "mean_ratio",
    "newell_normals",
    "random_polygons",
    "reference_corner",
    "regular_polygons",
    "transform",
    "transformation_coefficients",
]

#: The parameter sets of the authors' implementation (``PolygonTransformationSet``):
#: ``"generic"`` is lambda = 1/2, theta = pi/n for every n; ``"book-examples"`` (the book's
#: examples chapter) is the same but theta = pi/4 for triangles and pi/6 for quads.
PARAMETER_SETS = ("generic", "book-examples")


def _polygons(X, normals):
    """``(X float64, unit normals or None)``; ``None`` marks the planar 2-D path."""
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 3 or X.shape[-1] not in (2, 3):
        raise ValueError(f"X must have shape (M, n, 2) or (M, n, 3), not {X.shape}")
    if X.shape[1] < 3:
        raise ValueError(f"a polygon needs n >= 3 nodes, not {X.shape[1]}")
    if X.shape[-1] == 2:
        if normals is not None:
            raise ValueError("planar (M, n, 2) polygons have the normal +z; pass normals=None")
        return X, None
    if normals is None:
        raise ValueError("3-D polygons (M, n, 3) need their normals (M, 3)")
    N = np.broadcast_to(np.asarray(normals, dtype=np.float64), (X.shape[0], 3))
    length = np.linalg.norm(N, axis=-1, keepdims=True)
    if not np.all(length > 0.0):
        raise ValueError("every normal must be nonzero")
    return X, N / length


def _corners(X):
    """``u = x_{k+1} - x_k`` and ``v = x_{k-1} - x_k`` at every corner ``k``, ``(M, n, d)``."""
    return np.roll(X, -1, axis=1) - X, np.roll(X, 1, axis=1) - X


def reference_corner(n: int) -> tuple[float, float]:
    """``(a, b) = (cos(2π/n) - 1, sin(2π/n))`` of the regular n-gon's corner (book eq. 2.6).

    The corner ``(x_{k-1}, x_k, x_{k+1})`` of the regular n-gon of circumradius 1 centred at
    the origin with ``x_k = (1, 0)`` has ``W = [x_{k+1} - x_k, x_{k-1} - x_k] = [[a, a], [b,
    -b]]``; ``a < 0 < b`` for every ``n >= 3``.
    """
    if n < 3:
        raise ValueError(f"a polygon needs n >= 3 nodes, not {n}")
    angle = 2.0 * np.pi / n
    return float(np.cos(angle) - 1.0), float(np.sin(angle))


def corner_dets(X, normals=None) -> np.ndarray:
    """Corner determinants ``det_k = n·(u_k × v_k)``, shape ``(M, n)`` (units of ``X``²).

    ``u_k = x_{k+1} - x_k``, ``v_k = x_{k-1} - x_k``; in the plane the 2-D cross product
    ``u_x v_y - u_y v_x``. Positive at a convex corner of a counter-clockwise polygon; twice
    the area of the corner triangle ``(x_{k-1}, x_k, x_{k+1})`` projected along ``n``.

    Parameters
    ----------
    X : array_like, shape (M, n, 3) or (M, n, 2)
    normals : array_like, shape (M, 3) or (3,), or None for 2-D ``X``
    """
    X, N = _polygons(X, normals)
    u, v = _corners(X)
    if N is None:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return np.einsum("mkc,mc->mk", np.cross(u, v), N)


def corner_terms(X, normals=None) -> np.ndarray:
    """The summands ``t_k = det(S_k) / trace(S_kᵀ S_k)`` of book eq. 2.6, shape ``(M, n)``.

    ``S_k = D_k W⁻¹`` with ``D_k = [u_k, v_k]`` (2×2 in the plane, 3×2 in 3-D) and ``W`` of
    :func:`reference_corner`, which works out to

    * ``det(S_k) = det_k / (2 |a| b)`` (``det W = -2ab = 2|a|b``, so ``det_k`` of
      :func:`corner_dets` takes the place of the planar determinant; with ``n`` the polygon's
      own plane normal this is the planar formula in the polygon's plane),
    * ``trace(S_kᵀ S_k) = |u_k - v_k|² / (4b²) + |u_k + v_k|² / (4a²)`` (the Frobenius norm of
      ``S_k``; in 3-D the vectors' components along ``n`` count too).

    ``t_k = 1/2`` at every corner of a regular n-gon (``S_k`` a similarity), ``|t_k| <= 1/2``
    always, with the sign of ``det_k``. Where ``u_k = v_k = 0`` (a corner collapsed to a
    point) ``t_k = 0``. Dimensionless.
    """
    X, N = _polygons(X, normals)
    n = X.shape[1]
    a, b = reference_corner(n)
    u, v = _corners(X)
    det_s = corner_dets(X, N) / (2.0 * abs(a) * b)
    trace = np.sum((u - v) ** 2, axis=-1) / (4.0 * b * b) + np.sum((u + v) ** 2, axis=-1) / (
        4.0 * a * a
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        t = det_s / trace
    return np.where(trace > 0.0, t, 0.0)


def mean_ratio(X, normals=None) -> tuple[np.ndarray, np.ndarray]:
    """Polygon mean ratio ``q = (2/n) Σ_k t_k`` (book eq. 2.6) and validity, each ``(M,)``.

    Returns
    -------
    q : ndarray, shape (M,)
        The value of eq. 2.6 for every polygon, invalid ones included (no clamping; it is
        negative for a polygon listed clockwise about its normal, but may be positive for
        an invalid one, e.g. a quad with one reflex corner: read ``valid``). ``q = 1``
        exactly for a regular n-gon (up to rounding), ``0 < q <= 1`` for a valid polygon;
        dimensionless, invariant under scaling, rotation (with its normal) and
        translation. For triangles the three summands are equal and ``q = 4√3 A / (l_0² +
        l_1² + l_2²)`` (``A`` the area along ``n``). The authors' implementation reports
        ``-1`` for invalid polygons and clamps ``q`` to at most 1; this oracle does
        neither.
    valid : ndarray of bool, shape (M,)
        True iff every corner ``det_k > 0`` (:func:`corner_dets`). The authors' implementation
        rejects only ``det_k < 0`` (a corner with ``det_k = 0`` contributes 0); here a
        degenerate corner is invalid.
    """
    X, N = _polygons(X, normals)
    n = X.shape[1]
    q = 2.0 / n * corner_terms(X, N).sum(axis=1)
    return q, (corner_dets(X, N) > 0.0).all(axis=1)


def harmonic_mean_ratio(X, normals=None) -> tuple[np.ndarray, np.ndarray]:
    """The corners' harmonic mean ``q_h = n / Σ_k 1/(2 t_k)`` and validity, each ``(M,)``:
    the polygon quality the smoothing kernels use (docs/spec.md §4.12), 0 for an invalid
    polygon.

    ``1/q_h`` is the mean over the corners of Mesquite's inverse mean ratio ``1/(2 t_k)``.
    Unlike eq. 2.6's arithmetic mean (:func:`mean_ratio`) it falls to 0 with any corner, so
    a smoother cannot buy three good corners with a flat fourth. Equal to :func:`mean_ratio`
    for triangles (their three ``t_k`` are equal) and for regular polygons (1).
    """
    X, N = _polygons(X, normals)
    n = X.shape[1]
    t = corner_terms(X, N)
    valid = (corner_dets(X, N) > 0.0).all(axis=1)
    with np.errstate(divide="ignore"):
        inverse = np.where(valid[:, None], 1.0 / (2.0 * np.where(valid[:, None], t, 1.0)), 0.0)
    return np.where(valid, n / np.where(valid, inverse.sum(axis=1), 1.0), 0.0), valid


def default_parameters(n: int, parameter_set: str = "generic") -> tuple[float, float]:
    """The default transformation parameters ``(λ, θ)`` for n-gons (θ in radians).

    ``"generic"``: ``λ = 1/2``, ``θ = π/n``, the middle of the interval
    ``[π/(2n), 3π/(2n)]`` of θ for which λ = 1/2 regularises (book Lemma 5.7); the authors'
    per-n constructor. ``"book-examples"``: the same but ``θ = π/4`` for triangles and
    ``θ = π/6`` for quads (the book's examples chapter; the authors' GETMe smoother
    configurations default to this set).
    """
    if n < 3:
        raise ValueError(f"a polygon needs n >= 3 nodes, not {n}")
    if parameter_set not in PARAMETER_SETS:
        raise ValueError(f"unknown parameter set {parameter_set!r}; one of {PARAMETER_SETS}")
    if parameter_set == "book-examples" and n in (3, 4):
        return 0.5, {3: np.pi / 4.0, 4: np.pi / 6.0}[n]
    return 0.5, np.pi / n


def _parameters(n, lam, theta):
    if (lam is None) != (theta is None):
        raise ValueError("give both lam and theta, or neither (the defaults)")
    if lam is None:
        lam, theta = default_parameters(n)
    lam, theta = float(lam), float(theta)
    if not 0.0 < lam < 1.0:
        raise ValueError(f"lam must lie in (0, 1), not {lam}")
    if not 0.0 < theta < np.pi / 2.0:
        raise ValueError(f"theta must lie in (0, pi/2), not {theta}")
    return lam, theta


def transformation_coefficients(n: int, lam=None, theta=None) -> tuple[float, float, float]:
    """``(c1, c2, c3)`` of the real form of the transformation (book eq. 5.26, Lemma 5.12).

    ``c1 = (1 - λ) tan θ``, ``c2 = λ(1 - λ) - c1²``, ``c3 = 1 - 2 c2``; ``λ ∈ (0, 1)``,
    ``θ ∈ (0, π/2)``, both or neither given (neither: :func:`default_parameters` ``(n)``;
    ``n`` is used for nothing else). ``c3 + 2 c2 = 1``: the transformation is affine, it
    keeps the centroid.
    """
    lam, theta = _parameters(n, lam, theta)
    c1 = (1.0 - lam) * np.tan(theta)
    c2 = lam * (1.0 - lam) - c1 * c1
    return float(c1), float(c2), float(1.0 - 2.0 * c2)


def _perimeter(X):
    return np.linalg.norm(X - np.roll(X, 1, axis=1), axis=-1).sum(axis=1)


def transform(X, normals=None, lam=None, theta=None, relaxation: float = 1.0) -> np.ndarray:
    """One GETMe polygon step: transformation, edge-length scaling, relaxation.

    1. Generalized polygon transformation (book Def. 5.4, real form eq. 5.26)::

           x'_k = c1 R(x_{k+1} - x_{k-1}) + c2 (x_{k-1} + x_{k+1}) + c3 x_k

       with ``(c1, c2, c3)`` of :func:`transformation_coefficients` and ``R`` the rotation by
       -90° about the normal: ``R(dx, dy) = (dy, -dx)`` in the plane, ``R(d) = d × n`` in 3-D
       (the same map for ``n = +z``). It moves the nodes of a counter-clockwise polygon
       outwards, and equals the complex form of book Def. 5.1,
       ``z'_k = w(1 - w̄) z_{k-1} + (|w|² + |1 - w|²) z_k + w̄(1 - w) z_{k+1}`` with
       ``w = λ + i(1 - λ) tan θ``.
    2. Edge-length scaling (book Def. 5.5): ``x'_k <- c + s (x'_k - c)`` about the centroid
       ``c`` of the ``x_k`` (which step 1 keeps), ``s = P(x) / P(x')`` the ratio of the
       perimeters (equivalently of the mean edge lengths; 3-D lengths); ``s = 1`` where
       ``P(x') = 0``.
    3. Relaxation (book Def. 5.6): ``x''_k = (1 - ρ) x_k + ρ x'_k``, ``ρ = relaxation``.

    Parameters
    ----------
    X : array_like, shape (M, n, 3) or (M, n, 2)
    normals : array_like, shape (M, 3) or (3,), or None for 2-D ``X``
    lam, theta : float, optional
        Both or neither (neither: :func:`default_parameters` ``(n)``, the generic set).
    relaxation : float
        ``ρ``; 1 (the default) keeps the scaled transformed polygon.

    Returns
    -------
    ndarray, the shape of ``X``
        The new node positions, in the units of ``X``.
    """
    X, N = _polygons(X, normals)
    c1, c2, c3 = transformation_coefficients(X.shape[1], lam, theta)
    succ, pred = np.roll(X, -1, axis=1), np.roll(X, 1, axis=1)
    d = succ - pred
    if N is None:
        rotated = np.stack([d[..., 1], -d[..., 0]], axis=-1)
    else:
        rotated = np.cross(d, N[:, None, :])
    Y = c1 * rotated + c2 * (pred + succ) + c3 * X
    centroid = X.mean(axis=1, keepdims=True)
    new, old = _perimeter(Y), _perimeter(X)
    s = np.where(new > 0.0, old / np.where(new > 0.0, new, 1.0), 1.0)[:, None, None]
    Y = centroid + s * (Y - centroid)
    return (1.0 - relaxation) * X + relaxation * Y


def eigenvalues(n: int, lam=None, theta=None) -> np.ndarray:
    """The transformation's eigenvalues ``η_k = |1 - w̄ + r^k w̄|²``, ``k = 0..n-1`` (book
    eq. 5.11, Lemma 5.2), shape ``(n,)``.

    ``w = λ + i(1 - λ) tan θ``, ``r = exp(2πi/n)``. ``η_k`` belongs to the Fourier polygon
    ``z_j = r^{jk}``: ``k = 0`` the translation (``η_0 = 1``), ``k = 1`` the counter-clockwise
    regular n-gon, ``k = n-1`` the clockwise one. As a real ``2n × 2n`` map (eq. 5.26) each
    ``η_k`` is a double eigenvalue.
    """
    lam, theta = _parameters(n, lam, theta)
    w = complex(lam, (1.0 - lam) * np.tan(theta))
    r = np.exp(2j * np.pi * np.arange(n) / n)
    return np.abs(1.0 - np.conj(w) + r * np.conj(w)) ** 2


def is_regularizing(n: int, lam=None, theta=None) -> bool:
    """True iff ``η_1 >= η_k`` for every ``k`` (:func:`eigenvalues`): then iterating the
    transformation makes n-gons counter-clockwise regular (book Theorem 5.1; the authors'
    ``isCounterclockwiseRegularizingTransformation``). For ``λ = 1/2`` this is
    ``π/(2n) <= θ <= 3π/(2n)`` (book Lemma 5.7).

    The comparison includes ``η_0 = 1`` (the translation), which the edge-length scaling
    about the centroid discards: a pair failing only against ``η_0`` still regularises
    the scaled iteration (e.g. ``n = 4``, ``λ = 1/2``, ``θ = π/16``).
    """
    eta = eigenvalues(n, lam, theta)
    return bool(np.all(eta[1] >= eta))


# --- helpers for the tests -------------------------------------------------------------------


def regular_polygons(n: int, m: int = 1, radius=1.0, phase=0.0, dim: int = 2) -> np.ndarray:
    """``m`` counter-clockwise regular n-gons ``x_j = radius (cos(φ + 2πj/n), sin(...))``
    about the origin, shape ``(m, n, dim)`` (``dim = 3``: in the plane z = 0, normal +z);
    ``radius`` and ``phase`` broadcast against ``(m,)``."""
    angle = np.asarray(phase, dtype=np.float64).reshape(-1, 1) + 2.0 * np.pi * np.arange(n) / n
    angle = np.broadcast_to(angle, (m, n))
    rad = np.broadcast_to(np.asarray(radius, dtype=np.float64).reshape(-1, 1), (m, n))
    X = np.zeros((m, n, dim))
    X[..., 0], X[..., 1] = rad * np.cos(angle), rad * np.sin(angle)
    return X


def random_polygons(m: int, n: int, seed=0, noise: float = 0.3) -> np.ndarray:
    """``m`` random planar star-shaped n-gons ``(m, n, 2)``, counter-clockwise: sorted random
    angles (jittered regular ones, ``noise`` in units of the regular spacing) and random radii
    in ``[1 - noise, 1 + noise]``. Valid for small ``noise``; not always for large."""
    rng = np.random.default_rng(seed)
    step = 2.0 * np.pi / n
    angle = step * (np.arange(n) + noise * rng.uniform(-0.5, 0.5, (m, n)))
    angle = np.sort(angle, axis=1) + rng.uniform(0.0, 2.0 * np.pi, (m, 1))
    radius = 1.0 + noise * rng.uniform(-1.0, 1.0, (m, n))
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)


def newell_normals(X) -> np.ndarray:
    """Unit normals ``(M, 3)`` of the polygons ``X (M, n, 3)`` by Newell's method (twice the
    area vector ``Σ_k x_k × x_{k+1}``), oriented by the node order; zero where that vanishes."""
    X = np.asarray(X, dtype=np.float64)
    X = X - X.mean(axis=1, keepdims=True)  # the same vector, less rounding
    area = np.cross(X, np.roll(X, -1, axis=1)).sum(axis=1)
    length = np.linalg.norm(area, axis=-1, keepdims=True)
    return np.where(length > 0.0, area / np.where(length > 0.0, length, 1.0), 0.0)
