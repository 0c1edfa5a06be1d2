"""Machine-readable reports (``--json``): the numbers of the text tables, as JSON objects.

One function per command; the text reports (:mod:`hepsmooth.cli.text`) print the same
numbers. NaN and infinity (a type with no cells, energies not measured) become ``null``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np


def _clean(x: Any) -> Any:
    """JSON-safe: NumPy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer, int)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    return x


def dumps(record: dict[str, Any]) -> str:
    """The record as indented JSON (NaN and inf as null)."""
    return json.dumps(_clean(record), indent=2, allow_nan=False)


def smooth_record(info: Any, output: str, metrics: dict | None = None) -> dict[str, Any]:
    """``hepsmooth smooth --json``: everything :class:`~hepsmooth.mesh.results.MeshInfo` holds;
    with ``--metric``/``--require`` also ``"metrics": {"before", "after"}`` (per metric
    :func:`~hepsmooth.mesh.summary.metric_summary`'s record, without histograms) and
    ``"requirements"`` (checked on the smoothed mesh)."""
    record = dataclasses.asdict(info)
    record["output"] = output
    if metrics is not None:
        record["metrics"] = {"before": metrics["before"], "after": metrics["after"]}
        record["requirements"] = metrics["requirements"]
    return record


def quality_record(data: dict[str, Any], path: str) -> dict[str, Any]:
    """``hepsmooth quality --json``: the numbers of
    :func:`~hepsmooth.mesh.summary.quality_summary` and the file's name; with
    ``--metric``/``--require`` also ``"metrics"`` and ``"requirements"`` of
    :func:`~hepsmooth.mesh.summary.metric_summary`."""
    return {"file": path, **data}


def _totals(mesh: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for b in mesh.blocks:
        out[b.type] = out.get(b.type, 0) + len(b)
    return out


def info_record(obj: Any, path: str) -> dict[str, Any]:
    """``hepsmooth info --json``: sizes, blocks, data arrays (names, shapes, dtypes)."""
    if not hasattr(obj, "points"):  # a batch (NumPy, or dask for a .zarr)
        return {"file": path, "batch": {"shape": list(obj.shape), "dtype": str(obj.dtype)}}

    def arrays(data: dict[str, Any]) -> dict[str, Any]:
        return {
            k: {"shape": list(np.asarray(v).shape), "dtype": str(np.asarray(v).dtype)}
            for k, v in data.items()
        }

    return {
        "file": path,
        "points": obj.num_points,
        "cells": obj.num_cells,
        "bounding_box": [obj.points.min(axis=0), obj.points.max(axis=0)]
        if obj.num_points
        else None,
        "blocks": [{"type": b.type, "cells": len(b)} for b in obj.blocks],
        "cell_types": _totals(obj),
        "point_data": arrays(obj.point_data),
        "cell_data": {k: [list(np.asarray(a).shape) for a in v] for k, v in obj.cell_data.items()},
        "field_data": arrays(obj.field_data),
        "file_info": dataclasses.asdict(obj.file_info) if obj.file_info else None,
    }
