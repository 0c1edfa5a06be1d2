"""Public quality measures of n-gonal pyramids and bipyramids: BDAMe energy, mean ratio,
regularity.

All functions take ``(N, k, 3)`` batches or one ``(k, 3)`` element and return one
value per element (a Python float for a single element): ``k = n + 1`` for
``family="pyramid"`` (default), ``k = n + 2`` for ``family="bipyramid"``
(docs/bipyramids.md).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from . import validation as v
from .families import family_keyword, family_tables
from .pyramids import Decomposition, diagonal_ratio, make_decomposition
from .results import Regularity

CENTERS = ("centroid", "diagonals")


def _scalar_or_array(out: np.ndarray, single: bool):
    return out[0].item() if single else out


def _centers(
    X: np.ndarray, center: Any, single: bool, family: str = "pyramid"
) -> tuple[int, np.ndarray]:
    """Kernel arguments ``(mode, centers)`` for the BDAMe center option (docs/spec.md §2.1)."""
    from ..kernels import decomposition as kp
    from ..kernels import quality as kq

    if isinstance(center, str):
        v.as_choice(center, "center", CENTERS)
        if center == "centroid":
            return kp.CENTER_CENTROID, kp.empty_centers(X.dtype)
        if family != "pyramid":
            raise ValueError(
                f'center="diagonals" is defined for pyramids only, not for family={family!r}; '
                'use center="centroid" (the default) or an array of centres'
            )
        n = family_tables(family, X.shape[1]).n
        if n % 2:
            raise ValueError(
                f'center="diagonals" needs an even number of base nodes (long diagonals '
                f'b_i b_(i+n/2)), got n = {n}; use center="centroid" or an array'
            )
        c = np.empty((X.shape[0], 3), dtype=X.dtype)
        kq.diagonal_centers(X, n, c)
        return kp.CENTER_GIVEN, c
    c = v.as_float_array(center, "center")
    expected = (3,) if single else (X.shape[0], 3)
    if c.shape != expected:
        raise ValueError(
            f'center must be "centroid", "diagonals" or an array of shape {expected}, '
            f"got shape {c.shape}"
        )
    v.check_finite(c.reshape(-1, 3), "center")
    return kp.CENTER_GIVEN, np.ascontiguousarray(c.reshape(-1, 3), dtype=X.dtype)


def reduce_measure(
    X: np.ndarray,
    mode: int,
    centers: np.ndarray,
    measure: str,
    family: str = "pyramid",
    decomposition: Decomposition | None = None,
) -> np.ndarray:
    """Per-element reduction of a tet measure over the BDAMe tets (kernel call), or over
    the tets of another ``decomposition`` of the same nodes."""
    from ..kernels import quality as kq

    d = family_tables(family, X.shape[1]).decomposition if decomposition is None else decomposition
    out = np.empty(X.shape[0], dtype=X.dtype)
    kq.REDUCERS[measure](X, d.virtual, d.virtual_sizes, d.tets, mode, centers, out)
    return out


def _tets_only(tets: np.ndarray) -> Decomposition:
    """The tets ``tets (T, 4)`` over real nodes as a decomposition without virtual nodes."""
    return make_decomposition(int(tets.max()) + 1 if len(tets) else 4, [], tets)


@functools.cache
def _corner_decomposition(family: str, nodes: int) -> Decomposition:
    """The family member's extra corner tets (``Family.corners``) as a decomposition."""
    return _tets_only(family_tables(family, nodes).corners)


#: A tet as the decomposition of itself (``tet_mean_ratio``'s table).
ONE_TET = _tets_only(np.array([[0, 1, 2, 3]]))


def _per_element(measure: str, H: Any, center: Any, family: str):
    X, single = v.as_elements(H, family=family)
    mode, centers = _centers(X, center, single, family)
    return X, single, reduce_measure(X, mode, centers, measure, family)


