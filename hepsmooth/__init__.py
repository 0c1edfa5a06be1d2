"""hepsmooth: bulk regularization and smoothing of finite elements with GETMe.

Importing hepsmooth is cheap: numba kernels are imported and compiled (or
loaded from cache) on first use.
"""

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
    "History",
    "Regularity",
    "SmoothInfo",
    "__version__",
    "decompose",
    "energy",
    "face_centroids",
    "is_regular",
    "mean_ratio",
    "normals",
    "regularity",
    "smooth",
    "tet_mean_ratio",
    "transform",
    "valid",
    "volume",
]
