"""hepsmooth: bulk regularization and smoothing of finite elements with GETMe.

Layers, imports pointing down: :mod:`hepsmooth.cli` → :mod:`hepsmooth.report` →
:mod:`hepsmooth.io` → :mod:`hepsmooth.mesh` → :mod:`hepsmooth.elements` →
:mod:`hepsmooth.kernels`, with :mod:`hepsmooth.methods` (the method table) beside them
and :mod:`hepsmooth.testing` (NumPy references, the VTK oracle, sample generators) on
top. Importing hepsmooth is cheap: it imports neither numba nor VTK (nor matplotlib or
pyvista, which :func:`render` and the reports import when they draw); kernels are
imported and compiled (or loaded from cache) on first use.
"""

from . import methods
from .elements import (
    History,
    Regularity,
    SmoothInfo,
    decompose,
    energy,
    face_centroids,
    is_regular,
    mean_ratio,
    normals,
    regularity,
    smooth,
    tet_mean_ratio,
    transform,
    valid,
    volume,
)
from .errors import InputError
from .io import MeshFileError, from_meshio, read, to_meshio, write
from .mesh import (
    CellBlock,
    CellQuality,
    CellTargets,
    Mesh,
    MeshHistory,
    MeshInfo,
    TypeStats,
    cell_quality,
    cell_targets,
    honeycomb,
    smooth_mesh,
)
from .report import render

__version__ = "0.1.0"

__all__ = [
    "CellBlock",
    "CellQuality",
    "CellTargets",
    "History",
    "InputError",
    "Mesh",
    "MeshFileError",
    "MeshHistory",
    "MeshInfo",
    "Regularity",
    "SmoothInfo",
    "TypeStats",
    "__version__",
    "cell_quality",
    "cell_targets",
    "decompose",
    "energy",
    "face_centroids",
    "from_meshio",
    "honeycomb",
    "is_regular",
    "mean_ratio",
    "methods",
    "normals",
    "read",
    "regularity",
    "render",
    "smooth",
    "smooth_mesh",
    "tet_mean_ratio",
    "to_meshio",
    "transform",
    "valid",
    "volume",
    "write",
]