@family_keyword
def energy(H: Any, center: Any = "centroid", *, family: str = "pyramid"):
    """BDAMe energy ``f(H) = (1/m) Σ_i max_v |h(v, T_i)| / R(T_i)`` (paper Theorem 2.1).

    ``T_i`` are the ``m`` BDAMe tets: ``(b_i, b_{i+1}, c, a)`` of a pyramid (``m = n``;
    the tetrahedron is its own tet), and of a bipyramid also ``(b_{i+1}, b_i, c, a')``
    (``m = 2n``). ``h`` is the distance from the circumcenter of ``T_i`` to the plane of
    the facet opposite ``v`` and ``R`` its circumradius (docs/spec.md §2.2).
    Dimensionless; 1/3 for every tet of a regular tetrahedron. A degenerate tet
    (zero volume, infinite circumradius) contributes its limit value 1, so results
    lie in ``[0, 1]``.

    Parameters
    ----------
    H : array ``(N, k, 3)`` or ``(k, 3)``, float32 or float64
        ``k = n + 1`` (pyramids) or ``n + 2`` (bipyramids).
    center : ``"centroid"`` (base vertex centroid, default), ``"diagonals"``
        (least-squares intersection of the long base diagonals; pyramids with even n
        only) or an array ``(N, 3)`` (``(3,)`` for one element).
    family : ``"pyramid"`` (default) or ``"bipyramid"``.

    Returns
    -------
    ``(N,)`` array of ``H``'s dtype, or a float for one element.

    Raises
    ------
    TypeError
        ``H`` is an integer, bool, complex or object array (or not numbers at all).
    ValueError
        ``H`` has the wrong shape or a NaN/infinite coordinate; ``center`` or ``family`` is
        not one of the choices (or ``"diagonals"`` with odd n or a bipyramid).

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid, regular_tetrahedron
    >>> round(hs.energy(regular_tetrahedron()), 6)
    0.333333
    >>> H = regular_pyramid(6)  # hexagonal pyramid: circumradius 1, height 1
    >>> round(hs.energy(H), 6)
    0.654654
    >>> hs.energy(np.stack([H, H])).shape  # a batch: one value per element
    (2,)
    """
    _, single, out = _per_element("ENERGY", H, center, family)
    return _scalar_or_array(out, single)


@family_keyword
def mean_ratio(H: Any, center: Any = "centroid", *, family: str = "pyramid"):
    """Element mean ratio ``q(H) = (1/m) Σ_i q(T_i)`` over the ``m`` BDAMe tets (paper §4.3).

    ``q(T) = 3 det(S)^(2/3) / ||S||_F²`` with ``S = A W^{-1}`` (the standard mean
    ratio; the paper prints ``||S||_F`` unsquared, docs/spec.md §2.3). Dimensionless in
    ``[0, 1]``. A tet with ``det <= 0`` contributes 0: check :func:`valid`
    separately. Regular hexagonal pyramid (circumradius 1, height 1): 0.8585;
    regular octahedron (``family="bipyramid"``): ``(4/3) 2^(-2/3) = 0.8399``.

    Parameters
    ----------
    H, center, family
        As in :func:`energy`.

    Returns
    -------
    ``(N,)`` array of ``H``'s dtype, or a float for one element.

    Raises
    ------
    TypeError, ValueError
        Bad ``H``, ``center`` or ``family``, as in :func:`energy`.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_bipyramid, regular_pyramid
    >>> round(hs.mean_ratio(regular_pyramid(6)), 4)
    0.8585
    >>> round(hs.mean_ratio(regular_bipyramid(4), family="bipyramid"), 4)  # octahedron
    0.8399
    """
    _, single, out = _per_element("MEAN_RATIO", H, center, family)
    return _scalar_or_array(out, single)


@family_keyword
def valid(H: Any, center: Any = "centroid", *, family: str = "pyramid"):
    """True where the element is valid (bool per element; docs/spec.md §4).

    Valid: every BDAMe tet has positive volume and, for square pyramids (n = 4), so do
    the four base corners ``(b_i, b_{i+1}, b_{i-1}, a)`` (VTK/Verdict's corners; the
    same definition as the mesh's cells of type ``pyramid``). Bipyramids: the ``2n``
    BDAMe tets only.

    Parameters
    ----------
    H, center, family
        As in :func:`energy`.

    Returns
    -------
    ``(N,)`` bool array, or a bool for one element.

    Raises
    ------
    TypeError, ValueError
        Bad ``H``, ``center`` or ``family``, as in :func:`energy`.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> H = regular_pyramid(6)
    >>> F = H.copy()
    >>> F[-1, 2] = -1.0  # apex below the base: inverted
    >>> hs.valid(H), hs.valid(F)
    (True, False)
    >>> hs.valid(np.stack([H, F]))
    array([ True, False])
    """
    X, single = v.as_elements(H, family=family)
    mode, centers = _centers(X, center, single, family)
    ok = valid_array(X, mode, centers, family)
    return bool(ok[0]) if single else ok


