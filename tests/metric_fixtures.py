"""A metric registered by the tests themselves, to show that the reports take any metric
of the registry: its unit, "lower is better", no ideal value, types it is not defined for."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.mesh.metrics import METRICS, Metric, register_metric

#: The test metric's name: the largest distance of a cell's nodes from their mean.
RADIUS = "test-node-radius"


def node_radius(mesh) -> np.ndarray:
    """Per cell, in global order, the largest distance of its nodes from their mean; NaN
    for heptahedra (so that one volume type has it "not defined") and non-table cells."""
    out = []
    for b in mesh.blocks:
        if b.type not in CELL_TYPES or b.type == "heptahedron":
            out.append(np.full(len(b), np.nan))
            continue
        X = mesh.points[np.asarray(b.cells)]
        out.append(np.linalg.norm(X - X.mean(axis=1, keepdims=True), axis=2).max(axis=1))
    return np.concatenate(out)


@contextlib.contextmanager
def radius_metric() -> Iterator[Metric]:
    """:data:`RADIUS` registered for the ``with`` block, removed after it."""

    def compute(cache):
        return node_radius(cache.mesh)

    metric = register_metric(Metric(RADIUS, "node radius", "lower", "m", "the tests", compute))
    try:
        yield metric
    finally:
        METRICS.pop(RADIUS, None)


__all__ = ["RADIUS", "node_radius", "radius_metric"]
