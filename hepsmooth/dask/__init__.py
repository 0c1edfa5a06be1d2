"""hepsmooth on Dask: element batches larger than memory (``pip install hepsmooth[dask]``).

* :mod:`~hepsmooth.dask.batches`: ``transform``, ``smooth``, ``energy``, ``mean_ratio``,
  ``regularity``, ``valid`` on ``(N, k, 3)`` dask arrays chunked along ``N``, equal to the
  in-memory API bit for bit; ``open_batch`` / ``save_batch`` for ``.npy`` memory maps and
  zarr stores.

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

__all__ = [
    "as_batch",
    "energy",
    "mean_ratio",
    "open_batch",
    "regularity",
    "save_batch",
    "smooth",
    "transform",
    "valid",
]
