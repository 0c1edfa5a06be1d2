"""The metric registry: names, requirements and the cells that fail them."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.errors import InputError
from hepsmooth.mesh.metrics import METRICS, cell_metrics, check_metrics, parse_requirements


def test_the_quality_metric_is_cell_quality_in_cell_order():
    mesh = hs.honeycomb(2, 2, 1, distort=0.2)
    got = cell_metrics(mesh, ["quality", "energy"])
    for q in hs.cell_quality(mesh).values():
        np.testing.assert_array_equal(got["quality"][q.cells], q.quality)
        np.testing.assert_array_equal(got["energy"][q.cells], q.energy)
    assert not np.isnan(got["quality"]).any()


def test_every_metric_says_what_it_is():
    for name, m in METRICS.items():
        assert m.name == name and m.title and m.source and m.better in ("higher", "lower")


@pytest.mark.parametrize("names", ["", " , ", "quality,bogus", ["nope"]])
def test_unknown_or_no_metric_is_refused_with_the_known_names(names):
    with pytest.raises(InputError, match="quality"):
        check_metrics(names)


@pytest.mark.parametrize("text", ["quality", "quality=0.2", "quality<=x", "quality<=nan",
                                  "quality>=0.2,", "bogus>=1"])  # fmt: skip
def test_a_requirement_that_cannot_be_read_is_refused(text):
    with pytest.raises(InputError):
        parse_requirements(text)


def test_requirements_name_the_failing_cells_and_skip_undefined_ones():
    low, high = parse_requirements("quality>=0.5,energy<0.4")
    values = np.array([0.4, 0.5, np.nan, 0.9])
    np.testing.assert_array_equal(low.failing(values), [0])
    np.testing.assert_array_equal(high.failing(np.array([0.4, 0.39, np.nan])), [0])
    assert str(low) == "quality>=0.5" and str(high) == "energy<0.4"
