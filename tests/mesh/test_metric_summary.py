"""hepsmooth.mesh.summary.metric_summary: the numbers of ``hepsmooth quality --metric``
and ``--require``, for any registered metric (issue 27)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.metrics import (
    METRICS,
    Metric,
    cell_metrics,
    parse_requirements,
    register_metric,
)
from hepsmooth.mesh.summary import (
    FAILING_CELLS_SHOWN,
    metric_range,
    metric_summary,
    metric_types,
    requirement_result,
)

from ..helpers import DATA
from ..metric_fixtures import RADIUS, node_radius, radius_metric


def _global_quality(mesh) -> np.ndarray:
    """Normalized quality in global cell order, from cell_quality (not the registry)."""
    q = np.full(mesh.num_cells, np.nan)
    for c in hs.cell_quality(mesh).values():
        q[c.cells] = c.quality
    return q


def test_per_type_numbers_are_those_of_cell_metrics(sample):
    s = metric_summary(sample, "quality,energy", bins=5)
    values = cell_metrics(sample, "quality,energy")
    assert list(s["metrics"]) == ["quality", "energy"] and s["requirements"] == []
    for name, m in s["metrics"].items():
        assert list(m["types"]) == list(hs.cell_quality(sample))  # the quality table's types
        assert (m["title"], m["better"], m["unit"]) == (
            METRICS[name].title, METRICS[name].better, METRICS[name].unit)  # fmt: skip
        for t, ids in metric_types(sample).items():
            v, r = values[name][ids], m["types"][t]
            assert r["cells"] == r["count"] == len(ids) == len(sample.cell_indices(t))
            assert r["infinite"] == 0
            assert (r["min"], r["max"]) == (v.min(), v.max())
            assert r["mean"] == pytest.approx(v.mean(), rel=1e-14)
            lo, hi = m["range"]
            assert r["histogram"]["counts"] == np.histogram(v, 5, (lo, hi))[0].tolist()
            assert len(r["histogram"]["edges"]) == 6 and sum(r["histogram"]["counts"]) == len(v)
    assert s["metrics"]["quality"]["range"] == [0.0, 1.0]  # ideal 1, values in [0, 1]
    e = values["energy"]
    assert s["metrics"]["energy"]["range"] == [e.min(), e.max()]


def test_a_type_the_metric_does_not_apply_to_is_not_defined(sample):
    mesh = hs.Mesh(sample.points, [*sample.blocks, hs.CellBlock("triangle", [[0, 1, 2]])])
    t = metric_summary(mesh, ["energy"])["metrics"]["energy"]["types"]["triangle"]
    assert t == {"cells": 1, "count": 0, "infinite": 0, "min": None, "mean": None,
                 "max": None, "histogram": None}  # fmt: skip


def test_polyhedra_are_one_type_and_every_cell_is_counted_once():
    mesh = hs.read(DATA / "dual_sphere.vtu")
    types = metric_types(mesh)
    assert len({b.type for b in mesh.blocks}) > 1 and list(types) == ["polyhedron"]
    assert np.array_equal(types["polyhedron"], np.arange(mesh.num_cells))
    t = metric_summary(mesh, "quality")["metrics"]["quality"]["types"]["polyhedron"]
    assert t["count"] == mesh.num_cells


def test_any_registered_metric_with_its_unit_and_direction(sample):
    with radius_metric():
        s = metric_summary(sample, RADIUS, bins=4, requirements=f"{RADIUS}<=1")
    assert RADIUS not in METRICS
    m = s["metrics"][RADIUS]
    assert (m["unit"], m["better"], m["ideal"]) == ("m", "lower", None)
    r = node_radius(sample)
    pyramids = r[sample.cell_indices("pyramid")]
    assert m["types"]["heptahedron"]["count"] == 0 and m["types"]["heptahedron"]["min"] is None
    assert m["types"]["pyramid"]["count"] == 864 and m["types"]["pyramid"]["max"] == pyramids.max()
    assert m["range"] == [pyramids.min(), pyramids.max()]
    (req,) = s["requirements"]
    fails = np.flatnonzero(r > 1)  # NaN (the heptahedra) never fails
    assert req["failing"] == len(fails) > 0 and req["defined"] == 864
    assert req["cells"] == fails[:FAILING_CELLS_SHOWN].tolist()
    assert req["worst"] == np.nanmax(r) and req["worst_cell"] == int(np.nanargmax(r))


def test_requirement_results_name_the_failing_cells(sample):
    q = _global_quality(sample)
    low, high = parse_requirements("quality>=0.6,quality>0.1")
    r = requirement_result(low, cell_metrics(sample, "quality")["quality"])
    expected = np.flatnonzero(q < 0.6)
    assert not r["ok"] and r["failing"] == len(expected) > FAILING_CELLS_SHOWN
    assert r["cells"] == expected[:FAILING_CELLS_SHOWN].tolist()
    assert r["worst"] == q.min() and r["worst_cell"] == int(np.argmin(q))
    r = requirement_result(high, q, shown=3)
    assert r["ok"] and r["failing"] == 0 and r["cells"] == [] and r["worst"] == q.min()
    r = requirement_result(high, np.full(4, np.nan))
    assert r["ok"] and r["defined"] == 0 and r["worst"] is None and r["worst_cell"] is None


def test_requirements_imply_their_metrics_and_keep_their_order(sample):
    s = metric_summary(sample, requirements="energy<0.8,quality>=0.2", bins=None)
    assert list(s["metrics"]) == ["energy", "quality"]
    assert [r["requirement"] for r in s["requirements"]] == ["energy<0.8", "quality>=0.2"]
    assert s["metrics"]["energy"]["types"]["pyramid"]["histogram"] is None  # bins=None


def test_infinite_values_are_counted_apart_and_ranges_widened(sample):
    values = np.ones(sample.num_cells)
    values[[3, 5]] = np.inf
    metric = Metric("test-infinite", "infinite", "lower", "", "tests", lambda c: values)
    register_metric(metric)
    try:
        s = metric_summary(sample, "test-infinite", bins=2)
    finally:
        METRICS.pop("test-infinite")
    t = s["metrics"]["test-infinite"]["types"]["heptahedron"]  # cells 0..143
    assert (t["count"], t["infinite"], t["min"], t["max"]) == (144, 2, 1.0, 1.0)
    assert s["metrics"]["test-infinite"]["range"] == [0.95, 1.05] and sum(
        t["histogram"]["counts"]) == 142  # fmt: skip
    assert metric_range(np.array([np.nan, np.inf]), metric) is None
    assert metric_range(np.zeros(3), metric) == (-0.5, 0.5)
    assert metric_range(np.array([0.2, 0.4]), METRICS["quality"]) == (0.0, 1.0)
    assert metric_range(np.array([-0.2, 0.4]), METRICS["quality"]) == (-0.2, 0.4)


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"names": "quality,nope"}, "unknown metric 'nope'"),
        ({"names": ""}, "name at least one metric"),
        ({"names": (), "requirements": "quality=>0.2"}, "cannot read the requirement"),
        ({"names": (), "requirements": "nope<1"}, "unknown metric 'nope'"),
        ({"names": "quality", "bins": 0}, "bins must be a whole number"),
    ],
)
def test_bad_input_is_an_input_error(sample, kw, words):
    with pytest.raises(hs.InputError, match=words):
        metric_summary(sample, **kw)
