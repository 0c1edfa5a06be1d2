"""Verdict's element metrics as mesh metrics (docs/spec.md §9.2): the values VTK's
``vtkMeshQuality`` gives tets, pyramids, wedges and hexahedra.

The cells of the four types are found once per :class:`~.registry.MetricCache` (shared by
every Verdict metric) by the recogniser the smoother uses: each block's cells, the
collapsed cells of any table type that are one of the four (a hexahedron ``(0, 1, 2, 2, 4,
5, 6, 6)`` is measured as the wedge it is, as ``cell_quality`` measures it), and the
polyhedra that are one of them (an OpenFOAM case's cells, positively oriented, in VTK's
node order). Every other cell (heptahedra and the other table types, general polyhedra,
surface cells) and every (type, metric) pair Verdict does not define get NaN. The
kernels: :mod:`hepsmooth.kernels.metrics.verdict`.
"""

from __future__ import annotations

import numpy as np

from ...elements.cells import TYPE_NAMES
from ...kernels.metrics.verdict import DEFINED, element_metrics
from .registry import Metric, MetricCache, register_metric, table_cells

#: The cell types Verdict measures.
VERDICT_TYPES = ("tetra", "pyramid", "wedge", "hexahedron")


def verdict_cells(per_type: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{type: (global cell ids (M,), node lists (M, k))}`` of the cells Verdict measures,
    found by the one recogniser (:func:`~hepsmooth.mesh.arrays.cells_by_type`): cells of the
    four types, collapsed cells and polyhedra (an OpenFOAM case's hexahedra) under the type
    they really are; ids ascending within a type. ``per_type``: :func:`.registry.table_cells`."""
    out = {}
    for t, (cells, ids) in per_type.items():
        name = TYPE_NAMES[t]
        if name not in VERDICT_TYPES:
            continue
        ids, cells = np.concatenate(ids).astype(np.int64), np.concatenate(cells)
        order = np.argsort(ids, kind="stable")
        out[name] = (ids[order], np.ascontiguousarray(cells[order]))
    return out


def verdict_metric(cache: MetricCache, name: str) -> np.ndarray:
    """Verdict's ``name`` of every cell of ``cache.mesh`` in global cell order (float64), NaN
    where it is not defined."""
    cells = cache.shared("verdict_cells", lambda mesh: verdict_cells(table_cells(cache)))
    out = np.full(cache.mesh.num_cells, np.nan)
    points = np.asarray(cache.mesh.points, dtype=np.float64)
    for t, (ids, nodes) in cells.items():
        if name in DEFINED[t]:
            out[ids] = element_metrics(t, points, nodes, [name])[0]
    return out


def _register(name, title, better, unit, source, ideal=None):
    register_metric(
        Metric(name, title, better, unit, source, lambda cache: verdict_metric(cache, name), ideal)
    )


_V = "Verdict (VTK 9.7 vtkMeshQuality): "
_register("scaled-jacobian", "scaled Jacobian", "higher", "",
          _V + "{tet,pyramid,wedge,hex}_scaled_jacobian", 1.0)  # fmt: skip
_register("shape", "shape", "higher", "", _V + "{tet,pyramid,wedge,hex}_shape", 1.0)
_register("condition", "condition number", "lower", "",
          _V + "{tet,wedge,hex}_condition", 1.0)  # fmt: skip
_register("aspect-ratio", "aspect ratio", "lower", "", _V + "tet_aspect_ratio", 1.0)
_register("skew", "skew", "lower", "", _V + "hex_skew", 0.0)
_register("edge-ratio", "edge ratio", "lower", "", _V + "{tet,wedge,hex}_edge_ratio", 1.0)
_register("volume", "volume", "higher", "length^3", _V + "{tet,pyramid,wedge,hex}_volume")
_register("equiangle-skew", "equiangle skewness", "lower", "",
          _V + "{tet,pyramid,wedge,hex}_equiangle_skew (Fluent's equiangle skewness)",
          0.0)  # fmt: skip
_register("jacobian", "Jacobian", "higher", "length^3",
          _V + "{tet,pyramid,wedge,hex}_jacobian")  # fmt: skip
