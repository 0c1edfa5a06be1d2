"""Public element transformations: the paper's (1)-(5) (and, in ``smoothing``, ``bdame``).

Arrays have shape ``(N, n+1, 3)`` (a batch of n-gonal pyramids: base nodes
``b_0 .. b_{n-1}`` in cyclic order, apex last) or ``(n+1, 3)`` for one element.
Coordinates are in any length unit; results are in the same unit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _validate as v
from .elements import ORIENTATIONS, face_table, normal_table, pyramid_decomposition

#: The paper's five transformations and their equation numbers (SPEC §1.3). Their
#: node rules (start at the node or its face centroid; add σ ν or not) are in
#: ``kernels.transforms.PAPER_FLAGS``.
PAPER_METHODS: dict[str, int] = {
    "getme": 1,
    "apex": 2,
    "centroid": 3,
    "apex-centroid": 4,
    "apex-centroid-fixed-base": 5,
}
METHODS = ("bdame", *PAPER_METHODS)
SCALINGS = ("sqrt", "unit")


def _result(out: np.ndarray, single: bool) -> np.ndarray:
    return out[0] if single else out


def _output(out: Any, X: np.ndarray, single: bool) -> np.ndarray:
    """Validate ``out`` in the caller's shape; return it as an ``(N, n+1, 3)`` view."""
    user_shape = X.shape[1:] if single else X.shape
    res = v.as_out(out, user_shape, X.dtype)
    return res.reshape(X.shape)


def normals(H: Any, orientation: str = "consistent") -> np.ndarray:
    """Face normal ``n_k`` assigned to each node (unscaled; paper §3.1, SPEC §1.1).

    Parameters
    ----------
    H : array ``(N, n+1, 3)`` or ``(n+1, 3)``
    orientation : ``"consistent"`` (all normals point into a positively oriented
        convex element) or ``"paper"`` (the printed formulas; heptahedra only).

    Returns
    -------
    array of the same shape and dtype as ``H``; row ``k`` is ``n_k`` in units of
    length². A degenerate face gives a zero vector.
    """
    X, single = v.as_elements(H)
    orientation = v.as_choice(orientation, "orientation", ORIENTATIONS)
    from .kernels import transforms as kt

    out = np.empty_like(X)
    kt.normals(X, normal_table(X.shape[1] - 1, orientation), out)
    return _result(out, single)


def face_centroids(H: Any) -> np.ndarray:
    """Centroid ``c_k`` of the face assigned to node ``k`` (paper (3)), same shape as ``H``.

    ``c_k`` for ``k < n`` is the centroid of lateral face ``(b_{k+1}, b_{k+2}, a)``;
    ``c_n`` is the base vertex centroid.
    """
    X, single = v.as_elements(H)
    from .kernels import transforms as kt

    faces, sizes = face_table(X.shape[1] - 1)
    out = np.empty_like(X)
    kt.face_centroids(X, faces, sizes, out)
    return _result(out, single)


def transform(
    H: Any,
    method: str = "getme",
    sigma: float = 0.1,
    orientation: str = "consistent",
    scaling: str = "sqrt",
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Apply one step of a geometric element transformation to every element.

    Parameters
    ----------
    H : array ``(N, n+1, 3)`` or ``(n+1, 3)``, float32 or float64
        n-gonal pyramids (n = 6: heptahedra). Never modified unless ``out is H``.
    method : str
        ``"getme"`` (paper eq. 1), ``"apex"`` (2), ``"centroid"`` (3),
        ``"apex-centroid"`` (4), ``"apex-centroid-fixed-base"`` (5), or
        ``"bdame"`` (decomposition GETMe, SPEC §1.4: the one that regularizes).
    sigma : float >= 0
        Scaling factor σ (paper default 0.1). Dimension: length^(1/2) with
        ``scaling="sqrt"``, so that the transformation is scale invariant.
    orientation : ``"consistent"`` or ``"paper"`` (SPEC §1.1; ignored by ``"bdame"``).
    scaling : ``"sqrt"`` (``ν = n/sqrt|n|``, printed formula, scale invariant)
        or ``"unit"`` (``ν = n/|n|``, what the paper used in Examples 8, 11, 12;
        ignored by ``"bdame"``, which always uses ``"sqrt"``).
    out : array, optional
        Preallocated result of the same shape and dtype; may be ``H`` itself.

    Returns
    -------
    array of the same shape and dtype as ``H``.

    Notes
    -----
    A degenerate face (zero normal) contributes no displacement: its node stays
    at its origin (itself or the face centroid). Use :func:`hepsmooth.valid` to
    find such elements.
    """
    method = v.as_choice(method, "method", METHODS)
    X, single = v.as_elements(H, finite=False)  # the kernel checks finiteness
    sigma = v.as_nonnegative(sigma, "sigma")
    orientation = v.as_choice(orientation, "orientation", ORIENTATIONS)
    scaling = v.as_choice(scaling, "scaling", SCALINGS)
    res = _output(out, X, single)
    apply_transform(X, method, sigma, orientation, scaling, res)
    return out if out is not None else _result(res, single)


def kernel_tables(method: str, n: int, orientation: str = "consistent") -> tuple:
    """The table arguments of ``method``'s kernel (``kernels.transforms.TRANSFORMS``)."""
    if method == "bdame":  # orientation does not apply
        d = pyramid_decomposition(n)
        return (d.virtual, d.virtual_sizes, d.tets, d.images)
    faces, sizes = face_table(n)
    return (normal_table(n, orientation), faces, sizes)


def apply_transform(
    X: np.ndarray, method: str, sigma: float, orientation: str, scaling: str, out: np.ndarray
) -> None:
    """Kernel call for a validated ``(N, n+1, 3)`` batch; ``out`` may be ``X``.

    Raises ``ValueError`` if ``X`` has non-finite coordinates; ``out`` then holds
    its previous contents again if it was ``X``, and is undefined otherwise.
    """
    from .kernels.transforms import TRANSFORMS

    source = X.copy() if np.shares_memory(X, out) else X  # kernels read X while writing out
    tables = kernel_tables(method, X.shape[1] - 1, orientation)
    if TRANSFORMS[method](source, tables, X.dtype.type(sigma), scaling == "unit", out):
        if source is not X:
            np.copyto(out, source)
        v.check_finite(source, "H")
