"""The compiled mesh passes, built from the cell type table (docs/spec.md §4).

The kernels (:mod:`hepsmooth.kernels.mesh`) receive each type's tables as a record
(``kernels.mesh.cell.CellTables``) and never import the definitions; this module makes
those records from :data:`hepsmooth.elements.cells.CELL_TYPES` and builds (compiles on
first call, then loads from numba's cache) the passes for every type of the table.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from ..elements.cells import CELL_TYPES, TYPE_NAMES, CellType


def _table(a, dtype) -> np.ndarray:
    """A read-only C-contiguous copy: every table array gets the same numba type, so that
    one compiled pass serves every cell type."""
    a = np.array(a, dtype=dtype, order="C")
    a.flags.writeable = False
    return a


def cell_tables(cell: CellType):
    """The kernel tables ``TAB`` of a cell type (``kernels.mesh.cell.CellTables``)."""
    from ..kernels.mesh.cell import CellTables

    d = cell.decomposition
    nv = cell.num_virtual
    nc = len(cell.jacobian_corners)
    corners = cell.jacobian_corners if nc else np.zeros((1, 4))
    targets = cell.corner_targets if nc else np.eye(3).reshape(1, 3, 3)
    virt = d.virtual[:nv] if nv else np.zeros((1, 1))
    vsize = d.virtual_sizes[:nv] if nv else np.ones(1)
    i8, f8 = np.int64, np.float64
    return CellTables(
        num_nodes=cell.num_nodes,
        num_virtual=nv,
        virtual=_table(virt, i8),
        virtual_sizes=_table(vsize, i8),
        tets=_table(d.tets, i8),
        q_max=float(cell.q_max),
        images=_table(d.images, i8),
        edges=_table(cell.edges, i8),
        no_virtual=_table(np.full((1, 1), -1), i8),
        no_virtual_sizes=_table(np.zeros(1), i8),
        num_corners=nc,
        corners=_table(corners, i8),
        corner_targets=_table(targets, f8),
        corner_target_dets=_table(np.linalg.det(targets), f8),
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


def _compiled_tables(types: tuple[int, ...]) -> tuple[tuple, str]:
    """``(TABS, name)`` of the table types among ``types`` (type indices, ascending,
    ``MeshArrays.kernel_types``): the tables the passes over cells of any type are compiled
    with, and the name that keys them in numba's cache."""
    from .arrays import FAMILY_TYPES, KERNEL_TYPE_NAMES

    tables = tuple(all_tables()[t] for t in types if t not in FAMILY_TYPES)
    return tables, "_".join(KERNEL_TYPE_NAMES[t] for t in types)


def mixed_passes(A):
    """The reset and Laplacian passes over the cells of the mesh arrays ``A``
    (``MixedPasses``), compiled for ``A.kernel_types``."""
    return _mixed_passes(A.kernel_types)


@cache
def _mixed_passes(types: tuple[int, ...]):
    from ..kernels.mesh.mixed import make_mixed_passes

    return make_mixed_passes(*_compiled_tables(types))


def sequential_run(A):
    """The GETMe-sequential stepping loop over the cells of the mesh arrays ``A``, compiled
    for ``A.kernel_types``."""
    return _sequential_run(A.kernel_types)


@cache
def _sequential_run(types: tuple[int, ...]):
    from ..kernels.mesh.sequential import make_sequential

    return make_sequential(*_compiled_tables(types))


def range_kernels(A, t: int):
    """The passes over the cells of type index ``t`` of the mesh arrays ``A``, with ``A``'s
    target maps (``A.frames``) bound: the type's compiled passes, or for ``POLY_TYPE`` and
    ``POLYGON_TYPE`` the polyhedron or polygon passes with ``A``'s tables bound too."""
    from ..kernels.mesh.cell import CellKernels
    from ..kernels.mesh.mixed import centroid_cells
    from .arrays import FAMILY_TYPES, POLYGON_TYPE

    FR = A.frames
    if t not in FAMILY_TYPES:
        k = cell_kernels(t)
        return CellKernels(
            lambda *args: k.evaluate(*args, FR),
            k.evaluate_energy,
            lambda *args: k.getme(*args, FR),
            centroid_cells,
        )
    if t == POLYGON_TYPE:
        from ..kernels.mesh import polygons as kp
    else:
        from ..kernels.mesh import polyhedra as kp

    POLY = A.topo.poly  # not None: A has general polyhedra or polygons
    return CellKernels(
        lambda *args: kp.evaluate(*args, FR, POLY),
        lambda *args: kp.evaluate_energy(*args, POLY),
        lambda *args: kp.getme(*args, FR, POLY),
        centroid_cells,
    )


def untangle_passes(A):
    """The untangling sweep and cell energies over the cells of the mesh arrays ``A``
    (``kernels.mesh.untangle.UntanglePasses``), compiled for ``A.kernel_types`` on first use
    (only a tangled mesh needs them)."""
    return _untangle_passes(A.kernel_types)


@cache
def _untangle_passes(types: tuple[int, ...]):
    from ..kernels.mesh.untangle import make_untangle_passes

    return make_untangle_passes(*_compiled_tables(types))
