"""``mesquite_smoothing.py`` on tiny gmsh meshes (``--bench-smoke`` too: a few seconds).

Mesquite runs only where its driver is given (``MESQUITE_DRIVER``,
``benchmarks/mesquite/README.md``); without it the section has hepsmooth's rows only.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gmsh")

import mesquite_smoothing as ms

from hepsmooth.elements.cells import CELL_TYPES
from hepsmooth.testing import reference_mesh as rm


def _ideal(cell_type: str) -> np.ndarray:
    return {
        "tetra": np.array([[0, 0, 0], [1, 0, 0], [0.5, 3**0.5 / 2, 0],
                           [0.5, 3**0.5 / 6, (2 / 3) ** 0.5]]),
        "pyramid": np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]]),
        "wedge": np.array([[0, 0, 0], [1, 0, 0], [0.5, 3**0.5 / 2, 0], [0, 0, 1], [1, 0, 1],
                           [0.5, 3**0.5 / 2, 1]]),
        "hexahedron": np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1],
                                [1, 0, 1], [1, 1, 1], [0, 1, 1]]),
    }[cell_type].astype(float)  # fmt: skip


@pytest.mark.parametrize("cell_type", ["tetra", "pyramid", "wedge", "hexahedron"])
def test_inverse_mean_ratio_is_one_on_the_ideal_cell_and_invariant(cell_type):
    X = _ideal(cell_type)  # hepsmooth's node order: valid by its reference too
    assert rm.quality(X[None], cell_type)[1].all()
    cells = np.arange(len(X))[None]
    v, ok = ms.inverse_mean_ratio(X, cells, cell_type)
    assert ok.all() and v[0] == pytest.approx(1.0, abs=1e-12)
    rot = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    rot *= np.sign(np.linalg.det(rot))
    v2, _ = ms.inverse_mean_ratio(3.0 * X @ rot.T + 1.0, cells, cell_type)
    assert v2[0] == pytest.approx(1.0, abs=1e-12)
    stretched, _ = ms.inverse_mean_ratio(X * [1, 1, 3], cells, cell_type)
    assert stretched[0] > 1.05
    flipped, ok = ms.inverse_mean_ratio(X * [1, 1, -1], cells, cell_type)
    assert not ok.any() and np.isnan(flipped).all()
    assert CELL_TYPES[cell_type].num_nodes == len(X)


def test_tet_inverse_mean_ratio_is_one_over_vtk_shape():
    from hepsmooth.testing import gmsh_meshes as gm
    from hepsmooth.testing.vtk_oracle import vtk_quality

    mesh = gm.tet_sphere(h=0.4)
    v, ok = ms.inverse_mean_ratio(mesh.points, mesh.cells("tetra"), "tetra")
    shape = vtk_quality(mesh, "Shape")["tetra"]
    assert ok.all()
    np.testing.assert_allclose(v, 1.0 / shape, rtol=1e-10)


def test_section_runs_on_tiny_meshes(tmp_path):
    driver = os.environ.get("MESQUITE_DRIVER")
    have = driver is not None and Path(driver).exists()
    output = tmp_path / "mesquite.md"
    assert ms.main(["--quick", "--threads", "1", "--output", str(output)]) == 0
    text = output.read_text(encoding="utf-8")
    rows = [r for r in text.splitlines() if r.startswith("| ")]
    tools = [r.split(" | ")[2] for r in rows[2:] if r.count(" | ") > 5]
    per_mesh = 1 + len(ms.METHODS) + (2 if have else 0)  # the input, the runs
    assert len(tools) == len(ms.QUICK_GMSH) * per_mesh, tools
    assert ("Mesquite shape" in tools) == have
    assert "Per-iteration overhead" in text
    assert "| 0 / VTK 0 |" in text  # every output valid by both counts
