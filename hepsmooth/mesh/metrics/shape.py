"""hepsmooth's own measures as metrics: normalized quality and mean tet energy (§4.2, §2.2)."""

from __future__ import annotations

import numpy as np

from ..quality import cell_quality
from .registry import Metric, MetricCache, register_metric


def _per_cell(cache: MetricCache, field: str) -> np.ndarray:
    per_type = cache.shared(
        "cell_quality", lambda mesh: cell_quality(mesh, energy=True, target=cache.target)
    )
    out = np.full(cache.mesh.num_cells, np.nan)
    for q in per_type.values():
        out[q.cells] = getattr(q, field)
    return out


register_metric(
    Metric(
        "quality",
        "normalized quality",
        "higher",
        "",
        "hepsmooth: mean ratio / corner mean ratio against the regular cell, or the cell's"
        " target (docs/spec.md §4.2, §4.11)",
        lambda cache: _per_cell(cache, "quality"),
        ideal=1.0,
    )
)
register_metric(
    Metric(
        "energy",
        "mean tet energy",
        "lower",
        "",
        "hepsmooth: BDAMe energy over the decomposition tets (docs/spec.md §2.2)",
        lambda cache: _per_cell(cache, "energy"),
        ideal=1.0 / 3.0,
    )
)
