"""Mesh passes of GETMe and the smart Laplacian (docs/spec.md §4): numba, parallel, race-free.

Layout (built by ``hepsmooth.mesh.arrays``), all int64 unless noted, passed to the
kernels as the tuple ``topo = (cptr, cnodes, ctype, ns_ptr, ns_slot, slot_cell, POLY)``:

* cells of every supported type in one flat list, grouped by type: cell ``c``
  has type ``ctype[c]`` (index into the tables ``TABS`` of the types present; the
  general polyhedra, tables ``POLY`` or ``None`` without them, are ``len(TABS)``) and nodes
  ``cnodes[cptr[c] : cptr[c+1]]`` (VTK order). Position ``s`` in ``cnodes`` is a
  *slot*; ``slot_cell[s]`` is its cell.
* node -> slot CSR ``ns_ptr (P+1,)``, ``ns_slot``: the slots of node ``i`` are
  ``ns_slot[ns_ptr[i] : ns_ptr[i+1]]``, ascending. Node updates *gather* over
  their slots (no ``out[idx] += v`` scatter, which races in ``prange``), always
  in the same order, so results are bit-identical for any thread count.
* ``free (P,)`` bool: nodes that may move. Fixed nodes are never written.

Modules: ``cell`` (per-type passes, tables as arguments), ``dispatch`` (run-time type
dispatch generated from the number of tables), ``mixed`` (node averaging, the
invalid-cell reset, the smart Laplacian), ``sequential`` (GETMe sequential). The
kernels receive the cell tables as tuples (``hepsmooth.mesh.passes`` builds them
from the cell type table) and never import the definitions.
"""
