"""What the element API reports: regularity measures, smoothing history and info.

Conventions: a fixed set of like measures is a ``NamedTuple`` (``Regularity``
iterates as its six arrays); every report of a run is a dataclass (``SmoothInfo``,
``History``; the mesh layer's ``MeshInfo``, ``MeshHistory``, ``CellQuality``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np


class Regularity(NamedTuple):
    """docs/spec.md §2.4 regularity measures, each an ``(N,)`` array (dimensionless, 0 = regular).

    CVs are population standard deviation / mean. Returned by
    :func:`hepsmooth.regularity` (floats for one element).

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> H = np.stack([regular_pyramid(6), regular_pyramid(6, height=2.0)])
    >>> H[1, 6, 0] += 0.5  # shift the second apex off the axis
    >>> r = hs.regularity(H)
    >>> r.apex_offset.round(6) + 0.0
    array([0. , 0.5])
    >>> len(r), r.largest().shape  # six measures, the largest per element
    (6, (2,))
    """

    base_edge_cv: np.ndarray
    """CV of the n base edges ``b_i b_{i+1}``."""
    short_diagonal_cv: np.ndarray
    """CV of the n short diagonals ``b_i b_{i+2}`` (equal base angles)."""
    lateral_edge_cv: np.ndarray
    """CV of the n lateral edges ``b_i a``."""
    diagonal_ratio: np.ndarray
    """``|mean short diagonal / mean base edge / (2 cos(π/n)) - 1|`` (√3 for hexagons)."""
    planarity: np.ndarray
    """Max distance of base nodes from their best-fit plane / mean base edge."""
    apex_offset: np.ndarray
    """Distance of the apex's projection from the base centroid / mean base edge."""

    def largest(self) -> np.ndarray:
        """The largest of the six measures per element."""
        return np.max(np.stack(self), axis=0)


@dataclass
class History:
    """Batch statistics per iteration; index 0 is the input, index i after step i.

    ``energy_change`` is the paper's "changing cost function" (§6),
    ``|f(H_k) - f(H_{k+1})|``, averaged over the batch (0 at index 0). ``active``: the
    elements still iterating. :attr:`SmoothInfo.history` of ``smooth(...,
    return_info=True)``.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> rng = np.random.default_rng(0)
    >>> X = regular_pyramid(6) + 0.1 * rng.standard_normal((3, 7, 3))
    >>> _, info = hs.smooth(X, return_info=True)
    >>> h = info.history
    >>> len(h.active) == int(info.iterations.max()) + 1, h.active[0]
    (True, 3)
    >>> bool(h.mean_ratio_min[-1] > h.mean_ratio_min[0])
    True
    """

    mean_ratio_mean: list[float] = field(default_factory=list)
    mean_ratio_min: list[float] = field(default_factory=list)
    energy_mean: list[float] = field(default_factory=list)
    energy_change: list[float] = field(default_factory=list)
    regularity_max: list[float] = field(default_factory=list)
    active: list[int] = field(default_factory=list)

    def as_arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(val) for k, val in self.__dict__.items()}


