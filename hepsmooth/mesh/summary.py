"""A mesh's quality summary: what ``hepsmooth quality`` prints, as plain numbers.

Per cell type the statistics of :meth:`~hepsmooth.mesh.results.CellQuality.stats` and a
histogram of the normalized quality, the left-handed blocks, the types not measured,
the degenerate (collapsed) cells and the boundary conformity check, in one dict of
Python and NumPy values (``hepsmooth quality --json`` prints it with the file's name).
:func:`metric_summary` does the same for the solver metrics of
:mod:`hepsmooth.mesh.metrics` (``hepsmooth quality --metric``), with the results of
requirements on them (``--require``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from ..elements.cells import CELL_TYPES, TYPE_NAMES, is_polyhedron
from ..errors import InputError
from .collapsed import degenerate_cells, describe_degenerate
from .metrics import (
    METRICS,
    Metric,
    MetricCache,
    Requirement,
    cell_metrics,
    check_metrics,
    parse_requirements,
)
from .metrics.registry import table_cells
from .model import Mesh
from .options import check_kind
from .quality import cell_quality, left_handed_blocks
from .surface import conformity as check_conformity
from .targets import cell_targets

#: The ``stage`` text of the conformity check (the command line adds how to skip it).
CONFORMITY_STAGE = "checking the boundary surface and volumes"


def histogram_counts(values: np.ndarray, bins: int) -> dict[str, list]:
    """``{"edges": [...], "counts": [...]}``: ``bins`` equal bins over ``[0, 1]`` of
    ``values`` clipped to that range (edges rounded to 12 digits: 0.3, not
    0.30000000000000004)."""
    counts, edges = np.histogram(np.clip(values, 0.0, 1.0), bins=bins, range=(0.0, 1.0))
    return {"edges": np.round(edges, 12).tolist(), "counts": counts.tolist()}


def _not_measured(mesh: Any, per_type: dict) -> list[str]:
    """Block types holding a cell that no entry of ``per_type`` measured."""
    measured = np.zeros(mesh.num_cells, dtype=bool)
    for cq in per_type.values():
        measured[cq.cells] = True
    off = mesh.block_offsets()
    return sorted({b.type for i, b in enumerate(mesh.blocks)
                   if not measured[off[i] : off[i + 1]].all()})  # fmt: skip


def quality_summary(
    mesh: Any,
    bins: int = 10,
    conformity: bool = True,
    stage: Callable[[str], None] | None = None,
    target: str = "regular",
    target_field: str | None = None,
) -> dict[str, Any]:
    """The quality summary of the :class:`~hepsmooth.mesh.model.Mesh` ``mesh``: what
    ``hepsmooth quality`` reports.

    Returns a dict with

    * ``"types"``: per measured cell type the fields of
      :class:`~hepsmooth.mesh.results.TypeStats` and ``"histogram"`` (see
      :func:`histogram_counts`, ``bins`` bins of the normalized quality);
    * ``"left_handed_blocks"``: ``{"block", "type", "cells"}`` of each block whose every
      cell is inverted (``smooth_mesh(reorient=True)`` flips them);
    * ``"not_measured"``: the sorted names of the block types with a cell passed through
      (general polyhedra are measured under ``"polyhedron"``, whatever their block's
      ``polyhedron<k>`` name);
    * ``"degenerate"``: ``None``, or ``{"count", "cells", "text"}`` of the collapsed cells;
    * ``"conformity"``: ``None`` with ``conformity=False`` (the slow, memory-hungry part),
      else the fields of :func:`~hepsmooth.mesh.surface.conformity`'s result with
      ``"relative_difference"`` and ``"conforming"``.

    * ``"surface"``: for a mesh of polygons only (docs/spec.md §4.12), what
      :func:`surface_summary` gives (its ``"conformity"`` is then None), else None.
    * ``"target"``: what the quality is measured against (``target``/``target_field`` as in
      :func:`~hepsmooth.mesh.quality.cell_quality`, made from ``mesh`` itself).

    ``stage(text)``, if given, is called as each phase starts (the command line prints it
    for large meshes).
    """
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise InputError(f"bins must be a whole number >= 1, got {bins!r}")
    if stage is not None:
        stage(f"measuring {mesh.num_cells} cells")
    kind = check_kind(target, target_field)
    targets = None if kind == "regular" else cell_targets(mesh, kind, target_field)
    per_type = cell_quality(mesh, target=targets)
    suspects = [  # only blocks of a type with invalid cells can be left-handed
        i
        for i, b in enumerate(mesh.blocks)
        if b.type in per_type and not per_type[b.type].valid.all()
    ]
    data: dict[str, Any] = {
        "types": {
            name: {
                **dataclasses.asdict(cq.stats()),
                "histogram": histogram_counts(cq.quality, bins),
            }
            for name, cq in per_type.items()
        },
        "left_handed_blocks": [
            {"block": i, "type": mesh.blocks[i].type, "cells": len(mesh.blocks[i])}
            for i in left_handed_blocks(mesh, suspects)
        ],
        "not_measured": _not_measured(mesh, per_type),
        "degenerate": None,
        "conformity": None,
        "target": "regular" if targets is None else targets.kind,
    }
    degenerate = degenerate_cells(mesh)
    if len(degenerate):  # collapsed cells that are no cell type: invalid, but not tangled
        data["degenerate"] = {"count": len(degenerate), "cells": degenerate,
                              "text": describe_degenerate(mesh, degenerate)}  # fmt: skip
    polygons = polygon_run_cells(mesh)
    data["surface"] = None if polygons is None else surface_summary(mesh, polygons)
    if conformity and polygons is None:
        if stage is not None:
            stage(CONFORMITY_STAGE)
        c = check_conformity(mesh)
        data["conformity"] = {
            **dataclasses.asdict(c),
            "relative_difference": c.relative_difference,
            "conforming": c.ok(),
        }
    return data


def polygon_run_cells(mesh: Mesh) -> Any:
    """The polygons of a mesh whose runs are polygon runs (docs/spec.md §4.12), else None."""
    from .arrays import kernel_arrays

    return kernel_arrays(mesh).polygons


def surface_summary(mesh: Mesh, polygons: Any) -> dict[str, Any]:
    """A polygon mesh's shape in ``quality``'s summary (``"surface"``): ``planar``, ``closed``
    (no rim), ``rim_edges``, total ``area`` and, closed, the ``enclosed_volume``."""
    from .polygonal import area_and_volume, rim_edges

    area, volume = area_and_volume(mesh.points, polygons)
    return {
        "planar": polygons.plane is not None,
        "closed": volume is not None,
        "rim_edges": len(rim_edges(polygons)),
        "area": area,
        "enclosed_volume": volume,
    }


# --- solver metrics (docs/spec.md §9.4) ---------------------------------------------------

#: How many failing cell ids a requirement's result lists (the text line and the JSON).
FAILING_CELLS_SHOWN = 10


def metric_types(mesh: Mesh, cache: MetricCache | None = None) -> dict[str, np.ndarray]:
    """The global cell ids of each cell type, grouped as the quality table groups them:
    ``{type: (M,) int64}``, the cell table's types in its order (collapsed cells and
    polyhedra that are a table type, an OpenFOAM case's hexahedra, under the type they
    are: :func:`~hepsmooth.mesh.arrays.cells_by_type`), then ``"polyhedron"`` (the other
    polyhedra), then the other block types (surface cells) as they appear. ``cache``: the
    metrics' :class:`~hepsmooth.mesh.metrics.MetricCache` of ``mesh``, whose recognised cells
    are reused."""
    groups: dict[str, list[np.ndarray]] = {}
    table = table_cells(MetricCache(mesh) if cache is None else cache)
    placed = np.zeros(mesh.num_cells, dtype=bool)
    for t, (_, ids) in table.items():
        groups[TYPE_NAMES[t]] = list(ids)
        for part in ids:
            placed[part] = True
    offsets = mesh.block_offsets()
    for i, b in enumerate(mesh.blocks):
        rest = np.arange(offsets[i], offsets[i + 1])
        rest = rest[~placed[rest]]
        if len(rest):
            name = "polyhedron" if is_polyhedron(b.type) else b.type
            groups.setdefault(name, []).append(rest)
    order = [*CELL_TYPES, "polyhedron"]
    names = sorted(groups, key=lambda n: order.index(n) if n in order else len(order))
    return {n: np.sort(np.concatenate(groups[n])).astype(np.int64) for n in names}


def metric_range(values: np.ndarray, metric: Metric) -> tuple[float, float] | None:
    """The histogram range of a metric: ``[0, 1]`` for a metric whose ideal is 1 when every
    finite value lies in it (its natural range), else the finite values' observed range
    (widened around a single value); None when no value is finite."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if not v.size:
        return None
    lo, hi = float(v.min()), float(v.max())
    if metric.ideal == 1.0 and lo >= 0.0 and hi <= 1.0:
        return 0.0, 1.0
    if lo == hi:
        half = 0.5 if lo == 0.0 else 0.05 * abs(lo)
        return lo - half, hi + half
    return lo, hi


