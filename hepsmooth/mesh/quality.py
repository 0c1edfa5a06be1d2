"""Per-cell quality of a mesh: normalized mean ratio, validity and energy (docs/spec.md §4, §8)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from ..elements.cells import CELL_TYPES
from ..errors import InputError
from . import passes
from .arrays import kernel_arrays
from .foreign import check_mesh
from .model import CellBlock, Mesh
from .results import CellQuality
from .targets import CellTargets, cell_targets


def cell_quality(
    mesh: Mesh, energy: bool = True, target: Any = None, target_field: str | None = None
) -> dict[str, CellQuality]:
    """Normalized quality, validity and (optionally) energy of every volume cell, by type.

    Returns ``{type: CellQuality}`` for the types of the cell table present (other
    cells are not measured; collapsed cells count as the type they really are). Arrays
    follow the cells' order in the mesh (``mesh.cells(type)``'s order when no cell is
    collapsed). See :class:`CellQuality` for the measures; ``energy=False`` skips the
    energy.

    Parameters
    ----------
    mesh : Mesh, meshio.Mesh or a pyvista/VTK unstructured grid
    energy : bool
        Also compute the mean tet energy (``CellQuality.energy``; default True).
    target : str or CellTargets, optional
        What the quality is measured against (docs/spec.md §4.11): None or ``"regular"``,
        each type's ideal cell; a target kind (``"initial-size"``, ``"initial"``,
        ``"field"`` with ``target_field``) made from ``mesh`` itself; or the
        :class:`~hepsmooth.mesh.targets.CellTargets` of another mesh with the same cells
        (:func:`hepsmooth.cell_targets`: measure a smoothed mesh against its input's
        targets). Validity and energy do not depend on it.
    target_field : str, optional
        The point- or cell-data array of ``target="field"``.

    Returns
    -------
    dict of str to CellQuality
        One entry per measured cell type present.

    Raises
    ------
    InputError
        A point has a NaN or infinite coordinate, or ``mesh`` is none of the kinds above
        (then also a ``TypeError``).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> q = hs.cell_quality(hs.honeycomb(2, 2, 1))
    >>> {name: round(float(c.quality.min()), 6) for name, c in q.items()}
    {'pyramid': 0.861774, 'heptahedron': 1.0}
    >>> bool(q["pyramid"].valid.all()), q["pyramid"].energy.shape
    (True, (24,))
    >>> hs.cell_quality(hs.honeycomb(1, 1, 1), energy=False)["pyramid"].energy is None
    True
    """
    mesh = check_mesh(mesh)
    A = kernel_arrays(mesh)
    if A.polygons is not None and target not in (None, "regular", "auto"):
        raise InputError(f"target={target!r} applies to volume cells; polygons are measured"
                         " against the regular polygon")  # fmt: skip
    if A.polygons is None and (target is not None or target_field is not None):
        if not isinstance(target, CellTargets):
            target = cell_targets(mesh, target, target_field)
        A = A.with_frames(target.frames_for(A))
    q = np.empty(A.num_cells)
    ok = np.empty(A.num_cells, dtype=bool)
    e = np.empty(A.num_cells) if energy else None
    for t, (a, b) in A.type_ranges.items():
        kernels = passes.range_kernels(A, t)
        kernels.evaluate(mesh.points, a, b, A.cptr, A.cnodes, q, ok)
        if e is not None:
            kernels.evaluate_energy(mesh.points, a, b, A.cptr, A.cnodes, e)
    return {
        name: CellQuality(q[a:b], ok[a:b], None if e is None else e[a:b], A.global_ids[a:b])
        for name, (a, b) in A.ranges_by_name.items()
    }


def left_handed_blocks(mesh: Mesh, candidates: Iterable[int] | None = None) -> list[int]:
    """Indices of the blocks of table types in which every cell has negative volume.

    Such a block was written in the mirrored node order (``smooth_mesh(reorient=True)``
    flips it). ``candidates``: the blocks to look at (default all); callers that know
    which blocks hold invalid cells pass those, since only they can be left-handed.
    NumPy only (``Mesh.block_volumes``).
    """
    blocks = range(len(mesh.blocks)) if candidates is None else candidates
    return [
        i
        for i in blocks
        if mesh.blocks[i].type in CELL_TYPES
        and len(mesh.blocks[i])
        and (mesh.block_volumes(i) < 0).all()
    ]


def mirror_blocks(mesh: Mesh, blocks: Iterable[int]) -> Mesh:
    """``mesh`` with the cells of the table-type blocks ``blocks`` in the mirrored node order
    (:meth:`CellType.mirrored <hepsmooth.elements.cells.CellType.mirrored>`): how
    left-handed blocks (:func:`left_handed_blocks`) are flipped, by ``smooth_mesh(reorient=True)``
    and by the VTK reader for writers known to mirror."""
    out = list(mesh.blocks)
    for i in blocks:
        b = out[i]
        out[i] = CellBlock(b.type, CELL_TYPES[b.type].mirrored(b.cells))
    return mesh.with_blocks(out)


def blocks_with_invalid_cells(mesh: Mesh, valid: np.ndarray, global_ids: np.ndarray) -> list[int]:
    """The blocks holding a cell that is not ``valid`` (``valid``/``global_ids`` per internal
    cell, as ``MeshArrays`` orders them)."""
    bad = global_ids[~valid]
    return sorted(set(np.searchsorted(mesh.block_offsets(), bad, side="right") - 1))