@dataclass
class SmoothInfo:
    """What ``smooth(..., return_info=True)`` reports, one entry per element.

    ``converged``: regular (all measures < ``tol``) and positively oriented at
    the end; an inverted or tangled element is never counted as converged.
    ``valid_input`` / ``valid``: every BDAMe tet positive before / after.
    ``tangled_input``: invalid, or a base winding other than 1 (docs/spec.md §3.1);
    ``blend``: the step ``t`` toward the best-fit regular element that untangled it
    (0: not moved); ``degenerate``: all nodes coincide (cannot be untangled);
    ``restarted``: ended its first ``max_iter`` steps tangled and was iterated again;
    ``winding``: how often the output's base winds round its axis (1 when regular).
    The other fields echo the run's ``method``, ``sigma``, ``tol``, ``max_iter`` and
    ``untangle``.

    Examples
    --------
    >>> import numpy as np
    >>> import hepsmooth as hs
    >>> from hepsmooth.elements import regular_pyramid
    >>> rng = np.random.default_rng(0)
    >>> X = regular_pyramid(6) + 0.1 * rng.standard_normal((3, 7, 3))
    >>> _, info = hs.smooth(X, return_info=True)
    >>> bool(info.converged.all()), bool(info.valid.all()), info.method, info.sigma
    (True, True, 'decomposition', 2.0)
    >>> info.reasons()  # why each element is not regular: all are
    ['', '', '']
    >>> _, info = hs.smooth(X, max_iter=3, return_info=True)
    >>> print(info.reasons()[0])  # doctest: +ELLIPSIS
    not regular after 3 iterations (largest regularity measure ..., tol 1e-06)
    """

    iterations: np.ndarray
    converged: np.ndarray
    regularity_max: np.ndarray
    valid_input: np.ndarray
    valid: np.ndarray
    history: History
    method: str
    sigma: float
    tol: float
    max_iter: int
    tangled_input: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    blend: np.ndarray = field(default_factory=lambda: np.zeros(0))
    degenerate: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    untangle: str = "auto"
    restarted: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    winding: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def untangled(self) -> np.ndarray:
        """True where the element was moved toward its regular element first, ``(N,)``."""
        return self.blend > 0

    def reasons(self) -> list[str]:
        """Per element, why it is not regular (``""`` where it is), e.g. "all nodes coincide"."""
        out = []
        for i in range(self.iterations.size):
            if self.converged[i]:
                out.append("")
            elif self.degenerate[i]:
                out.append("all nodes coincide: no shape to untangle")
            elif self.tangled_input[i] and self.untangle == "off":
                out.append("tangled input, untangle='off'")
            elif self.winding.size and self.winding[i] == 2:
                out.append(
                    "ends in the winding-2 star (base wound twice round its axis), a fixed "
                    "point of the transformation that attracts every element for n >= 8"
                )
            else:
                out.append(
                    f"not regular after {self.iterations[i]} iterations (largest "
                    f"regularity measure {self.regularity_max[i]:.3g}, tol {self.tol:g})"
                )
        return out

    def summary(self) -> str:
        n = self.iterations.size
        it = self.iterations[self.converged]
        med = int(np.median(it)) if it.size else 0
        return (
            f"{int(self.converged.sum())}/{n} elements regular (tol {self.tol:g}) "
            f"with {self.method!r}, sigma {self.sigma:g}; median {med} iterations; "
            f"{int((~self.valid_input).sum())} invalid on input"
            + (f", {int(self.untangled.sum())} untangled" if self.untangled.any() else "")
            + f", {int((~self.valid).sum())} invalid on output"
        )

    def plot(self, path=None):
        """The history of the batch statistics as a matplotlib figure (PNG at ``path`` if
        given): mean and minimum mean ratio, mean energy, the paper's changing cost function
        ``|f(H_k) - f(H_{k+1})|`` (§6), the largest regularity measure and the elements still
        iterating, per iteration. Needs matplotlib (the ``[plot]`` extra)."""
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure
        except ImportError:
            raise ImportError(
                "SmoothInfo.plot needs matplotlib, which is not installed: "
                "pip install 'hepsmooth[plot]'"
            ) from None
        h = self.history.as_arrays()
        k = np.arange(len(h["mean_ratio_mean"]))
        fig = Figure(figsize=(10, 6), dpi=100, layout="constrained")
        FigureCanvasAgg(fig)
        (a, b), (c, d) = fig.subplots(2, 2, sharex=True)
        a.plot(k, h["mean_ratio_mean"], label="mean")
        a.plot(k, h["mean_ratio_min"], label="minimum")
        a.set_ylabel("mean ratio")
        a.legend(fontsize=8)
        b.plot(k, h["energy_mean"], color="C2")
        b.set_ylabel("mean energy f")
        c.semilogy(k[1:], np.maximum(h["energy_change"][1:], 1e-18), color="C3")
        c.set_ylabel("changing cost |f(H_k) - f(H_k+1)|")
        d.semilogy(k, np.maximum(h["regularity_max"], 1e-18), color="C4", label="largest measure")
        d.axhline(self.tol, color="grey", linestyle=":", label=f"tol {self.tol:g}")
        d.set_ylabel("regularity (0 = regular)")
        d.legend(fontsize=8, loc="lower left")
        twin = d.twinx()
        twin.plot(k, h["active"], color="C1", linestyle="--")
        twin.set_ylabel("elements iterating", color="C1")
        for ax in (c, d):
            ax.set_xlabel("iteration")
        n = self.iterations.size
        fig.suptitle(
            f"{self.method}, sigma {self.sigma:g}: {int(self.converged.sum())}/{n} regular",
            fontsize=11,
        )
        if path is not None:
            fig.savefig(path, format="png")
        return fig
