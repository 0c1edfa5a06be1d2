"""Element definitions (the cell tables) and the element-level API.

* :mod:`~hepsmooth.elements.pyramids`: tables of the n-gonal pyramid family (node
  order, faces, normal assignment, BDAMe decomposition) and of the bipyramids, and the
  regular shapes.
* :mod:`~hepsmooth.elements.families`: the two element families of the element API
  (``family="pyramid"`` / ``"bipyramid"``; ``cell=``, the old keyword, still works for
  one release, deprecated) and their tables.
* :mod:`~hepsmooth.elements.cells`: the table of mesh cell types, one entry per type.
* :mod:`~hepsmooth.elements.transforms`, :mod:`~hepsmooth.elements.quality`,
  :mod:`~hepsmooth.elements.smoothing`: the validated API on ``(N, n+1, 3)`` batches
  (``(N, n+2, 3)`` bipyramids with ``family="bipyramid"``).
* :mod:`~hepsmooth.elements.validation`: argument checks shared by every API layer.
"""

from .families import CELLS, FAMILIES
from .pyramids import diagonal_ratio, regular_bipyramid, regular_pyramid, regular_tetrahedron
from .quality import (
    decompose,
    energy,
    is_regular,
    mean_ratio,
    regularity,
    tet_mean_ratio,
    valid,
    volume,
)
from .results import History, Regularity, SmoothInfo
from .smoothing import smooth
from .transforms import face_centroids, normals, transform

__all__ = [
    "CELLS",
    "FAMILIES",
    "History",
    "Regularity",
    "SmoothInfo",
    "decompose",
    "diagonal_ratio",
    "energy",
    "face_centroids",
    "is_regular",
    "mean_ratio",
    "normals",
    "regular_bipyramid",
    "regular_pyramid",
    "regular_tetrahedron",
    "regularity",
    "smooth",
    "tet_mean_ratio",
    "transform",
    "valid",
    "volume",
]
