"""The solver metrics and requirements in the HTML report of ``quality --report`` and
``smooth --report`` (issue 27)."""

from __future__ import annotations

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.mesh.summary import FAILING_CELLS_SHOWN, metric_summary
from hepsmooth.report.html import metrics_html

from ..helpers import SAMPLE, cli
from ..metric_fixtures import RADIUS, node_radius, radius_metric
from .test_html import Page, _parse

pytest.importorskip("pyvista")
pytest.importorskip("matplotlib")


def _cells(html: str) -> list[str]:
    page = Page()
    page.feed(html)
    page.close()
    assert not page.errors and page.stack == [], (page.errors, page.stack)
    return page.cells


def test_quality_report_has_the_metrics_and_the_failing_cells(tmp_path):
    report = tmp_path / "r.html"
    with radius_metric():
        proc = cli("quality", str(SAMPLE), "--no-conformity", "--report", str(report),
                   "--metric", f"energy,{RADIUS}", "--require", f"{RADIUS}<1")  # fmt: skip
    assert proc.returncode == 4, proc.stderr
    page = _parse(report)
    assert "metrics" in page.sections
    text = report.read_text(encoding="utf-8")
    assert "energy: mean tet energy (lower is better, ideal 0.3333)" in text
    assert f"{RADIUS}: node radius [m] (lower is better)" in text
    r = node_radius(hs.read(SAMPLE))
    fails = np.flatnonzero(r >= 1)
    i = page.cells.index(f"{RADIUS}<1")
    assert page.cells[i + 1 : i + 6] == [
        "FAILS", f"{len(fails)} of 864", f"{np.nanmax(r):.4g}", str(int(np.nanargmax(r))),
        ", ".join(map(str, fails[:FAILING_CELLS_SHOWN])),
    ]  # fmt: skip
    assert "not defined" in page.cells  # the radius on the heptahedra
    assert f"<caption>{RADIUS}, pyramid</caption>" in text  # the histograms, of defined types
    assert f"<caption>{RADIUS}, heptahedron</caption>" not in text


def test_metrics_html_before_and_after_and_not_defined(sample):
    mesh = hs.Mesh(sample.points, [*sample.blocks, hs.CellBlock("triangle", [[0, 1, 2]])])
    before = metric_summary(mesh, "quality", bins=None, requirements="quality>=0.2")
    after = metric_summary(mesh, "quality", bins=None)
    cells = _cells(metrics_html(before["metrics"], after["metrics"], before["requirements"]))
    q = before["metrics"]["quality"]["types"]["pyramid"]
    i = cells.index("pyramid")
    assert cells[i + 1 : i + 6] == ["864", "864", f"{q['min']:.4g}", f"{q['mean']:.4g}",
                                    f"{q['max']:.4g}"]  # fmt: skip
    j = cells.index("triangle")
    assert cells[j + 1 : j + 5] == ["1", "0", "not defined", "0"]
    assert "after: min" in cells and "holds" in cells
    html = metrics_html(before["metrics"], after["metrics"], before["requirements"])
    assert "Requirements on the smoothed mesh" in html
