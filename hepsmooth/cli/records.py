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


def smooth_record(info: Any, output: str) -> dict[str, Any]:
    """``hepsmooth smooth --json``: everything :class:`~hepsmooth.mesh.results.MeshInfo` holds."""
    record = dataclasses.asdict(info)
    record["output"] = output
    return record


def histogram_counts(values: np.ndarray, bins: int) -> dict[str, list]:
    counts, edges = np.histogram(np.clip(values, 0.0, 1.0), bins=bins, range=(0.0, 1.0))
    # rounded: the bin edges of [0, 1] print as 0.3, not 0.30000000000000004
    return {"edges": np.round(edges, 12).tolist(), "counts": counts.tolist()}


def quality_data(
    mesh: Any, bins: int = 10, conformity: bool = True, stage: Any = None
) -> dict[str, Any]:
    """The numbers of ``hepsmooth quality``: per type stats and histogram, left-handed
    blocks, unmeasured types, degenerate cells (``None`` when there are none) and (unless
    ``conformity=False``) the conformity check.
    ``stage(text)``, if given, is called as each phase starts (the CLI prints it)."""
    from ..mesh.collapsed import degenerate_cells, describe_degenerate
    from ..mesh.quality import cell_quality, left_handed_blocks
    from ..mesh.surface import conformity as check_conformity

    if stage is not None:
        stage(f"measuring {mesh.num_cells} cells")
    per_type = cell_quality(mesh)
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
        "not_measured": sorted({b.type for b in mesh.blocks if b.type not in per_type}),
        "degenerate": None,
        "conformity": None,
    }
    degenerate = degenerate_cells(mesh)
    if len(degenerate):  # collapsed cells that are no cell type: invalid, but not tangled
        data["degenerate"] = {"count": len(degenerate), "cells": degenerate,
                              "text": describe_degenerate(mesh, degenerate)}  # fmt: skip
    if conformity:
        if stage is not None:
            stage("checking the boundary surface and volumes (--no-conformity skips this)")
        c = check_conformity(mesh)
        data["conformity"] = {
            **dataclasses.asdict(c),
            "relative_difference": c.relative_difference,
            "conforming": c.ok(),
        }
    return data


def quality_record(data: dict[str, Any], path: str) -> dict[str, Any]:
    """``hepsmooth quality --json``: the :func:`quality_data` numbers."""
    return {"file": path, **data}


def info_record(obj: Any, path: str) -> dict[str, Any]:
    """``hepsmooth info --json``: sizes, blocks, data arrays (names, shapes, dtypes)."""
    if isinstance(obj, np.ndarray):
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
        "point_data": arrays(obj.point_data),
        "cell_data": {k: [list(np.asarray(a).shape) for a in v] for k, v in obj.cell_data.items()},
        "field_data": arrays(obj.field_data),
        "file_info": dataclasses.asdict(obj.file_info) if obj.file_info else None,
    }