def _type_record(values: np.ndarray, bins: int | None, span: tuple[float, float] | None):
    """``cells``, ``count`` (defined), ``infinite``, ``min``/``mean``/``max`` of the finite
    values (None without one) and ``histogram`` (None without ``bins`` or a defined value)."""
    defined = values[~np.isnan(values)]
    finite = defined[np.isfinite(defined)]
    out: dict[str, Any] = {
        "cells": len(values),
        "count": len(defined),
        "infinite": len(defined) - len(finite),
        "min": float(finite.min()) if finite.size else None,
        "mean": float(finite.mean()) if finite.size else None,
        "max": float(finite.max()) if finite.size else None,
        "histogram": None,
    }
    if bins is not None and span is not None and finite.size:
        counts, edges = np.histogram(finite, bins=bins, range=span)
        if span == (0.0, 1.0):  # 0.3, not 0.30000000000000004 (an observed range stays exact)
            edges = np.round(edges, 12)
        out["histogram"] = {"edges": edges.tolist(), "counts": counts.tolist()}
    return out


def requirement_result(
    requirement: Requirement, values: np.ndarray, shown: int = FAILING_CELLS_SHOWN
) -> dict[str, Any]:
    """Whether every cell meets ``requirement``, from its metric's ``values`` (global order).

    Returns ``{"requirement", "metric", "op", "bound", "ok", "failing", "defined", "worst",
    "worst_cell", "cells"}``: ``failing`` cells break it (of ``defined``, those where the
    metric is not NaN), ``cells`` the first ``shown`` of them (global ids, ascending),
    ``worst`` the value farthest on the failing side over the defined cells (the largest
    for ``<``/``<=``, the smallest for ``>``/``>=``; a failing value whenever one fails)
    at ``worst_cell``, both None when no cell defines the metric.

    Examples
    --------
    >>> import numpy as np
    >>> from hepsmooth.mesh.metrics import parse_requirements
    >>> from hepsmooth.mesh.summary import requirement_result
    >>> r = requirement_result(parse_requirements("quality>=0.5")[0],
    ...                        np.array([0.9, 0.3, np.nan, 0.4]))
    >>> r["ok"], r["failing"], r["cells"], r["worst"], r["worst_cell"]
    (False, 2, [1, 3], 0.3, 1)
    """
    v = np.asarray(values, dtype=np.float64)
    failing = requirement.failing(v)
    defined = int(np.count_nonzero(~np.isnan(v)))
    worst = worst_cell = None
    if defined:
        worst_cell = int(np.nanargmax(v) if requirement.op in ("<", "<=") else np.nanargmin(v))
        worst = float(v[worst_cell])
    return {
        "requirement": str(requirement),
        "metric": requirement.metric,
        "op": requirement.op,
        "bound": requirement.bound,
        "ok": not len(failing),
        "failing": len(failing),
        "defined": defined,
        "worst": worst,
        "worst_cell": worst_cell,
        "cells": failing[:shown].tolist(),
    }


