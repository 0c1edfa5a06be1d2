"""Mesh passes of GETMe and the smart Laplacian (docs/spec.md §4): numba, parallel, race-free.

Layout (built by ``hepsmooth.mesh.arrays``), all int64 unless noted, passed to the
kernels as the ``Topology`` record ``topo`` (fields ``cptr, cnodes, ctype, ns_ptr, ns_slot,
slot_cell, poly``, read by name):

* cells of every supported type in one flat list, grouped by type: cell ``c``
  has type ``ctype[c]`` (index into the tables ``TABS`` of the types present; the
  general polyhedra, tables ``poly`` or ``None`` without them, are ``len(TABS)``) and nodes
  ``cnodes[cptr[c] : cptr[c+1]]`` (VTK order). Position ``s`` in ``cnodes`` is a
  *slot*; ``slot_cell[s]`` is its cell.
* node -> slot CSR ``ns_ptr (P+1,)``, ``ns_slot``: the slots of node ``i`` are
  ``ns_slot[ns_ptr[i] : ns_ptr[i+1]]``, ascending. Node updates *gather* over
  their slots (no ``out[idx] += v`` scatter, which races in ``prange``), always
  in the same order, so results are bit-identical for any thread count.
* ``free (P,)`` bool: nodes that may move. Fixed nodes are never written.
* ``frames``: the cells' target maps (``Frames``, docs/spec.md §4.11): every pass that
  loads a cell maps it into its target's frame first (``kernels.mesh.frames``); without
  targets (``NO_FRAMES``, no rows) the passes run exactly as before.

Modules: ``frames`` (the target maps), ``cell`` (per-type passes, tables as arguments),
``dispatch`` (run-time type dispatch generated from the number of tables), ``mixed``
(node averaging, the invalid-cell reset, the smart Laplacian), ``sequential`` (GETMe
sequential). The kernels receive the cell tables as ``cell.CellTables`` records
(``hepsmooth.mesh.passes`` builds them from the cell type table) and never import the definitions.

This module imports no numba (``Topology`` is a plain ``NamedTuple``), so
``hepsmooth.mesh.arrays`` builds ``topo`` without loading the kernels.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Frames(NamedTuple):
    """Per-cell target maps (docs/spec.md §4.11): cell ``c`` is measured and transformed in
    the frame ``y = W_c^{-1} (x - x_0)`` (``x_0``: its first node), in which its target is
    the type's reference cell with mean edge length 1. No rows: the regular target (every
    cell measured as it is, its own size kept), the passes' original arithmetic."""

    forward: np.ndarray
    """``(C, 3, 3)`` float64 ``W_c`` (``det > 0``), or ``(0, 3, 3)``."""
    inverse: np.ndarray
    """``(C, 3, 3)`` float64 ``W_c^{-1}``, or ``(0, 3, 3)``."""


def _no_rows() -> np.ndarray:
    a = np.zeros((0, 3, 3))
    a.flags.writeable = False
    return a


#: The regular target: no map (``Frames`` without rows).
NO_FRAMES = Frames(_no_rows(), _no_rows())


class Topology(NamedTuple):
    """The mesh arrays every pass over cells of any type reads (``topo``, the layout above).
    ``C`` cells, ``P`` nodes, ``S`` slots (``S = cptr[C]``); all int64."""

    cptr: np.ndarray
    """``(C + 1,)``: cell ``c``'s slots are ``cptr[c] .. cptr[c + 1] - 1``."""
    cnodes: np.ndarray
    """``(S,)``: the node of each slot (each cell's nodes in VTK order)."""
    ctype: np.ndarray
    """``(C,)``: each cell's type, an index into the tables ``TABS`` the passes were compiled
    with; ``len(TABS)`` for the general polyhedra."""
    ns_ptr: np.ndarray
    """``(P + 1,)``: node ``i``'s slots are ``ns_slot[ns_ptr[i] : ns_ptr[i + 1]]``."""
    ns_slot: np.ndarray
    """``(S,)``: the slots of every node, ascending per node."""
    slot_cell: np.ndarray
    """``(S,)``: the cell of each slot."""
    poly: object
    """The general polyhedra's tables (``polyhedra.PolyTables``), ``None`` without
    polyhedra (the passes then leave the polyhedron branch out)."""
    frames: Frames
    """The cells' target maps (``Frames``); ``NO_FRAMES`` for the regular target."""
