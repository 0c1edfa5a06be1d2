"""``hepsmooth.smooth``: iterate an element transformation until every element is regular.

docs/spec.md §3. Each element is iterated independently; an element stops (is frozen,
bit for bit) as soon as all its regularity measures (docs/spec.md §2.4) are below
``tol`` and it is positively oriented.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

import numpy as np

from ..methods import DEFAULT_TRANSFORMATION, DEFAULT_UNTANGLE, UNTANGLE_MODES
from ..methods import METHODS as TABLE
from . import validation as v
from .families import family_keyword, family_tables
from .pyramids import ORIENTATIONS, diagonal_ratio
from .quality import reduce_measure, regularity_array, valid_array
from .results import History, SmoothInfo
from .transforms import METHODS, SCALINGS, check_method, kernel_tables
from .untangle import (
    base_winding,
    restart_elements,
    tangled_array,
    untangle_elements,
)

#: Termination defaults (docs/decisions.md, "Measurements behind the API defaults").
#: σ: the method table's.
DEFAULT_TOL = 1e-6
DEFAULT_MAX_ITER = 1000


def _record(history: History, q: np.ndarray, f: np.ndarray, df: float, reg, active: int):
    history.mean_ratio_mean.append(float(q.mean()) if q.size else float("nan"))
    history.mean_ratio_min.append(float(q.min()) if q.size else float("nan"))
    history.energy_mean.append(float(f.mean()) if f.size else float("nan"))
    history.energy_change.append(df)
    history.regularity_max.append(float(reg.max()) if reg.size else 0.0)
    history.active.append(active)


def _stats(X: np.ndarray, center_mode: int, centers: np.ndarray, family: str = "pyramid"):
    return reduce_measure(X, center_mode, centers, "MEAN_RATIO", family), reduce_measure(
        X, center_mode, centers, "ENERGY", family
    )


@family_keyword
def smooth(
    H: Any,
    method: str = DEFAULT_TRANSFORMATION,
    sigma: float | None = None,
    max_iter: int = DEFAULT_MAX_ITER,
    tol: float = DEFAULT_TOL,
    normalize: bool = True,
    relaxation: float = 1.0,
    orientation: str = "consistent",
    scaling: str = "sqrt",
    return_info: bool = False,
    out: np.ndarray | None = None,
    *,
    family: str = "pyramid",
    untangle: str = DEFAULT_UNTANGLE,
):
    """Regularize every element by iterating a transformation (docs/spec.md §3).

    Parameters
    ----------
    H : array ``(N, n+1, 3)`` or ``(n+1, 3)``, float32 or float64
        n-gonal pyramids (n = 6: heptahedra); ``(N, n+2, 3)`` / ``(n+2, 3)``
        bipyramids with ``family="bipyramid"``. Not modified (unless ``out is H``).
    method : ``"decomposition"`` (default; decomposition GETMe, the one that
        regularizes, docs/spec.md §1.4) or one of the paper's five (see ``transform``).
    sigma : float, optional
        Scaling factor σ (dimensionless: ``ν = n / sqrt|n|``). Default 2 for
        ``"decomposition"`` (the fastest σ that regularizes every element of the
        regularization study; docs/decisions.md, "Measurements behind the API
        defaults"), the paper's 0.1 otherwise.
    max_iter : int
        Most steps any element takes (twice that for an element restarted, see
        ``untangle``).
    tol : float
        An element is done once all six regularity measures (relative,
        dimensionless) are below ``tol`` and it is positively oriented; it is
        then left untouched. Default 1e-6.
    normalize : bool
        After each step restore the element's previous vertex centroid and mean
        edge length (GETMe practice). ``False`` reproduces raw paper iterations
        (elements then shrink or grow).
    relaxation : float in (0, 1]
        ``H <- (1 - ρ) H + ρ T(H)``.
    orientation, scaling : passed to the paper's transformations (ignored by
        ``"decomposition"``).
    return_info : bool
        Also return a :class:`SmoothInfo` (iteration counts, convergence, and a
        per-iteration :class:`History`; computing the history takes longer than the
        smoothing itself: docs/decisions.md, "Measurements behind the API defaults").
    out : array, optional
        Where to write the result (same shape and dtype); may be ``H``.
    family : ``"pyramid"`` (default) or ``"bipyramid"`` (base, top apex, bottom apex;
        docs/bipyramids.md). Bipyramids take ``method="decomposition"`` only; they are
        normalized with their ``3n`` edges and the centroid of all ``n + 2`` nodes.
    untangle : ``"auto"`` (default) or ``"off"``
        ``"auto"``: a tangled element (invalid, or a base that does not wind once around
        the apex axis) is first moved the smallest step toward its best-fit regular
        element that untangles it (docs/spec.md §3.1; ``SmoothInfo.blend``).
        An element that ends its ``max_iter`` steps tangled (the winding-2 star, a fixed
        point of GETMe for n >= 7) is moved 3/4 of the way to its regular element and
        iterated once more (``SmoothInfo.restarted``). ``"off"``: iterate every element
        as it is.

    Returns
    -------
    array like ``H`` (``out`` itself when given), and a :class:`SmoothInfo` if
    ``return_info``.

    Raises
    ------
    TypeError
        ``H`` is not a float32/float64 array; ``sigma``, ``tol``, ``relaxation`` not
        numbers, ``max_iter`` not an integer, ``out`` not an array.
    ValueError
        ``H`` has the wrong shape or a NaN/infinite coordinate; ``method``,
        ``orientation``, ``scaling``, ``family`` or ``untangle`` is not one of the choices,
        or a paper method is asked of bipyramids; ``sigma``, ``tol`` or ``max_iter`` is
        negative, ``relaxation`` outside ``(0, 1]``; ``out`` has another shape or dtype.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> rng = np.random.default_rng(0)
    >>> X = regular_pyramid(6) + 0.1 * rng.standard_normal((3, 7, 3))  # noisy heptahedra
    >>> hs.is_regular(X)
    array([False, False, False])
    >>> Y, info = hs.smooth(X, return_info=True)
    >>> hs.is_regular(Y), info.converged
    (array([ True,  True,  True]), array([ True,  True,  True]))
    """
    method = v.as_choice(method, "method", METHODS)
    check_method(method, family)
    X, single = v.as_elements(H, family=family)
    sigma = v.as_nonnegative(TABLE[method].sigma if sigma is None else sigma, "sigma")
    tol = v.as_nonnegative(tol, "tol")
    max_iter = v.as_count(max_iter, "max_iter")
    relaxation = v.as_fraction(relaxation, "relaxation")
    orientation = v.as_choice(orientation, "orientation", ORIENTATIONS)
    scaling = v.as_choice(scaling, "scaling", SCALINGS)
    untangle = v.as_choice(untangle, "untangle", UNTANGLE_MODES)
    user_shape = X.shape[1:] if single else X.shape
    res = v.as_out(out, user_shape, X.dtype).reshape(X.shape)
    if res is not X and not np.shares_memory(res, X):
        np.copyto(res, X)
    elif res is not X:
        res[...] = X.copy()
    options = (method, sigma, max_iter, tol, normalize, relaxation, orientation, scaling)
    info = _iterate(res, *options, return_info, family, untangle)
    result = out if out is not None else (res[0] if single else res)
    return (result, info) if return_info else result


#: Elements per chunk of the NumPy passes over a batch: their temporaries stay small
#: (the whole batch at once made ``smooth`` peak at 1.33x its output at 10^6 elements).
_CHUNK = 1 << 16


def _regularity_max(X: np.ndarray, family: str = "pyramid") -> np.ndarray:
    """The largest regularity measure of every element, ``(N,)``, in chunks."""
    parts = [
        regularity_array(X[i : i + _CHUNK], family).max(axis=1) for i in range(0, len(X), _CHUNK)
    ]
    return np.concatenate(parts) if parts else np.zeros(0)


def _warn_nonfinite(X: np.ndarray, normalize: bool) -> None:
    """Warn when elements overflowed (possible without normalization, which lets them grow)."""
    parts = [~np.isfinite(X[i : i + _CHUNK]).all(axis=(1, 2)) for i in range(0, len(X), _CHUNK)]
    bad = np.concatenate(parts) if parts else np.zeros(0, dtype=bool)
    if bad.any():
        hint = "; use normalize=True or float64" if not normalize else ""
        warnings.warn(
            f"smooth: {int(bad.sum())} of {len(X)} elements overflowed to inf/NaN "
            f"(first at element {int(np.argmax(bad))}){hint}",
            RuntimeWarning,
            stacklevel=3,
        )


def _chunked(measure, X: np.ndarray, family: str, dtype) -> np.ndarray:
    """``measure(chunk, family)`` (an ``(n,)`` per-element NumPy measure) over a batch in
    chunks of ``_CHUNK`` elements, so its temporaries stay small."""
    parts = [measure(X[i : i + _CHUNK], family) for i in range(0, len(X), _CHUNK)]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=dtype)


def _tangled(X: np.ndarray, family: str) -> np.ndarray:
    """:func:`~.untangle.tangled_array` of a batch, ``(N,)``."""
    return _chunked(tangled_array, X, family, bool)


def _winding(X: np.ndarray, family: str) -> np.ndarray:
    """:func:`~.untangle.base_winding` of a batch, ``(N,)``."""
    return _chunked(base_winding, X, family, np.int64)


def _iterate(
    X, method, sigma, max_iter, tol, normalize, relaxation, orientation, scaling, want, family,
    untangle=DEFAULT_UNTANGLE,
):  # fmt: skip
    """The smoothing loop, in place on the validated ``(N, k, 3)`` batch ``X``.

    With ``untangle="auto"``: tangled elements are untangled first, and an element that
    ends its ``max_iter`` steps tangled (the winding-2 star, a fixed point) is moved
    :data:`~.untangle.RESTART_BLEND` of the way to its regular element and iterated
    once more (docs/spec.md §3.1).
    """
    n_el = X.shape[0]
    no_centers = np.zeros((0, 3), dtype=X.dtype)
    valid_input = valid_array(X, family=family)
    tangled = _tangled(X, family) if untangle == "auto" or want else None
    blend, degenerate = np.zeros(n_el), np.zeros(n_el, dtype=bool)
    if untangle == "auto" and tangled.any():
        blend, degenerate = untangle_elements(X, family, tangled)
    regmax = _regularity_max(X, family)
    positive = reduce_measure(X, 0, no_centers, "VOLUME", family) > 0.0
    active = np.flatnonzero(~((regmax < tol) & positive))
    run = _Run(X, method, sigma, tol, normalize, relaxation, orientation, scaling, want, family)
    run.regmax = regmax
    active = run.steps(active, 1, max_iter)
    stuck = active[tangled_array(X[active], family)] if untangle == "auto" else active[:0]
    stuck = stuck[~degenerate[stuck] & np.isfinite(X[stuck]).all(axis=(1, 2))]
    if stuck.size:
        X[stuck] = restart_elements(X[stuck], family)
        run.regmax[stuck] = _regularity_max(X[stuck], family)
        run.steps(stuck, max_iter + 1, 2 * max_iter)
    _warn_nonfinite(X, normalize)
    if not want:
        return None
    positive = reduce_measure(X, 0, no_centers, "VOLUME", family) > 0.0
    return SmoothInfo(
        iterations=run.iterations,
        converged=(run.regmax < tol) & positive,
        regularity_max=run.regmax,
        valid_input=valid_input,
        valid=valid_array(X, family=family),
        history=run.history,
        method=method,
        sigma=sigma,
        tol=tol,
        max_iter=max_iter,
        tangled_input=tangled,
        blend=blend,
        degenerate=degenerate,
        untangle=untangle,
        restarted=np.isin(np.arange(n_el), stuck),
        winding=_winding(X, family),
    )


class _Run:
    """The fused steps of one ``smooth`` call over a batch, with its history and counts."""

    def __init__(
        self, X, method, sigma, tol, normalize, relaxation, orientation, scaling, want, family
    ):
        fam = family_tables(family, X.shape[1])
        self.X, self.want, self.family, n_el = X, want, family, X.shape[0]
        self.tables = kernel_tables(method, X.shape[1], orientation, family)
        self.step = step_kernel(method)
        self.sigma, self.unit = X.dtype.type(sigma), scaling == "unit"
        # With info, every iteration's regmax is exact (for the history); otherwise the
        # kernel skips the costly plane measures of elements that already fail the test.
        n = fam.n
        self.finish = (normalize, fam.edges, relaxation, n, diagonal_ratio(n), tol, want)
        self.step_reg, self.step_done = np.empty(n_el), np.empty(n_el, dtype=np.bool_)
        self.iterations = np.zeros(n_el if want else 0, dtype=np.int64)  # only with info
        self.history = History()
        self.regmax = np.zeros(n_el)
        self.no_centers = np.zeros((0, 3), dtype=X.dtype)

    def steps(self, active: np.ndarray, first: int, last: int) -> np.ndarray:
        """Steps ``first .. last`` on the ``active`` elements; returns those not done."""
        X, want, m0 = self.X, self.want, self.X.shape[0]
        if want and first == 1:
            self.q, self.f = _stats(X, 0, self.no_centers, self.family)
            _record(self.history, self.q, self.f, 0.0, self.regmax, active.size)
        for it in range(first, last + 1):
            if active.size == 0:
                break
            m = active.size
            reg, done = self.step_reg[:m], self.step_done[:m]
            self.step(X, active, self.tables, self.sigma, self.unit, self.finish, reg, done)
            self.regmax[active] = reg
            if want:
                self.iterations[active] = it
                q_new, f_new = _stats(X[active], 0, self.no_centers, self.family)
                df = float(np.abs(f_new - self.f[active]).sum() / m0)
                self.q[active], self.f[active] = q_new, f_new
            active = active[~done]
            if want:
                _record(self.history, self.q, self.f, df, self.regmax, active.size)
        return active


@functools.cache
def step_kernel(method: str):
    """The fused smoothing iteration of a transformation (``kernels.smoothing``)."""
    from ..kernels import smoothing as ks

    return ks.make_step(TABLE[method].node_rule, method)
