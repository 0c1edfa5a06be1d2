"""The compiled mesh passes, built from the cell type table (docs/spec.md §4).

The kernels (:mod:`hepsmooth.kernels.mesh`) receive each type's tables as a tuple
and never import the definitions; this module makes those tuples from
:data:`hepsmooth.elements.cells.CELL_TYPES` and builds (compiles on first call,
then loads from numba's cache) the passes for every type of the table.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..elements.cells import CELL_TYPES, TYPE_NAMES, CellType


def cell_tables(cell: CellType) -> tuple:
    """The kernel tables ``TAB`` of a cell type (layout: ``kernels.mesh.cell``)."""
    d = cell.decomposition
    nv = cell.num_virtual
    nc = len(cell.jacobian_corners)
    corners = cell.jacobian_corners if nc else np.zeros((1, 4), dtype=np.int64)
    targets = cell.corner_targets if nc else np.eye(3).reshape(1, 3, 3)
    virt = np.ascontiguousarray(d.virtual[:nv]) if nv else np.zeros((1, 1), dtype=np.int64)
    vsize = np.ascontiguousarray(d.virtual_sizes[:nv]) if nv else np.ones(1, dtype=np.int64)
    return (
        cell.num_nodes,
        nv,
        virt,
        vsize,
        np.ascontiguousarray(d.tets),
        float(cell.q_max),
        np.ascontiguousarray(d.images),
        np.ascontiguousarray(cell.edges),
        np.full((1, 1), -1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        nc,
        np.ascontiguousarray(corners),
        np.ascontiguousarray(targets),
        np.ascontiguousarray(np.linalg.det(targets)),
    )


@cache
def all_tables() -> tuple:
    """Every type's tables, in type index order (``TYPE_NAMES``)."""
    return tuple(cell_tables(CELL_TYPES[name]) for name in TYPE_NAMES)


@cache
def cell_kernels(t: int, registers: bool = True):
    """The per-type passes of type index ``t`` (``kernels.mesh.cell.CellKernels``)."""
    from ..kernels.mesh.cell import make_cell_kernels

    return make_cell_kernels(all_tables()[t], TYPE_NAMES[t], registers)


@cache
def mixed_passes():
    """The reset and Laplacian passes over cells of every type (``MixedPasses``)."""
    from ..kernels.mesh.mixed import make_mixed_passes

    return make_mixed_passes(all_tables(), "all_types")


@cache
def sequential_run():
    """The GETMe-sequential stepping loop over cells of every type."""
    from ..kernels.mesh.sequential import make_sequential

    return make_sequential(all_tables(), "all_types")


def range_kernels(A, t: int):
    """The passes over the cells of type index ``t`` of the mesh arrays ``A``: the type's
    compiled passes, or for ``POLY_TYPE`` the polyhedron passes with ``A``'s tables bound."""
    from .arrays import POLY_TYPE

    if t != POLY_TYPE:
        return cell_kernels(t)
    from ..kernels.mesh import polyhedra as kp
    from ..kernels.mesh.cell import CellKernels

    POLY = A.topo[6]
    return CellKernels(
        lambda *args: kp.evaluate(*args, POLY),
        lambda *args: kp.evaluate_energy(*args, POLY),
        lambda *args: kp.getme(*args, POLY),
    )
