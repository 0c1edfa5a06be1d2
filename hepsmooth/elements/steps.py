"""A fixed number of transformation steps on a batch, with its mean ratio after each.

:func:`transform_steps` is what ``hepsmooth transform --iterations N`` runs: ``N`` steps
of one transformation, normalized as :func:`~hepsmooth.elements.smooth` normalizes them
(docs/spec.md §3 step 2.2) or the paper's raw steps.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..errors import InputError
from ..methods import DEFAULT_TRANSFORMATION
from . import validation as v
from .quality import mean_ratio
from .smoothing import smooth
from .transforms import transform


class BeyondFloatRange(InputError):
    """A raw step (``normalize=False``) left coordinates beyond float range: the steps
    grow the elements geometrically. ``step`` (from 1) and ``method`` say which."""

    def __init__(self, step: int, method: str) -> None:
        super().__init__(
            f"step {step} of {method!r} left coordinates beyond float range: the raw steps"
            " grow the elements geometrically; normalize them (normalize=True)"
        )
        self.step = step
        self.method = method


class Steps(NamedTuple):
    """The result of :func:`transform_steps`."""

    #: The batch after the last step (the input itself after 0 raw steps).
    elements: np.ndarray
    #: Mean and minimum mean ratio after each step, ``(iterations,)`` each.
    mean: np.ndarray
    min: np.ndarray


def transform_steps(
    H: Any,
    method: str = DEFAULT_TRANSFORMATION,
    iterations: int = 1,
    sigma: float | None = None,
    orientation: str = "consistent",
    normalize: bool = True,
) -> Steps:
    """``iterations`` steps of the transformation ``method`` on the pyramids ``H``.

    With ``normalize`` (default) each step is followed by moving every element back to
    its centroid and mean edge length, as :func:`~hepsmooth.elements.smooth` does (it
    runs them, with ``tol=0`` so that no element stops early and without untangling);
    with ``normalize=False`` the paper's raw steps of
    :func:`~hepsmooth.elements.transform`, which grow or shrink the elements, and a
    :class:`BeyondFloatRange` error at the first step that leaves a coordinate beyond
    float range (rather than an error about the next step's input). ``sigma`` and
    ``orientation`` are the transformation's (``None``: the method's σ).

    Returns :class:`Steps`: the batch after the last step, and the mean and minimum
    mean ratio (:func:`~hepsmooth.elements.mean_ratio`) after each step.
    """
    iterations = v.as_count(iterations, "iterations")
    kw = dict(sigma=sigma, orientation=orientation)
    if normalize:
        T, info = smooth(H, method, max_iter=iterations, tol=0.0, untangle="off",
                         return_info=True, **kw)  # fmt: skip
        h = info.history
        means = h.mean_ratio_mean[1 : iterations + 1]
        mins = h.mean_ratio_min[1 : iterations + 1]
        return Steps(T, np.asarray(means, dtype=np.float64), np.asarray(mins, dtype=np.float64))
    T, means, mins = H, [], []
    for step in range(1, iterations + 1):
        T = transform(T, method, **kw)
        if not np.isfinite(T).all():
            raise BeyondFloatRange(step, method)
        q = mean_ratio(T)
        means.append(float(q.mean()))
        mins.append(float(q.min()))
    return Steps(T, np.asarray(means, dtype=np.float64), np.asarray(mins, dtype=np.float64))
