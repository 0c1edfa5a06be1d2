"""Sliding never flattens a cell, and combined GETMe never lowers the minimum quality
(docs/spec.md §4.3 "sliding floor", §4.5; issue 26 item 17).

The mesh is gmsh's (``hepsmooth.testing.gmsh_meshes.extruded_cylinder``: a disk in quads
extruded into 16 hexahedron layers) with its top face sheared by 20 % (every top node moved
by x += 0.2 z, a valid morph). Its curved side is faceted with bends far below the 30°
feature angle, and before the floor a node sliding there took the minimum quality from
0.220 to 0.041 (VTK's minimum scaled Jacobian from 0.200 to 0.0032). The checks are
hepsmooth's quality against the input's and VTK's scaled Jacobian of every cell.
"""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.testing import gmsh_meshes as gm

from ..helpers import vtk_scaled_jacobian


@pytest.fixture(scope="module")
def sheared():
    mesh = gm.extruded_cylinder(h=0.1, layers=16)
    P = mesh.points.copy()
    top = np.isclose(P[:, 2], P[:, 2].max())
    P[top, 0] += 0.2 * P[top, 2]
    return mesh.with_points(P)


def min_quality(mesh: hs.Mesh) -> float:
    return min(float(q.quality.min()) for q in hs.cell_quality(mesh).values())


@pytest.mark.parametrize("method", ["getme", "getme-simultaneous", "laplace"])
def test_sliding_keeps_the_minimum_quality(sheared, method):
    start = min_quality(sheared)
    out, info = hs.smooth_mesh(sheared, method, boundary="slide", return_info=True)
    assert info.slid_nodes > 0 and info.max_slide > 0.0  # nodes do slide
    assert min_quality(out) >= start  # before the floor: 0.041 (getme) of 0.220
    assert min(float(sj.min()) for sj in vtk_scaled_jacobian(out).values()) > 0.0
    assert info.after["all"].mean > info.before["all"].mean


def test_combined_getme_falls_back_to_its_start(sheared):
    """Nothing slides here: the simultaneous phase lowers the minimum (to 0.10) and a
    sequential phase with too few, too small steps cannot win it back (0.211 < 0.220
    before); the sequential phase then runs again from the start, with the steps left
    (none: the start mesh comes back)."""
    start = min_quality(sheared)
    out, info = hs.smooth_mesh(sheared, "getme", sequential_relaxation=1e-4, max_steps=1000,
                               return_info=True)  # fmt: skip
    assert min_quality(out) >= start
    assert "restart" in info.history.phase
    assert info.history.phase[info.history.kept] == "restart"
    np.testing.assert_array_equal(out.points, sheared.points)
    assert info.sequential_steps == 1000
