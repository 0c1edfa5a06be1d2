"""Numba kernels: arrays in, arrays out; no validation, no I/O, no Python objects.

The public API (``hepsmooth.transform``, ``hepsmooth.mean_ratio``, ``hepsmooth.energy``)
validates input and calls these. Every kernel is ``cache=True``; set ``NUMBA_CACHE_DIR`` when the
package is installed read-only. Importing this package imports numba, so the
API layer imports it lazily (``hepsmooth --help`` must stay fast).
"""
