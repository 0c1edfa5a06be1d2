"""hepsmooth on Dask: element batches larger than memory (``pip install hepsmooth[dask]``).

* :mod:`~hepsmooth.dask.batches`: ``transform``, ``smooth``, ``energy``, ``mean_ratio``,
  ``regularity``, ``valid`` on ``(N, k, 3)`` dask arrays chunked along ``N``, equal to the
  in-memory API bit for bit; ``open_batch`` / ``save_batch`` for ``.npy`` memory maps and
  zarr stores.
* :mod:`~hepsmooth.dask.meshes`: ``smooth_mesh(mesh, parts=k, client=None, ...)``, GETMe
  with the mesh split into parts on the workers; only shared nodes' sums travel.
* :mod:`~hepsmooth.dask.pieces`: ``smooth_pvtu(src, dst)``, a ``.pvtu`` smoothed piece by
  piece, each worker reading and writing its own piece.

Importing :mod:`hepsmooth` does not import Dask; this subpackage does.
"""

from .batches import (
    as_batch,
    energy,
    mean_ratio,
    open_batch,
    regularity,
    save_batch,
    smooth,
    transform,
    valid,
)
from .meshes import smooth_mesh
from .pieces import smooth_pvtu

__all__ = [
    "as_batch",
    "energy",
    "mean_ratio",
    "open_batch",
    "regularity",
    "save_batch",
    "smooth",
    "smooth_mesh",
    "smooth_pvtu",
    "transform",
    "valid",
]
