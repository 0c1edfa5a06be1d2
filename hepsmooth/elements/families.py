"""The element families of the element-level API: n-gonal pyramids and bipyramids.

Every element-level function takes ``cell="pyramid"`` (default) or
``cell="bipyramid"`` and looks up the family's tables with :func:`family`, so that
the kernels, which only read tables and the base size ``n``, serve both families
(docs/spec.md §1, docs/bipyramids.md). Tables only: no numba.
"""

from __future__ import annotations

from functools import cache
from typing import NamedTuple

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

#: The element families, by the name ``cell`` takes.
CELLS = ("pyramid", "bipyramid")

#: Apexes per family: nodes ``n .. n + apexes - 1`` follow the ``n`` base nodes.
APEXES = {"pyramid": 1, "bipyramid": 2}


class Family(NamedTuple):
    """The tables of one family member (base size ``n``).

    ``decomposition``: BDAMe (``n`` tets for a pyramid, one for the tetrahedron;
    ``2n`` for a bipyramid); ``edges (E, 2)``: the ``2n`` / ``3n`` edges the smoothing
    loop normalizes with; ``corners (C, 4)``: extra corner tets of the validity test
    (VTK's four for the square pyramid, none otherwise and none for bipyramids).
    """

    cell: str
    n: int
    apexes: int
    decomposition: Decomposition
    edges: np.ndarray
    corners: np.ndarray

    @property
    def nodes(self) -> int:
        """Nodes per element: ``n + apexes``."""
        return self.n + self.apexes


def node_range(cell: str) -> tuple[int, int]:
    """Smallest and largest node count of a ``cell`` element (pyramid 4..65, bipyramid 5..66)."""
    return MIN_BASE + APEXES[cell], MAX_BASE + APEXES[cell]


@cache
def family(cell: str, nodes: int) -> Family:
    """The tables of the ``cell`` family member with ``nodes`` nodes (validated input).

    ``cell`` must be one of :data:`CELLS` and ``nodes`` in :func:`node_range` (the API
    checks both first, ``validation.as_elements``).
    """
    apexes = APEXES[cell]
    n = nodes - apexes
    if cell == "pyramid":
        return Family(
            cell, n, apexes, pyramid_decomposition(n), pyramid_edges(n), pyramid_corners(n)
        )
    corners = np.zeros((0, 4), dtype=np.int64)
    corners.setflags(write=False)
    return Family(cell, n, apexes, bipyramid_decomposition(n), bipyramid_edges(n), corners)
