"""The metric registry: :class:`Metric`, :data:`METRICS`, requirements (see the package)."""

from __future__ import annotations

import operator
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import InputError
from ..model import Mesh


@dataclass
class MetricCache:
    """What several metrics of one mesh share, computed once: ``shared(key, make)``.
    ``target``: what the ``quality`` metric measures each cell against (None: the regular
    cell; a target kind or :class:`~hepsmooth.mesh.targets.CellTargets`, as
    :func:`~hepsmooth.mesh.quality.cell_quality` takes them)."""

    mesh: Mesh
    values: dict[str, Any] = field(default_factory=dict)
    target: Any = None

    def shared(self, key: str, make: Callable[[Mesh], Any]) -> Any:
        """``make(mesh)``, computed on the first call for ``key`` only."""
        if key not in self.values:
            self.values[key] = make(self.mesh)
        return self.values[key]


@dataclass(frozen=True)
class Metric:
    """A per-cell quality metric.

    ``name``: the command-line name (``"scaled-jacobian"``); ``title``: for tables;
    ``better``: ``"higher"`` or ``"lower"``; ``unit``: ``""`` when dimensionless;
    ``source``: the definition it follows; ``compute(cache) -> (num_cells,)`` float64, NaN
    where the metric is not defined; ``ideal``: the value of the ideal cell, if any.
    """

    name: str
    title: str
    better: str
    unit: str
    source: str
    compute: Callable[[MetricCache], np.ndarray]
    ideal: float | None = None

    def __post_init__(self) -> None:
        if self.better not in ("higher", "lower"):
            raise ValueError(f"Metric.better is 'higher' or 'lower', got {self.better!r}")


#: Every registered metric, by name, in registration order.
METRICS: dict[str, Metric] = {}


def register_metric(metric: Metric) -> Metric:
    """Add ``metric`` under its name (a name registered twice is a programming error)."""
    if metric.name in METRICS:
        raise ValueError(f"a metric named {metric.name!r} is registered already")
    METRICS[metric.name] = metric
    return metric


def check_metrics(names: str | Iterable[str]) -> tuple[str, ...]:
    """``names`` (a list, or one comma-separated string) as a tuple of known metric names.

    Raises
    ------
    InputError
        A name is not a registered metric, or none is given.
    """
    if isinstance(names, str):
        names = names.split(",")
    out = tuple(dict.fromkeys(n.strip() for n in names if n.strip()))
    if not out:
        raise InputError(f"name at least one metric; known: {', '.join(METRICS)}")
    unknown = [n for n in out if n not in METRICS]
    if unknown:
        raise InputError(f"unknown metric {unknown[0]!r}; known: {', '.join(METRICS)}")
    return out


def table_cells(cache: MetricCache) -> dict:
    """The cells of ``cache.mesh`` that are table types, found once per cache by the one
    recogniser (:func:`hepsmooth.mesh.arrays.cells_by_type`: collapsed cells and polyhedra
    under the type they are), ``{type index: (node lists, global ids)}``; recognising an
    OpenFOAM case's polyhedra costs seconds per 10⁶ cells, so the metrics and their report
    share it."""
    from ..arrays import cells_by_type

    return cache.shared("table_cells", lambda mesh: cells_by_type(mesh, want_general=False)[0])


def cell_metrics(
    mesh: Mesh, names: str | Iterable[str], cache: MetricCache | None = None
) -> dict[str, np.ndarray]:
    """The metrics ``names`` of every cell of ``mesh``: ``{name: (num_cells,) float64}``.

    Values follow the mesh's global cell order (its blocks in order); NaN where a metric is
    not defined. The metrics share their common parts (one :class:`MetricCache`; pass
    ``cache`` to share them with the caller too).

    Examples
    --------
    >>> import hepsmooth as hs
    >>> from hepsmooth.mesh.metrics import cell_metrics
    >>> q = cell_metrics(hs.honeycomb(1, 1, 1), "quality")["quality"]
    >>> q.shape, round(float(q.min()), 6)
    ((7,), 0.861774)
    """
    cache = MetricCache(mesh) if cache is None else cache
    return {
        n: np.asarray(METRICS[n].compute(cache), dtype=np.float64) for n in check_metrics(names)
    }


_OPERATORS = {"<=": operator.le, ">=": operator.ge, "<": operator.lt, ">": operator.gt}
_REQUIREMENT = re.compile(r"^\s*([a-z][a-z0-9-]*)\s*(<=|>=|<|>)\s*([^\s<>=]+)\s*$")


@dataclass(frozen=True)
class Requirement:
    """A bound on a metric every cell must meet: ``metric op bound`` (``op``: ``<=``,
    ``>=``, ``<``, ``>``). Cells where the metric is NaN (not defined) do not fail it."""

    metric: str
    op: str
    bound: float

    def __str__(self) -> str:
        return f"{self.metric}{self.op}{self.bound:g}"

    def failing(self, values: np.ndarray) -> np.ndarray:
        """Indices of the cells whose ``values`` break the bound, ascending."""
        v = np.asarray(values, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            ok = _OPERATORS[self.op](v, self.bound) | np.isnan(v)
        return np.flatnonzero(~ok)


def parse_requirements(text: str) -> list[Requirement]:
    """``"non-orthogonality<=65,scaled-jacobian>=0.2"`` as :class:`Requirement` values.

    Raises
    ------
    InputError
        A term is not ``NAME OP NUMBER``, names an unknown metric, or the text is empty.

    Examples
    --------
    >>> from hepsmooth.mesh.metrics import parse_requirements
    >>> [str(r) for r in parse_requirements("quality>=0.2, quality<1.5")]
    ['quality>=0.2', 'quality<1.5']
    """
    out = []
    for term in text.split(","):
        m = _REQUIREMENT.match(term)
        try:
            bound = float(m.group(3)) if m else np.nan
        except ValueError:
            bound = np.nan
        if m is None or not np.isfinite(bound):
            raise InputError(
                f"cannot read the requirement {term.strip()!r}: expected NAME<=NUMBER, "
                "NAME>=NUMBER, NAME<NUMBER or NAME>NUMBER (e.g. non-orthogonality<=65)"
            )
        check_metrics([m.group(1)])
        out.append(Requirement(m.group(1), m.group(2), bound))
    return out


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
