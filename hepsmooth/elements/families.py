"""The element families of the element-level API: n-gonal pyramids and bipyramids.

Every element-level function takes ``family="pyramid"`` (default) or
``family="bipyramid"`` and looks up the family's tables with :func:`family_tables`, so that
the kernels, which only read tables and the base size ``n``, serve both families
(docs/spec.md §1, docs/bipyramids.md). The keyword was ``cell=`` before: that name is
the mesh's word for its cell types, where ``"pyramid"`` is the square pyramid only, so
the element API calls a family a family (:func:`family_keyword` keeps ``cell=`` working,
deprecated). Tables only: no numba.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from functools import cache
from typing import Any, NamedTuple, TypeVar

import numpy as np

from .pyramids import (
    MAX_BASE,
    MIN_BASE,
    Decomposition,
    bipyramid_decomposition,
    bipyramid_edges,
    pyramid_corners,
    pyramid_decomposition,
    pyramid_edges,
)

#: The element families, by the name ``family`` takes.
FAMILIES = ("pyramid", "bipyramid")

#: The old name of :data:`FAMILIES` (when the keyword was ``cell=``).
CELLS = FAMILIES

#: Apexes per family: nodes ``n .. n + apexes - 1`` follow the ``n`` base nodes.
APEXES = {"pyramid": 1, "bipyramid": 2}


class Family(NamedTuple):
    """The tables of one family member (base size ``n``).

    ``decomposition``: BDAMe (``n`` tets for a pyramid, one for the tetrahedron;
    ``2n`` for a bipyramid); ``edges (E, 2)``: the ``2n`` / ``3n`` edges the smoothing
    loop normalizes with; ``corners (C, 4)``: extra corner tets of the validity test
    (VTK's four for the square pyramid, none otherwise and none for bipyramids).
    """

    name: str
    n: int
    apexes: int
    decomposition: Decomposition
    edges: np.ndarray
    corners: np.ndarray

    @property
    def nodes(self) -> int:
        """Nodes per element: ``n + apexes``."""
        return self.n + self.apexes


def node_range(family: str) -> tuple[int, int]:
    """Smallest and largest node count of a ``family`` element (pyramid 4..65, bipyramid 5..66)."""
    return MIN_BASE + APEXES[family], MAX_BASE + APEXES[family]


@cache
def family_tables(family: str, nodes: int) -> Family:
    """The tables of the member of ``family`` with ``nodes`` nodes (validated input).

    ``family`` must be one of :data:`FAMILIES` and ``nodes`` in :func:`node_range` (the API
    checks both first, ``validation.as_elements``).
    """
    apexes = APEXES[family]
    n = nodes - apexes
    if family == "pyramid":
        return Family(
            family, n, apexes, pyramid_decomposition(n), pyramid_edges(n), pyramid_corners(n)
        )
    corners = np.zeros((0, 4), dtype=np.int64)
    corners.setflags(write=False)
    return Family(family, n, apexes, bipyramid_decomposition(n), bipyramid_edges(n), corners)


F = TypeVar("F", bound=Callable[..., Any])


def family_keyword(fn: F) -> F:
    """Let ``fn`` take its keyword ``family=`` under its old name ``cell=`` too, with a
    ``DeprecationWarning`` (for one release; docs/decisions.md). Both at once: ``TypeError``."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if "cell" in kwargs:
            if "family" in kwargs:
                raise TypeError(
                    f"{fn.__name__}() got family= and its old name cell=; pass family="
                )
            warnings.warn(
                f"{fn.__name__}(cell=...) is deprecated: the keyword is family= now "
                '(family="pyramid" or "bipyramid")',
                DeprecationWarning,
                stacklevel=2,
            )
            kwargs["family"] = kwargs.pop("cell")
        return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
