"""Numba kernels: arrays in, arrays out; no validation, no I/O, no Python objects.

The public API (``hepsmooth.transform``, ``hepsmooth.mean_ratio``, ``hepsmooth.energy``)
validates input and calls these. Every kernel is ``cache=True``; set ``NUMBA_CACHE_DIR`` when the
package is installed read-only. This package and ``kernels.mesh`` import no numba (the
latter defines the plain ``Topology`` record that ``hepsmooth.mesh.arrays`` builds); every
module below them does, so the API layer imports those lazily (``hepsmooth --help`` must
stay fast).
"""
