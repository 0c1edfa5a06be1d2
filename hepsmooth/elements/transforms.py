"""Public element transformations: the paper's (1)-(5) and decomposition GETMe.

The methods and their defaults come from the method table, :mod:`hepsmooth.methods`.

Arrays have shape ``(N, n+1, 3)`` (a batch of n-gonal pyramids: base nodes
``b_0 .. b_{n-1}`` in cyclic order, apex last) or ``(n+1, 3)`` for one element;
with ``family="bipyramid"`` ``(N, n+2, 3)`` / ``(n+2, 3)`` (base, top apex, bottom
apex; docs/bipyramids.md), which only decomposition GETMe transforms.
Coordinates are in any length unit; results are in the same unit.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from ..methods import DEFAULT_TRANSFORMATION, TRANSFORMATIONS
from ..methods import METHODS as TABLE
from . import validation as v
from .families import FAMILIES, family_keyword, family_tables
from .pyramids import ORIENTATIONS, face_table, normal_table

#: The transformations ``transform`` and ``smooth`` accept (the method table's).
METHODS = TRANSFORMATIONS
SCALINGS = ("sqrt", "unit")


def _result(out: np.ndarray, single: bool) -> np.ndarray:
    return out[0] if single else out


def pyramids_only(what: str, family: str) -> None:
    """Raise ``ValueError`` unless ``family`` is ``"pyramid"``: ``what`` is defined for pyramids
    only (the paper's transformations, their normals and face centroids)."""
    v.as_choice(family, "family", FAMILIES)
    if family != "pyramid":
        raise ValueError(
            f"{what} defined for n-gonal pyramids only, not for family={family!r}; bipyramids "
            'take method="decomposition" (the default)'
        )


def _output(out: Any, X: np.ndarray, single: bool) -> np.ndarray:
    """Validate ``out`` in the caller's shape; return it as an ``(N, n+1, 3)`` view."""
    user_shape = X.shape[1:] if single else X.shape
    res = v.as_out(out, user_shape, X.dtype)
    return res.reshape(X.shape)


@family_keyword
def normals(H: Any, orientation: str = "consistent", *, family: str = "pyramid") -> np.ndarray:
    """Face normal ``n_k`` assigned to each node (unscaled; paper §3.1, docs/spec.md §1.1).

    Parameters
    ----------
    H : array ``(N, n+1, 3)`` or ``(n+1, 3)``
    orientation : ``"consistent"`` (all normals point into a positively oriented
        convex element) or ``"paper"`` (the printed formulas; heptahedra only).
    family : ``"pyramid"`` only: the paper's normal assignment is defined for pyramids;
        ``"bipyramid"`` raises ``ValueError``.

    Returns
    -------
    array of the same shape and dtype as ``H``; row ``k`` is ``n_k`` in units of
    length². A degenerate face gives a zero vector.

    Raises
    ------
    TypeError
        ``H`` is not a float32/float64 array (or nested lists of numbers).
    ValueError
        ``H`` has the wrong shape or a NaN/infinite coordinate, ``orientation`` is not
        one of the choices, or ``family`` is not ``"pyramid"``.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> N = hs.normals(regular_pyramid(6))
    >>> N.shape
    (7, 3)
    >>> np.round(N[6], 6) + 0.0  # the apex's: the base normal, into the element
    array([0.      , 0.      , 0.866025])
    """
    pyramids_only("normals are", family)
    X, single = v.as_elements(H)
    orientation = v.as_choice(orientation, "orientation", ORIENTATIONS)
    from ..kernels import transforms as kt

    out = np.empty_like(X)
    kt.normals(X, normal_table(X.shape[1] - 1, orientation), out)
    return _result(out, single)


@family_keyword
def face_centroids(H: Any, *, family: str = "pyramid") -> np.ndarray:
    """Centroid ``c_k`` of the face assigned to node ``k`` (paper (3)), same shape as ``H``.

    ``c_k`` for ``k < n`` is the centroid of lateral face ``(b_{k+1}, b_{k+2}, a)``;
    ``c_n`` is the base vertex centroid. ``family``: ``"pyramid"`` only (the paper's face
    assignment); ``"bipyramid"`` raises ``ValueError``.

    Parameters
    ----------
    H : array ``(N, n+1, 3)`` or ``(n+1, 3)``, float32 or float64
    family : ``"pyramid"`` only.

    Returns
    -------
    array of the same shape and dtype as ``H``; row ``k`` is ``c_k``.

    Raises
    ------
    TypeError, ValueError
        Bad ``H`` or ``family``, as in :func:`normals`.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> C = hs.face_centroids(regular_pyramid(6))
    >>> np.round(C[6], 6) + 0.0  # the apex's face: the base, centroid at the origin
    array([0., 0., 0.])
    """
    pyramids_only("face centroids are", family)
    X, single = v.as_elements(H)
    from ..kernels import transforms as kt

    faces, sizes = face_table(X.shape[1] - 1)
    out = np.empty_like(X)
    kt.face_centroids(X, faces, sizes, out)
    return _result(out, single)


@family_keyword
def transform(
    H: Any,
    method: str = DEFAULT_TRANSFORMATION,
    sigma: float | None = None,
    orientation: str = "consistent",
    scaling: str = "sqrt",
    out: np.ndarray | None = None,
    *,
    family: str = "pyramid",
) -> np.ndarray:
    """Apply one step of a geometric element transformation to every element.

    Parameters
    ----------
    H : array ``(N, n+1, 3)`` or ``(n+1, 3)``, float32 or float64
        n-gonal pyramids (n = 6: heptahedra); ``(N, n+2, 3)`` / ``(n+2, 3)``
        bipyramids with ``family="bipyramid"``. Never modified unless ``out is H``.
    method : str
        ``"decomposition"`` (default; decomposition GETMe, docs/spec.md §1.4: the one that
        regularizes), or one of the paper's: ``"face-normal"`` (paper eq. 1),
        ``"apex"`` (2), ``"centroid"`` (3), ``"apex-centroid"`` (4),
        ``"apex-centroid-fixed-base"`` (5). See :data:`hepsmooth.methods.METHODS`.
    sigma : float >= 0, optional
        Scaling factor σ; default: the method's (2 for ``"decomposition"``, the
        paper's 0.1 for the others). Dimensionless with ``scaling="sqrt"``
        (``ν = n / sqrt|n|`` is a length, so the transformation is scale invariant);
        a length with ``scaling="unit"``.
    orientation : ``"consistent"`` or ``"paper"`` (docs/spec.md §1.1; ignored by
    ``"decomposition"``).
    scaling : ``"sqrt"`` (``ν = n/sqrt|n|``, printed formula, scale invariant)
        or ``"unit"`` (``ν = n/|n|``, what the paper used in Examples 8, 11, 12;
        ignored by ``"decomposition"``, which always uses ``"sqrt"``).
    out : array, optional
        Preallocated result of the same shape and dtype; may be ``H`` itself.
    family : ``"pyramid"`` (default) or ``"bipyramid"`` (docs/bipyramids.md; only
        ``method="decomposition"``: the paper's five are defined for pyramids only and
        raise ``ValueError``).

    Returns
    -------
    array of the same shape and dtype as ``H`` (``out`` itself when given).

    Raises
    ------
    TypeError
        ``H`` is not a float32/float64 array, ``sigma`` not a number, ``out`` not an array.
    ValueError
        ``H`` has the wrong shape or a NaN/infinite coordinate (``out`` is then left as it
        was if it is ``H``); ``method``, ``orientation``, ``scaling`` or ``family`` is not one
        of the choices, or a paper method is asked of bipyramids; ``sigma < 0``; ``out``
        has another shape or dtype.

    Notes
    -----
    A degenerate face (zero normal) contributes no displacement: its node stays
    at its origin (itself or the face centroid). Use :func:`hepsmooth.valid` to
    find such elements.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> H = regular_pyramid(6)
    >>> Y = hs.transform(H)  # one decomposition GETMe step; H is not modified
    >>> Y.shape, Y.dtype, hs.is_regular(Y)  # a regular element stays regular
    ((7, 3), dtype('float64'), True)
    >>> X = np.stack([H, H]).astype(np.float32)
    >>> hs.transform(X, "face-normal", out=X) is X  # in place, the paper's eq. (1)
    True
    """
    method = v.as_choice(method, "method", METHODS)
    check_method(method, family)
    X, single = v.as_elements(H, finite=False, family=family)  # the kernel checks finiteness
    sigma = v.as_nonnegative(TABLE[method].sigma if sigma is None else sigma, "sigma")
    orientation = v.as_choice(orientation, "orientation", ORIENTATIONS)
    scaling = v.as_choice(scaling, "scaling", SCALINGS)
    res = _output(out, X, single)
    apply_transform(X, method, sigma, orientation, scaling, res, family)
    return out if out is not None else _result(res, single)


def check_method(method: str, family: str) -> None:
    """Raise ``ValueError`` if ``method`` is one of the paper's and ``family`` not a pyramid."""
    if TABLE[method].is_paper:
        pyramids_only(
            f"the paper's transformation {method!r} ({TABLE[method].defined_in}) is", family
        )


def kernel_tables(
    method: str, nodes: int, orientation: str = "consistent", family: str = "pyramid"
) -> tuple:
    """The table arguments of ``method``'s kernel (:func:`transform_kernel`) for elements of
    ``nodes`` nodes of the family ``family``."""
    if not TABLE[method].is_paper:  # decomposition GETMe: orientation does not apply
        d = family_tables(family, nodes).decomposition
        return (d.virtual, d.virtual_sizes, d.tets, d.images)
    n = family_tables(family, nodes).n
    faces, sizes = face_table(n)
    return (normal_table(n, orientation), faces, sizes)


def apply_transform(
    X: np.ndarray,
    method: str,
    sigma: float,
    orientation: str,
    scaling: str,
    out: np.ndarray,
    family: str = "pyramid",
) -> None:
    """Kernel call for a validated ``(N, k, 3)`` batch; ``out`` may be ``X``.

    Raises ``ValueError`` if ``X`` has non-finite coordinates; ``out`` then holds
    its previous contents again if it was ``X``, and is undefined otherwise. ``out is X``
    (the same memory, element for element) runs the in-place kernel: no copy of the batch,
    a read-only finiteness pass first. Other overlaps copy the input.
    """
    tables = kernel_tables(method, X.shape[1], orientation, family)
    s, unit = X.dtype.type(sigma), scaling == "unit"
    if _same_memory(X, out):
        from ..kernels import transforms as kt

        if kt.count_all_nonfinite(X):  # before the kernel writes: X stays unchanged
            v.check_finite(X, "H")
        transform_kernel(method)(X, tables, s, unit, X)
        return
    source = X.copy() if np.shares_memory(X, out) else X  # kernels read X while writing out
    if transform_kernel(method)(source, tables, s, unit, out):
        if source is not X:
            np.copyto(out, source)
        v.check_finite(source, "H")


def _same_memory(a: np.ndarray, b: np.ndarray) -> bool:
    """``a`` and ``b`` are the same elements in the same memory (not merely overlapping)."""
    ai, bi = a.__array_interface__, b.__array_interface__
    return ai["data"][0] == bi["data"][0] and a.shape == b.shape and a.strides == b.strides


@functools.cache
def transform_kernel(method: str):
    """The batch kernel of a transformation: ``kernel(X, tables, sigma, unit, out)``, ``out``
    may be ``X`` (compiled on first call, then cached on disk)."""
    from ..kernels import transforms as kt

    return kt.make_transform(TABLE[method].node_rule, method)
