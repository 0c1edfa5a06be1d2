"""Element-level untangling: tangled elements are moved toward their best-fit regular element.

docs/spec.md §3.1. A single element has no neighbours, so any valid placement of its
nodes is acceptable; the one chosen is the smallest step toward the regular element
that fits it best (rotation and translation, its own size), so that the element keeps
as much of its input as it can. GETMe alone cannot untangle every element: a base that
winds twice around the apex axis (the paper's E1 and E4 become such a doubled
triangle) has positive BDAMe tets and is a fixed point of decomposition GETMe
(q = 0.688, docs/decisions.md), so tangled means more than "a BDAMe tet is not
positive". NumPy only (the work is once per tangled element, not per iteration).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .families import family_tables
from .pyramids import regular_bipyramid, regular_pyramid
from .quality import valid_array

#: Bisection steps for the smallest untangling blend ``t`` (to ``2**-STEPS``).
STEPS = 10
#: How far an element that ends ``smooth`` tangled (the winding-2 star) is moved toward
#: its regular element before it is iterated once more: every n = 7 star of a 20 000
#: element random set converged after 0.7, 0.8, 0.9 or 0.95; none after the smallest
#: untangling blend, which leads back to the star (docs/decisions.md).
RESTART_BLEND = 0.75


@cache
def regular_template(family: str, nodes: int) -> np.ndarray:
    """The regular element of the family, centred at its vertex centroid, unit RMS radius.

    Pyramids: height = circumradius (``regular_pyramid``); bipyramids: both apexes at
    ±circumradius. Shape ``(nodes, 3)`` float64, read-only.
    """
    n = family_tables(family, nodes).n
    T = regular_pyramid(n) if family == "pyramid" else regular_bipyramid(n)
    T = T - T.mean(axis=0)
    T /= np.sqrt((T**2).sum(axis=1).mean())
    T.setflags(write=False)
    return T


def base_winding(X: np.ndarray, family: str = "pyramid") -> np.ndarray:
    """How often the base polygon turns around the element's axis, ``(N,)`` int64.

    Axis: from the base centroid ``c`` to the apex (bipyramids: bottom to top apex).
    The signed angles between consecutive projected base nodes ``b_i - c`` are summed
    and divided by 2π; 1 for a positively oriented convex element, 2 for a base that
    goes round twice, 0 when the axis or a projected node vanishes or the element is
    not finite. Triangular
    pyramids (tetrahedra) are 1 when positive and -1 when inverted.
    """
    n = family_tables(family, X.shape[1]).n
    base = X[:, :n].astype(np.float64)
    c = base.mean(axis=1, keepdims=True)
    top = X[:, n].astype(np.float64)
    axis = top - (c[:, 0] if family == "pyramid" else X[:, n + 1])
    length = np.linalg.norm(axis, axis=1, keepdims=True)
    u = np.divide(axis, length, out=np.zeros_like(axis), where=length > 0)
    p = base - c
    p -= np.einsum("nkj,nj->nk", p, u)[:, :, None] * u[:, None, :]
    q = np.roll(p, -1, axis=1)
    turn = np.arctan2(np.einsum("nkj,nj->nk", np.cross(p, q), u), np.einsum("nkj,nkj->nk", p, q))
    total = turn.sum(axis=1) / (2.0 * np.pi)
    degenerate = (length[:, 0] == 0) | ~np.all(np.einsum("nkj,nkj->nk", p, p) > 0, axis=1)
    degenerate |= ~np.isfinite(total)  # an element that overflowed (normalize=False)
    winding = np.rint(np.where(degenerate, 0.0, total)).astype(np.int64)
    return winding


def tangled_array(X: np.ndarray, family: str = "pyramid") -> np.ndarray:
    """True where an element is tangled, ``(N,)`` bool: invalid (a BDAMe tet or, for square
    pyramids, a base corner not positive) or a base winding other than 1."""
    return ~valid_array(X, family=family) | (base_winding(X, family) != 1)


def regular_fit(X: np.ndarray, family: str = "pyramid") -> np.ndarray:
    """The regular element nearest each element, ``(N, k, 3)`` in ``X``'s dtype.

    The family's template (:func:`regular_template`) turned by the proper rotation that
    fits it best to the element in least squares (Kabsch: the SVD of the 3 × 3
    cross-covariance, the last axis flipped when its determinant is negative, so that the
    result is never mirrored), scaled to the element's RMS distance from its vertex
    centroid and placed at that centroid.
    """
    T = regular_template(family, X.shape[1])
    Y = X.astype(np.float64)
    centroid = Y.mean(axis=1, keepdims=True)
    Y0 = Y - centroid
    u, _, vt = np.linalg.svd(np.einsum("ki,nkj->nij", T, Y0))
    d = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= np.where(d == 0, 1.0, d)[:, None]
    R = u @ vt  # T @ R fits Y0 (row vectors)
    radius = np.sqrt((Y0**2).sum(axis=2).mean(axis=1))
    fit = np.einsum("ki,nij->nkj", T, R) * radius[:, None, None] + centroid
    return fit.astype(X.dtype)


def untangle_elements(
    X: np.ndarray, family: str = "pyramid", tangled: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Untangle the tangled elements of ``X`` (``(N, k, 3)``) in place.

    Each tangled element becomes ``(1 - t) H + t R(H)`` (``R``: :func:`regular_fit`) with
    the smallest ``t`` in (0, 1] for which it is no longer tangled, found by bisection to
    ``2**-STEPS`` (``t = 1`` is ``R(H)``, untangled by construction).

    Returns ``blend (N,)`` float64 (``t``; 0 where untouched) and ``degenerate (N,)``
    bool: elements whose nodes all coincide, which have no shape to fit and are left
    as they are. ``tangled``: :func:`tangled_array` of ``X`` when the caller has it.
    """
    blend = np.zeros(len(X))
    idx = np.flatnonzero(tangled_array(X, family) if tangled is None else tangled)
    Y = X[idx]
    spread = np.ptp(Y, axis=1).max(axis=1, initial=0.0)
    degenerate = np.zeros(len(X), dtype=bool)
    degenerate[idx[spread == 0]] = True
    idx, Y = idx[spread > 0], Y[spread > 0]
    R = regular_fit(Y, family)
    lo, hi = np.zeros(len(idx)), np.ones(len(idx))
    for _ in range(STEPS):
        mid = 0.5 * (lo + hi)
        ok = ~tangled_array(_blend(Y, R, mid), family)
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    X[idx] = _blend(Y, R, hi)
    blend[idx] = hi
    return blend, degenerate


def _blend(Y: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(1 - t) Y + t R`` per element, exactly ``R`` where ``t == 1``."""
    tt = t.astype(Y.dtype)[:, None, None]
    return np.where(tt == 1, R, Y + tt * (R - Y))


def restart_elements(X: np.ndarray, family: str = "pyramid") -> np.ndarray:
    """``X`` moved :data:`RESTART_BLEND` of the way to :func:`regular_fit`, ``(N, k, 3)``."""
    return _blend(X, regular_fit(X, family), np.full(len(X), RESTART_BLEND))
