"""hepsmooth: bulk regularization and smoothing of finite elements with GETMe.

Importing hepsmooth is cheap: numba kernels are imported and compiled (or
loaded from cache) on first use.
"""

from .generate import honeycomb
from .io import read, write
from .mesh import CellBlock, Mesh
from .meshsmooth import CellQuality, MeshHistory, MeshReport, TypeStats, cell_quality, smooth_mesh
from .quality import (
    Regularity,
    decompose,
    energy,
    is_regular,
    mean_ratio,
    regularity,
    tet_mean_ratio,
    valid,
    volume,
)
from .smoothing import History, SmoothInfo, smooth
from .transforms import face_centroids, normals, transform

__version__ = "0.1.0"

__all__ = [
    "CellBlock",
    "CellQuality",
    "History",
    "Mesh",
    "MeshHistory",
    "MeshReport",
    "Regularity",
    "SmoothInfo",
    "TypeStats",
    "__version__",
    "cell_quality",
    "decompose",
    "energy",
    "face_centroids",
    "honeycomb",
    "is_regular",
    "mean_ratio",
    "normals",
    "read",
    "regularity",
    "smooth",
    "smooth_mesh",
    "tet_mean_ratio",
    "transform",
    "valid",
    "volume",
    "write",
]
