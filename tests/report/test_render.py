"""``hepsmooth render`` and ``hepsmooth.render``: off-screen pictures of a mesh (issue 16)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.cli import main
from hepsmooth.io.vtk import mesh_to_grid
from hepsmooth.report import MissingExtraError
from hepsmooth.report.render import INVALID_COLOR, parse_clip, parse_size

from ..helpers import SAMPLE

pv = pytest.importorskip("pyvista")
Image = pytest.importorskip("PIL.Image")

#: Floors of a picture that shows something: grey-level variance and distinct colours.
MIN_VARIANCE = 200.0
MIN_COLOURS = 500


def _pixels(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _distinct(pixels: np.ndarray) -> int:
    flat = pixels.reshape(-1, 3).astype(np.int64)
    return len(np.unique(flat[:, 0] << 16 | flat[:, 1] << 8 | flat[:, 2]))


def _bar_colours(pixels: np.ndarray, lo: float = 0.85, hi: float = 1.0) -> int:
    """The most distinct colours down one pixel column between ``lo`` and ``hi`` (fractions
    of the width; default the right-hand 15 %, where the colour bar is)."""
    w = pixels.shape[1]
    best = 0
    for x in range(int(lo * w), int(hi * w)):
        column = pixels[:, x, :].astype(np.int64)
        best = max(best, len(np.unique(column[:, 0] << 16 | column[:, 1] << 8 | column[:, 2])))
    return best


def _magenta(pixels: np.ndarray) -> int:
    """Pixels of :data:`INVALID_COLOR`'s hue, shaded: red and blue high, green low."""
    r, g, b = (pixels[..., i].astype(np.int64) for i in range(3))
    return int(((r > 120) & (b > 90) & (g < 0.4 * np.minimum(r, b))).sum())


@pytest.fixture(scope="module")
def sample():
    return hs.read(SAMPLE)


@pytest.fixture(scope="module")
def broken(sample):
    """The sample with one interior node pushed up through its cells: 6 invalid pyramids."""
    inner = np.setdiff1d(np.arange(sample.num_points), sample.boundary_nodes())
    points = sample.points.copy()
    points[inner[10]] += (0.0, 0.0, 2.5)
    return sample.with_points(points)


def test_png_has_the_size_asked_for_and_is_not_blank(sample, tmp_path):
    out = tmp_path / "q.png"
    pic = hs.render(sample, out, size=(400, 300))
    pixels = _pixels(out)
    assert pixels.shape == (300, 400, 3) and (pic.width, pic.height) == (400, 300)
    assert pixels.mean(axis=2).var() > MIN_VARIANCE
    assert _distinct(pixels) > MIN_COLOURS
    assert pic.cells == pic.coloured == sample.num_cells and pic.invalid == pic.grey == 0


def test_colour_bar_is_a_strip_of_many_colours_on_the_right(sample, tmp_path):
    out = tmp_path / "q.png"
    hs.render(sample, out, size=(400, 300))
    pixels = _pixels(out)
    assert _bar_colours(pixels) >= 60  # a gradient: the bar is there
    assert _bar_colours(pixels, 0.0, 0.05) < 20  # the left margin: background and text


def test_clip_shows_interior_cells(sample, tmp_path):
    pic = hs.render(sample, tmp_path / "c.png", clip="x", size=(320, 240))
    grid = pv.wrap(mesh_to_grid(sample))
    boundary_faces = grid.extract_surface(algorithm="dataset_surface").n_cells
    assert pic.boundary_faces == boundary_faces == 256
    assert pic.cells > boundary_faces  # more cells coloured than the boundary has faces
    middle = 0.5 * (grid.bounds[0] + grid.bounds[1])
    assert pic.clip == pytest.approx(("x", middle))
    clipped = grid.clip(normal="x", origin=(middle, *grid.center[1:]), crinkle=True)
    assert pic.cells == clipped.n_cells < sample.num_cells
    # cells wholly inside: none of their nodes on the boundary
    boundary = sample.boundary_nodes()
    inner = [c for c in pic.ids if not np.isin(sample.cell_nodes([c]), boundary).any()]
    assert len(inner) > 50
    at = hs.render(sample, None, clip=("z", 1.0))
    assert at.clip == ("z", 1.0) and at.cells < sample.num_cells


def test_worst_k_draws_the_k_worst_cells(sample, tmp_path):
    out = tmp_path / "w.png"
    pic = hs.render(sample, out, worst=7, size=(320, 240))
    q = np.full(sample.num_cells, np.nan)
    for c in hs.cell_quality(sample).values():
        q[c.cells] = c.quality
    assert pic.cells == 7
    np.testing.assert_array_equal(np.sort(pic.ids), np.sort(np.argsort(q)[:7]))
    assert _distinct(_pixels(out)) > 100


def test_invalid_cells_have_their_own_colour(broken, sample, tmp_path):
    out = tmp_path / "bad.png"
    pic = hs.render(broken, out, worst=6, size=(400, 300))
    assert pic.invalid == 6 and pic.coloured == 0
    assert INVALID_COLOR == "#ff00cc" and _magenta(_pixels(out)) > 300
    fine = tmp_path / "fine.png"
    hs.render(sample, fine, worst=6, size=(400, 300))
    assert _magenta(_pixels(fine)) == 0


