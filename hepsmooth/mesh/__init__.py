"""The mesh model, its topology, mesh quality and mesh smoothing.

* :mod:`~hepsmooth.mesh.model`: :class:`Mesh` and :class:`CellBlock`;
  :mod:`~hepsmooth.mesh.polyfaces` (polyhedron face lists, heptahedron recognition),
  :mod:`~hepsmooth.mesh.topology` (faces, runs, volumes).
* :mod:`~hepsmooth.mesh.targets` (``cell_targets``: what quality 1 means per cell),
  :mod:`~hepsmooth.mesh.quality` (``cell_quality``), :mod:`~hepsmooth.mesh.smoothing`
  (``smooth_mesh``, the one driver over the mesh methods), with
  :mod:`~hepsmooth.mesh.arrays` (flat arrays for the kernels),
  :mod:`~hepsmooth.mesh.passes` (the compiled passes, built from the cell table),
  :mod:`~hepsmooth.mesh.loops` (the iteration loops) and
  :mod:`~hepsmooth.mesh.results` (what they report).
* :mod:`~hepsmooth.mesh.surface` (boundary surface, conformity) and
  :mod:`~hepsmooth.mesh.generate` (sample meshes).
"""

from .generate import honeycomb
from .model import CellBlock, Mesh
from .quality import cell_quality
from .results import CellQuality, MeshHistory, MeshInfo, TypeStats
from .smoothing import smooth_mesh
from .targets import CellTargets, cell_targets

__all__ = [
    "CellBlock",
    "CellQuality",
    "CellTargets",
    "Mesh",
    "MeshHistory",
    "MeshInfo",
    "TypeStats",
    "cell_quality",
    "cell_targets",
    "honeycomb",
    "smooth_mesh",
]