def valid_array(
    X: np.ndarray, mode: int = 0, centers: np.ndarray | None = None, family: str = "pyramid"
) -> np.ndarray:
    """:func:`valid` of a validated ``(N, k, 3)`` batch, ``(N,)`` bool."""
    centers = np.zeros((0, 3), X.dtype) if centers is None else centers
    ok = reduce_measure(X, mode, centers, "MIN_VOLUME6", family) > 0.0
    corners = family_tables(family, X.shape[1]).corners
    if len(corners):
        corner_tets = _corner_decomposition(family, X.shape[1])
        ok &= reduce_measure(X, 0, centers, "MIN_VOLUME6", decomposition=corner_tets) > 0
    return ok


@family_keyword
def volume(H: Any, *, family: str = "pyramid"):
    """Signed volume: the sum of the BDAMe tet volumes, ``c`` = base centroid (length³).

    Pyramid: ``Σ_i det[b_{i+1}-b_i, c-b_i, a-b_i] / 6``; a bipyramid adds the bottom
    tets ``Σ_i det[b_i-b_{i+1}, c-b_{i+1}, a'-b_{i+1}] / 6``. Positive for a positively
    oriented element (docs/spec.md §1, docs/bipyramids.md). Regular octahedron of
    circumradius R: ``4 R³ / 3``.

    Parameters
    ----------
    H, family
        As in :func:`energy`.

    Returns
    -------
    ``(N,)`` array of ``H``'s dtype, or a float for one element (length³).

    Raises
    ------
    TypeError, ValueError
        Bad ``H`` or ``family``, as in :func:`energy`.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_bipyramid, regular_pyramid
    >>> round(hs.volume(regular_pyramid(6)), 6)  # (3√3/2) / 3
    0.866025
    >>> round(hs.volume(regular_bipyramid(4), family="bipyramid"), 6)  # 4/3
    1.333333
    """
    X, single = v.as_elements(H, family=family)
    out = reduce_measure(X, 0, np.zeros((0, 3), X.dtype), "VOLUME", family)
    return _scalar_or_array(out, single)


@family_keyword
def decompose(H: Any, center: Any = "centroid", *, family: str = "pyramid") -> np.ndarray:
    """BDAMe tetrahedra as coordinates: shape ``(N, m, 4, 3)``, ``(m, 4, 3)`` for one.

    Pyramids: ``m = n`` tets ``(b_i, b_{i+1}, c, a)``; a tetrahedron (n = 3) is its own
    decomposition, ``m = 1``. Bipyramids: ``m = 2n``, the top tets
    ``(b_i, b_{i+1}, c, a)`` (rows ``0 .. n-1``) then the bottom tets
    ``(b_{i+1}, b_i, c, a')`` (rows ``n .. 2n-1``).

    Parameters
    ----------
    H, center, family
        As in :func:`energy`.

    Returns
    -------
    array ``(N, m, 4, 3)`` (``(m, 4, 3)`` for one element) of ``H``'s dtype.

    Raises
    ------
    TypeError, ValueError
        Bad ``H``, ``center`` or ``family``, as in :func:`energy`.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid, regular_tetrahedron
    >>> hs.decompose(regular_pyramid(6)).shape
    (6, 4, 3)
    >>> hs.decompose(regular_tetrahedron()).shape  # a tet is its own decomposition
    (1, 4, 3)
    """
    X, single = v.as_elements(H, family=family)
    mode, centers = _centers(X, center, single, family)
    from ..kernels import quality as kq

    d = family_tables(family, X.shape[1]).decomposition
    out = np.empty((X.shape[0], d.tets.shape[0], 4, 3), dtype=X.dtype)
    kq.decompose(X, d.virtual, d.virtual_sizes, d.tets, mode, centers, out)
    return out[0] if single else out


