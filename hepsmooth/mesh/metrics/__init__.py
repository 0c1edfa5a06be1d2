"""Per-cell quality metrics by name: the measures solvers check (docs/spec.md §9).

One :class:`Metric` entry per measure, registered by the module that computes it
(:mod:`.shape`: hepsmooth's own normalized quality; Verdict's element metrics and the
finite-volume metrics of OpenFOAM and Fluent in their own modules). Every metric gives
one value per cell of the mesh, in the mesh's global cell order, NaN for the cells it
is not defined for (surface cells, or a Verdict metric on a polyhedron).
:func:`cell_metrics` computes several at once, sharing what they have in common (the
face table, face and cell centres) through a :class:`MetricCache`.

:class:`Requirement` is one bound (``"non-orthogonality<=65"``), :func:`parse_requirements`
reads a comma-separated list of them, and :meth:`Requirement.failing` names the cells
that break it: what ``hepsmooth quality --require`` gates on.
"""

from __future__ import annotations

# Each module registers its metrics; the registry lists them in import order (the command
# line's "known: ..."): hepsmooth's own first, then the finite-volume ones, then Verdict's.
# isort: off
from . import shape  # noqa: F401
from . import finite_volume  # noqa: F401
from . import verdict  # noqa: F401

# isort: on
from .registry import (
    METRICS,
    Metric,
    MetricCache,
    Requirement,
    cell_metrics,
    check_metrics,
    parse_requirements,
    register_metric,
)

__all__ = [
    "METRICS",
    "Metric",
    "MetricCache",
    "Requirement",
    "cell_metrics",
    "check_metrics",
    "parse_requirements",
    "register_metric",
]
