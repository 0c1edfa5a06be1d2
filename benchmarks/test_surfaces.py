"""``surfaces.py`` (issue 28) on its smallest meshes (``--quick``: a few seconds), and its
measures on known cells."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("gmsh")
pytest.importorskip("pyvista")

import surfaces as sf

from hepsmooth.testing import gmsh_meshes as gm


def test_quick_section_runs_the_peers_on_every_mesh(tmp_path):
    sec = sf.surfaces_section(type("Cfg", (), {"quick": True})(), tmp_path)  # no Mesquite files
    text = "\n".join(sec.markdown())
    assert sec.title == sf.TITLE
    for label, *_ in sf.PLANAR_CASES + sf.SURFACE_CASES:
        assert f"| {label} |" in text
    assert "gmsh Relocate2D, niter=10" in text and "pyvista smooth_taubin" in text
    # hepsmooth's rows once polygons are smoothed, the guard's note until then
    assert "hepsmooth getme," in text or "hepsmooth: not available yet" in text


def test_measures_on_ideal_cells():
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    tri = np.array([[0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0]])
    for points, t in ((square, "quad"), (tri, "triangle")):
        blocks = [(t, np.arange(len(points))[None])]
        v, ok = sf.imr_2d(points, blocks, np.array([0.0, 0.0, 1.0]))
        assert ok.all() and v[0] == pytest.approx(1.0)
        assert sf.vtk_shape(points, blocks)[0] == pytest.approx(1.0)
        flipped = points.copy()
        flipped[:, 1] *= -1
        assert sf.invalid_cells(flipped, points, blocks, planar=True) == 1
        assert sf.invalid_cells(points, points, blocks, planar=True) == 0


def test_reference_on_a_sphere_and_a_shrunk_copy():
    mesh = gm.surface_mesh("sphere", h=0.4)
    case = sf.Case("sphere", "surface", mesh, shape="sphere")
    ref = sf.Reference(case)
    same = ref.measure(mesh.points)
    assert same["invalid"] == 0 and same["facet"] < 1e-12 and abs(same["volume"]) < 1e-12
    shrunk = ref.measure(0.99 * mesh.points)
    assert shrunk["volume"] == pytest.approx(0.99**3 - 1)
    assert shrunk["cad"] == pytest.approx(0.01 / sf.diagonal(mesh.points), rel=1e-9)


def test_update_docs_replaces_its_own_section(tmp_path):
    doc = tmp_path / "benchmarks.md"
    doc.write_text("# B\n\n## Other\n\nx\n\n## Last\n\ny\n", encoding="utf-8")
    sec = sf.Section(sf.TITLE, ["first"])
    sf.update_docs(sec, doc)
    sf.update_docs(sf.Section(sf.TITLE, ["second"]), doc)
    text = doc.read_text(encoding="utf-8")
    assert text.count(f"## {sf.TITLE}") == 1 and "second" in text and "first" not in text
    assert "## Other\n\nx" in text and "## Last\n\ny" in text


def test_hepsmooth_rows_measure_every_method_and_boundary():
    mesh = gm.plate_with_holes_2d("mixed", h=0.3, jitter=0.2)
    case = sf.Case("plate", "planar", mesh)
    rows = sf.hepsmooth_rows(case)
    assert [r["tool"] for r in rows] == [
        f"hepsmooth {m}, boundary={b}" for b in ("hold", "slide") for m in sf.HEPSMOOTH_METHODS
    ]
    for r in rows:
        measured = sf.Reference(case).measure(r["points"])
        assert measured["invalid"] == 0 and measured["off_plane"] == 0
    held = sf.Reference(case).measure(rows[0]["points"])
    assert held["feature"] == 0  # the rim held


def test_polygon_throughput_runs():
    speed = sf.polygon_throughput(2_000, iterations=1)
    assert speed["cells"] > 1_000 and speed["iteration"] > 0 and speed["reference"] > 0