def tet_mean_ratio(T: Any):
    """Mean ratio of tetrahedra ``T`` of shape ``(M, 4, 3)`` or ``(4, 3)`` (docs/spec.md §2.3).

    1 for the regular tet, 0 when ``det[p1-p0, p2-p0, p3-p0] <= 0`` (inverted or flat).
    Equals VTK/Verdict's tetrahedron ``shape`` metric for positive tets.

    Parameters
    ----------
    T : array ``(M, 4, 3)`` or ``(4, 3)``, float32 or float64
        Tetrahedra ``(p0, p1, p2, p3)``.

    Returns
    -------
    ``(M,)`` array of ``T``'s dtype, or a float for one tet.

    Raises
    ------
    TypeError
        ``T`` is not a float32/float64 array (or nested lists of numbers).
    ValueError
        ``T`` has another shape, or a NaN/infinite coordinate.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid, regular_tetrahedron
    >>> round(hs.tet_mean_ratio(regular_tetrahedron()), 6)
    1.0
    >>> H = regular_pyramid(6)  # the element mean ratio is the mean over its BDAMe tets
    >>> bool(np.isclose(hs.tet_mean_ratio(hs.decompose(H)).mean(), hs.mean_ratio(H)))
    True
    """
    X = v.as_float_array(T, "T")
    if X.ndim not in (2, 3) or X.shape[-2:] != (4, 3):
        raise ValueError(f"T must have shape (M, 4, 3) or (4, 3), got shape {X.shape}")
    single = X.ndim == 2
    X = np.ascontiguousarray(X.reshape(-1, 4, 3))
    v.check_finite(X, "T")
    out = reduce_measure(X, 0, np.zeros((0, 3), X.dtype), "MEAN_RATIO", decomposition=ONE_TET)
    return _scalar_or_array(out, single)


def regularity_array(X: np.ndarray, family: str = "pyramid") -> np.ndarray:
    """The six §2.4 measures of a validated ``(N, k, 3)`` batch, ``(N, 6)`` float64."""
    from ..kernels import quality as kq

    n = family_tables(family, X.shape[1]).n
    out = np.empty((X.shape[0], 6), dtype=np.float64)
    kq.regularity(X, n, diagonal_ratio(n), out)
    return out


@family_keyword
def regularity(H: Any, *, family: str = "pyramid") -> Regularity:
    """Per-element regularity measures of docs/spec.md §2.4 (paper §5: regular base, equal lateral
    edges).

    Returns a :class:`Regularity` of ``(N,)`` float64 arrays (floats for one
    element). Equal edges alone are not enough: the measures also check equal
    short diagonals, their ratio to the edges, base planarity and the apex position.
    For bipyramids (``family="bipyramid"``) the lateral-edge CV is over the ``2n``
    lateral edges of both apexes (so, with both apexes on the axis, equal heights) and
    the apex offset is the larger of the two apexes' (docs/bipyramids.md).

    Parameters
    ----------
    H, family
        As in :func:`energy`.

    Returns
    -------
    Regularity
        Six ``(N,)`` float64 arrays, or six floats for one element.

    Raises
    ------
    TypeError, ValueError
        Bad ``H`` or ``family``, as in :func:`energy`.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> H = regular_pyramid(6)
    >>> bool(hs.regularity(H).largest() < 1e-12)
    True
    >>> H[0, 0] += 0.1  # move one base node outward
    >>> r = hs.regularity(H)
    >>> round(r.base_edge_cv, 4), r.planarity
    (0.0248, 0.0)
    """
    X, single = v.as_elements(H, family=family)
    r = regularity_array(X, family)
    cols = [r[0, j].item() if single else r[:, j] for j in range(6)]
    return Regularity(*cols)


@family_keyword
def is_regular(H: Any, tol: float = 1e-6, *, family: str = "pyramid"):
    """True where all regularity measures are ``< tol`` and the element is positively oriented.

    Parameters
    ----------
    H
        As in :func:`energy`.
    tol : float >= 0
        Bound on each of the six :func:`regularity` measures (dimensionless).
    family
        As in :func:`energy`.

    Returns
    -------
    ``(N,)`` bool array, or a bool for one element.

    Raises
    ------
    TypeError, ValueError
        Bad ``H`` or ``family`` (as in :func:`energy`), or ``tol`` negative or not a number.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> H = regular_pyramid(6)
    >>> D = H.copy()
    >>> D[0, 0] += 0.1
    >>> hs.is_regular(np.stack([H, D]))
    array([ True, False])
    >>> hs.is_regular(D, tol=0.1)
    True
    """
    tol = v.as_nonnegative(tol, "tol")
    X, single = v.as_elements(H, family=family)
    ok = (regularity_array(X, family).max(axis=1) < tol) & (volume(X, family=family) > 0.0)
    return bool(ok[0]) if single else ok
