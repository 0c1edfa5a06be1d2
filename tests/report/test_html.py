"""The self-contained HTML report of ``smooth --report`` and ``quality --report`` (issue 16)."""

from __future__ import annotations

import base64
import io
import re
import shutil
import subprocess
from html import escape
from html.parser import HTMLParser

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli import main
from hepsmooth.report import write_report
from hepsmooth.report.html import worst_cells
from hepsmooth.report.plots import AFTER_COLOR

from ..helpers import SAMPLE

pytest.importorskip("pyvista")
pytest.importorskip("matplotlib")
Image = pytest.importorskip("PIL.Image")

VOID = {"meta", "img", "br", "hr", "link", "input", "col", "area", "base", "wbr", "source"}
SECTIONS = ("table", "histograms", "convergence", "renders", "worst", "held")


class Page(HTMLParser):
    """Collects images, links, section ids and table cells; checks that tags nest."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.images: list[dict] = []
        self.urls: list[str] = []
        self.sections: list[str] = []
        self.tags: set[str] = set()
        self.cells: list[str] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        if tag == "img":
            self.images.append(a)
        for key in ("src", "href", "action", "data"):
            if key in a:
                self.urls.append(a[key])
        if tag == "section":
            self.sections.append(a.get("id"))
        if tag in ("td", "th"):
            self._cell = []
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        self.handle_starttag(tag, attrs)
        if tag not in VOID:
            self.stack.pop()

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.cells.append("".join(self._cell).strip())
            self._cell = None
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
            return
        self.stack.pop()

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _parse(path) -> Page:
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    page = Page()
    page.feed(text)
    page.close()
    assert not page.errors and page.stack == [], (page.errors, page.stack)
    return page


def _decoded(page: Page) -> list[np.ndarray]:
    """Every image: a data URI holding a PNG, decoded."""
    out = []
    for img in page.images:
        src = img["src"]
        assert src.startswith("data:image/png;base64,"), src[:40]
        png = base64.b64decode(src.split(",", 1)[1], validate=True)
        with Image.open(io.BytesIO(png)) as im:
            out.append(np.asarray(im.convert("RGB")))
        assert img.get("alt")
    return out


def _self_contained(page: Page, text: str) -> None:
    assert all(u.startswith("data:") for u in page.urls)
    assert not re.search(r"(?i)https?://|//[a-z0-9.-]+\.[a-z]{2,}/", text)
    assert not page.tags & {"script", "link", "iframe", "object", "embed"}


@pytest.fixture(scope="module")
def smooth_report(tmp_path_factory):
    """``hepsmooth smooth SAMPLE out.vtu --report report.html`` (500 sequential steps)."""
    d = tmp_path_factory.mktemp("report")
    rc = main(["smooth", str(SAMPLE), str(d / "out.vtu"), "--report", str(d / "report.html"),
               "--max-steps", "500", "--quiet"])  # fmt: skip
    assert rc == 0
    return d / "report.html"


def test_smooth_report_is_valid_self_contained_html(smooth_report):
    page = _parse(smooth_report)
    _self_contained(page, smooth_report.read_text(encoding="utf-8"))
    assert page.sections == list(SECTIONS)
    images = _decoded(page)
    alts = [img["alt"] for img in page.images]
    assert alts == ["quality histograms", "convergence history", "render before", "render after"]
    for pixels in images:
        assert pixels.mean(axis=2).var() > 100 and pixels.shape[0] > 200


def test_smooth_report_has_the_table_worst_cells_and_held_nodes(smooth_report):
    mesh = hs.read(SAMPLE)
    _, info = hs.smooth_mesh(mesh, max_steps=500, return_info=True)
    text = smooth_report.read_text(encoding="utf-8")
    page = _parse(smooth_report)
    for name, b in info.before.items():
        row = page.cells.index(name)
        a = info.after[name]
        expected = [str(b.count), str(b.invalid), f"{b.min:.3f}", f"{b.mean:.4f}", f"{b.max:.3f}",
                    str(a.invalid), f"{a.min:.3f}", f"{a.mean:.4f}", f"{a.max:.3f}"]  # fmt: skip
        assert page.cells[row + 1 : row + 10] == expected
    for line in info.table().splitlines():  # the text table too, but for the wall time
        assert " s, " in line or escape(line) in text
    worst = worst_cells(hs.cell_quality(mesh), mesh.num_cells, 10)
    cells = page.cells
    first = cells.index("valid after") + 1  # the first row of the worst-cells-before table
    assert [int(cells[first + 6 * i]) for i in range(10)] == worst.tolist()
    held = cells.index("boundary")
    assert cells[held + 1] == str(info.held["boundary"]) == "330"
    assert f"{info.sequential_steps} sequential steps" in text


def test_histograms_overlay_before_and_after(smooth_report):
    from hepsmooth.report.plots import histograms

    mesh = hs.read(SAMPLE)
    smoothed = hs.read(smooth_report.parent / "out.vtu")
    png = histograms(hs.cell_quality(mesh), hs.cell_quality(smoothed))
    with Image.open(io.BytesIO(png)) as im:
        pixels = np.asarray(im.convert("RGB")).astype(np.int64)
    orange = np.array([int(AFTER_COLOR[i : i + 2], 16) for i in (1, 3, 5)])
    assert (np.abs(pixels - orange).max(axis=2) < 30).sum() > 200  # the "after" outlines


def test_quality_report_is_the_before_half(tmp_path, capsys):
    out = tmp_path / "q.html"
    assert main(["quality", str(SAMPLE), "--report", str(out), "--no-conformity"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    page = _parse(out)
    _self_contained(page, out.read_text(encoding="utf-8"))
    assert page.sections == ["table", "histograms", "renders", "worst"]
    assert [img["alt"] for img in page.images] == ["quality histograms", "render before"]
    assert len(_decoded(page)) == 2
    assert "pyramid" in page.cells and "864" in page.cells
    assert main(["quality", str(SAMPLE), "--report", str(SAMPLE)]) == 2  # never the input
    assert "also the mesh file" in capsys.readouterr().err


def test_quality_report_has_the_energy_and_the_volume_check_the_text_prints(tmp_path, capsys):
    """Issue 26 item 14: the HTML quality report lacked the text's energy columns and its
    watertight/volume line."""
    out = tmp_path / "q.html"
    assert main(["quality", str(SAMPLE), "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert main(["quality", str(SAMPLE), "--report", str(out)]) == 0
    page = out.read_text(encoding="utf-8")
    e = data["types"]["heptahedron"]
    assert f"<td>{e['energy_min']:.4f}</td><td>{e['energy_mean']:.4f}</td>" in page
    assert "Boundary surface watertight: True" in page and "conforming" in page


def test_library_report_needs_both_halves_of_a_run(tmp_path):
    mesh = hs.read(SAMPLE)
    with pytest.raises(ValueError, match="both smoothed and info"):
        write_report(tmp_path / "r.html", mesh, smoothed=mesh)
    assert not (tmp_path / "r.html").exists()


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        if path := shutil.which(name):
            return path
    return None


@pytest.mark.skipif(_browser() is None, reason="no chromium or google-chrome on PATH")
def test_report_renders_in_headless_chromium(smooth_report, tmp_path):
    """A screenshot of the report shows the histograms (their orange 'after' outlines) and
    the renders (viridis yellow of good cells)."""
    shot = tmp_path / "shot.png"
    proc = subprocess.run(
        [_browser(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--window-size=1280,3200", f"--screenshot={shot}", smooth_report.as_uri()],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0 and shot.exists(), proc.stderr[-2000:]
    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("RGB")).astype(np.int64)
    assert pixels.shape[:2] == (3200, 1280)
    orange = np.array([int(AFTER_COLOR[i : i + 2], 16) for i in (1, 3, 5)])
    yellow = np.array([253, 231, 37])  # viridis at 1
    assert (np.abs(pixels - orange).max(axis=2) < 30).sum() > 200
    assert (np.abs(pixels - yellow).max(axis=2) < 60).sum() > 5000
    rows = np.flatnonzero((pixels != 255).any(axis=(1, 2)))
    assert rows.max() > 1500  # the page is long: the images are shown, not broken icons


def test_transform_report_of_a_batch(tmp_path):
    from hepsmooth.testing.samples import noisy_pyramids

    H = noisy_pyramids(500)
    np.save(tmp_path / "b.npy", H)
    code = main(["transform", str(tmp_path / "b.npy"), str(tmp_path / "o.npy"),
                 "--iterations", "4", "--report", str(tmp_path / "r.html")])  # fmt: skip
    assert code == 0
    page = _parse(tmp_path / "r.html")
    assert page.sections == ["table", "histograms", "convergence"]
    assert all(img["src"].startswith("data:image/png;base64,") for img in page.images)
    assert len(page.images) == 2 and not [u for u in page.urls if u.startswith("http")]
    after = hs.mean_ratio(np.load(tmp_path / "o.npy"))
    assert f"{after.mean():.4f}" in page.cells


def test_the_report_of_a_tangled_mesh_shows_its_untangling(tmp_path):
    """Invalid cells per type at the start, after untangling and after smoothing, and the
    cells that were invalid, each with its quality after smoothing."""
    mesh = hs.read(SAMPLE)
    P = mesh.points.copy()
    hep = mesh.cells("heptahedron")
    P[hep[5, 6]] = P[hep[5, :6]].mean(axis=0) - [0.0, 0.0, 0.5]  # apex through the base
    tangled = mesh.with_points(P)
    smoothed, info = hs.smooth_mesh(tangled, "getme-simultaneous", return_info=True)
    assert info.untangle.invalid_before > 0
    path = tmp_path / "r.html"
    write_report(path, tangled, smoothed=smoothed, info=info)
    page = _parse(path)
    assert "untangling" in page.sections and not page.errors
    text = path.read_text()
    assert f"{info.untangle.invalid_before} invalid cells at the start, 0 after" in text
    for c in info.untangle.cells:
        assert f"<tr><td>{c}</td>" in text
    starts = sum(info.before[t].invalid for t in info.before if t != "all")
    assert starts == info.untangle.invalid_before == len(info.untangle.cells)
