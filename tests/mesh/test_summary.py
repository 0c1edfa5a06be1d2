"""hepsmooth.mesh.summary.quality_summary: the numbers of ``hepsmooth quality``."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.summary import CONFORMITY_STAGE, histogram_counts, quality_summary

from ..helpers import DATA


def test_the_summary_has_the_numbers_of_cell_quality(sample):
    data = quality_summary(sample, bins=4)
    cq = hs.cell_quality(sample)
    assert list(data["types"]) == list(cq) == ["pyramid", "heptahedron"]
    for name, q in cq.items():
        t = data["types"][name]
        assert t["count"] == len(q.quality) and t["invalid"] == 0
        assert t["min"] == q.quality.min() and t["energy_max"] == q.stats().energy_max
        assert t["histogram"]["counts"] == np.histogram(q.quality, 4, (0.0, 1.0))[0].tolist()
    assert data["left_handed_blocks"] == [] and data["not_measured"] == []
    assert data["degenerate"] is None
    c = data["conformity"]
    assert c["watertight"] and c["conforming"] and c["relative_difference"] < 1e-9


def test_it_names_its_stages_and_skips_the_conformity_check(sample):
    seen = []
    quality_summary(sample, stage=seen.append)
    assert seen == ["measuring 1008 cells", CONFORMITY_STAGE]
    seen.clear()
    assert quality_summary(sample, conformity=False, stage=seen.append)["conformity"] is None
    assert seen == ["measuring 1008 cells"]


def test_left_handed_blocks_and_types_not_measured():
    X = hs.elements.regular_pyramid(4)
    mirrored = X * np.array([1.0, 1.0, -1.0])  # every cell of the block inverted
    mesh = hs.Mesh(
        np.vstack([X, mirrored + 5.0]),
        [hs.CellBlock("pyramid", [[0, 1, 2, 3, 4]]), hs.CellBlock("pyramid", [[5, 6, 7, 8, 9]]),
         hs.CellBlock("triangle", [[0, 1, 2]])],
    )  # fmt: skip
    data = quality_summary(mesh, conformity=False)
    assert data["types"]["pyramid"]["invalid"] == 1
    assert data["left_handed_blocks"] == [{"block": 1, "type": "pyramid", "cells": 1}]
    assert data["not_measured"] == ["triangle"]


def test_histogram_edges_are_rounded_and_values_clipped():
    h = histogram_counts(np.array([-0.5, 0.05, 0.31, 1.0, 2.0]), 10)
    assert h["edges"] == [round(0.1 * i, 1) for i in range(11)]
    assert h["counts"] == [2, 0, 0, 1, 0, 0, 0, 0, 0, 2]


@pytest.mark.parametrize("bins", [0, -3, 2.5, True])
def test_bins_must_be_a_whole_number_of_at_least_one(sample, bins):
    with pytest.raises(hs.InputError, match="bins must be a whole number >= 1"):
        quality_summary(sample, bins=bins)


def test_general_polyhedra_are_measured_whatever_their_block_name():
    # the shipped dual sphere: 13 polyhedron<k> blocks, all 92 cells measured (issue 26, 8)
    mesh = hs.read(DATA / "dual_sphere.vtu")
    assert len({b.type for b in mesh.blocks}) > 1
    data = quality_summary(mesh, conformity=False)
    assert data["not_measured"] == []
    assert data["types"]["polyhedron"]["count"] == mesh.num_cells