def metric_summary(
    mesh: Mesh,
    names: str | Iterable[str] = (),
    bins: int | None = 10,
    requirements: str | Iterable[Requirement] = (),
    target: Any = None,
) -> dict[str, Any]:
    """The solver metrics ``names`` of ``mesh`` per cell type, and the ``requirements`` on
    them: what ``hepsmooth quality --metric/--require`` reports. ``target``: what the
    ``quality`` metric measures each cell against (``MetricCache.target``; None: regular).

    ``names``: metric names (a list, or one comma-separated string); ``requirements``:
    :class:`~hepsmooth.mesh.metrics.Requirement` values or their text
    (``"non-orthogonality<=65,scaled-jacobian>=0.2"``), whose metrics are computed too;
    ``bins``: histogram bins per type (None: no histograms). Returns

    * ``"metrics"``: ``{name: {"title", "unit", "better", "ideal", "range", "types"}}``, the
      registry's fields of the metric, ``range``: the histogram range of
      :func:`metric_range`, exact (None when no value is finite), ``types``: per cell type of
      :func:`metric_types` ``{"cells", "count", "infinite", "min", "mean", "max",
      "histogram"}``: the type's cells, those where the metric is defined (not NaN), the
      infinite ones among them, the statistics of the finite values and ``bins`` bins over
      ``range`` (``{"edges", "counts"}``); ``count`` 0 (min/mean/max and histogram None):
      the metric is not defined for the type;
    * ``"requirements"``: one :func:`requirement_result` per requirement, in order.

    Raises
    ------
    InputError
        An unknown metric name, an unreadable requirement, neither a name nor a
        requirement, or ``bins`` not a whole number >= 1.

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.mesh.summary import metric_summary
    >>> s = metric_summary(hs.honeycomb(1, 1, 1), "quality", bins=2, requirements="energy<1")
    >>> t = s["metrics"]["quality"]["types"]["pyramid"]
    >>> t["count"], round(t["min"], 4), t["histogram"]
    (6, 0.8618, {'edges': [0.0, 0.5, 1.0], 'counts': [0, 6]})
    >>> s["requirements"][0]["ok"], list(s["metrics"])
    (True, ['quality', 'energy'])
    """
    if bins is not None and (
        isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1
    ):
        raise InputError(f"bins must be a whole number >= 1, got {bins!r}")
    if isinstance(requirements, str):
        requirements = parse_requirements(requirements)
    requirements = list(requirements)
    listed = [names] if isinstance(names, str) else list(names)
    named = [n for text in listed for n in text.split(",")]
    wanted = check_metrics([*named, *(r.metric for r in requirements)])
    cache = MetricCache(mesh, target=target)
    values = cell_metrics(mesh, wanted, cache)
    types = metric_types(mesh, cache)
    metrics = {}
    for name in wanted:
        m = METRICS[name]
        span = metric_range(values[name], m)
        metrics[name] = {
            "title": m.title,
            "unit": m.unit,
            "better": m.better,
            "ideal": m.ideal,
            "range": None if span is None else list(span),
            "types": {t: _type_record(values[name][ids], bins, span) for t, ids in types.items()},
        }
    return {
        "metrics": metrics,
        "requirements": [requirement_result(r, values[r.metric]) for r in requirements],
    }