DUAL_SPHERE = SAMPLE.parent / "dual_sphere.vtu"


def test_worst_k_of_a_polyhedral_sphere(tmp_path, capsys):
    """The shipped dual (VTK polyhedra): a sphere's boundary has no feature edges, and
    drawing that empty outline failed for every K (issue 26, item 4)."""
    dual = hs.read(DUAL_SPHERE)
    out = tmp_path / "w.png"
    assert main(["render", str(DUAL_SPHERE), str(out), "--worst", "3"]) == 0
    assert "3 cells" in capsys.readouterr().out
    pic = hs.render(dual, None, worst=4)
    q, valid = np.full(dual.num_cells, np.nan), np.ones(dual.num_cells, dtype=bool)
    for c in hs.cell_quality(dual).values():
        q[c.cells], valid[c.cells] = c.quality, c.valid
    worst = np.lexsort((q, valid))[:4]  # the invalid cell first, then by quality
    assert pic.cells == 4 and pic.invalid == (~valid).sum() == 1
    np.testing.assert_array_equal(np.sort(pic.ids), np.sort(worst))


def test_an_interior_invalid_cell_is_drawn_on_top(tmp_path):
    """The dual's one invalid cell lies inside the sphere: drawn with the rest it was hidden
    (issue 26, item 8); now it shows, whole mesh or clipped."""
    dual = hs.read(DUAL_SPHERE)
    for clip in (None, "x"):
        out = tmp_path / f"d{clip}.png"
        pic = hs.render(dual, out, clip=clip, size=(400, 300))
        assert pic.invalid == 1 and _magenta(_pixels(out)) > 300


def test_scalars_colour_by_a_cell_or_point_array(sample, tmp_path):
    mesh = hs.read(SAMPLE)
    mesh.cell_data["layer"] = [np.arange(len(b)) % 4 for b in mesh.blocks]
    mesh.point_data["height"] = mesh.points[:, 2].copy()
    mesh.point_data["shift"] = np.ones((mesh.num_points, 3))
    pic = hs.render(mesh, tmp_path / "l.png", scalars="layer", size=(320, 240))
    assert pic.scalars == "layer" and pic.range == (0.0, 3.0)
    pic = hs.render(mesh, tmp_path / "h.png", scalars="height", clip="y", size=(320, 240))
    assert pic.range == pytest.approx((mesh.points[:, 2].min(), mesh.points[:, 2].max()))
    assert _bar_colours(_pixels(tmp_path / "h.png")) >= 60
    pic = hs.render(mesh, None, scalars="shift")  # a vector: its magnitude
    assert pic.range[0] < np.sqrt(3) < pic.range[1]
    with pytest.raises(ValueError, match=r"no cell or point array 'nope'.*height, layer, shift"):
        hs.render(mesh, None, scalars="nope")


def test_cameras_differ_and_options_are_checked(sample):
    from hepsmooth.report.render import render_image

    iso, _ = render_image(sample, size=(160, 120))
    top, _ = render_image(sample, size=(160, 120), camera="z")
    assert iso.shape == top.shape == (120, 160, 3) and (iso != top).any()
    assert parse_size("640X480") == (640, 480) and parse_clip("Y=-1.5") == ("y", -1.5)
    for bad in ("640", "0x10", "axb"):
        with pytest.raises(ValueError, match="size"):
            parse_size(bad)
    with pytest.raises(ValueError, match="misses the mesh"):
        hs.render(sample, None, clip="x=100")
    with pytest.raises(ValueError, match="camera"):
        hs.render(sample, None, camera="top")


def test_cli_render(tmp_path, capsys):
    out = tmp_path / "r.png"
    rc = main([
        "render", str(SAMPLE), str(out), "--clip", "y", "--size", "320x200", "--camera", "iso"
    ])  # fmt: skip
    assert rc == 0
    assert "320x200" in capsys.readouterr().out and _pixels(out).shape == (200, 320, 3)
    assert main(["render", str(SAMPLE), str(tmp_path / "w.png"), "--worst", "3"]) == 0
    assert "3 cells" in capsys.readouterr().out
    for args, message in (
        (["--size", "12"], "--size '12'"),
        (["--clip", "w"], "--clip 'w'"),
        (["--worst", "0"], "--worst"),
        (["--scalars", "nope"], "no cell or point array 'nope'"),
    ):
        assert main(["render", str(SAMPLE), str(tmp_path / "e.png"), *args]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    assert main(["render", str(SAMPLE), str(tmp_path / "e.jpg")]) == 2
    assert "*.png" in capsys.readouterr().err
    assert not (tmp_path / "e.png").exists()


def test_without_the_plot_extra_the_error_names_it(sample, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pyvista", None)  # import pyvista -> ImportError
    with pytest.raises(MissingExtraError, match=r"pip install 'hepsmooth\[plot\]'"):
        hs.render(sample, tmp_path / "x.png")
    assert main(["render", str(SAMPLE), str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs pyvista" in err and "hepsmooth[plot]" in err
    out = tmp_path / "o.vtu"
    assert main(["smooth", str(SAMPLE), str(out), "--report", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert "hepsmooth[plot]" in err and not out.exists()  # refused before any work
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert main(["quality", str(SAMPLE), "--report", str(tmp_path / "r.html")]) == 2
    assert "needs matplotlib" in capsys.readouterr().err
