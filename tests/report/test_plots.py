"""matplotlib figures: the convergence history of a mesh run, ``SmoothInfo.plot`` (issue 16)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import hepsmooth as hs
from hepsmooth.report.plots import convergence_figure, histogram_figure

from ..helpers import SAMPLE

pytest.importorskip("matplotlib")
Image = pytest.importorskip("PIL.Image")


def test_convergence_plots_mean_and_min_of_every_history_entry():
    _, info = hs.smooth_mesh(hs.read(SAMPLE), max_steps=500, return_info=True)
    fig = convergence_figure(info.history)
    (ax,) = fig.axes
    mean, minimum = ax.get_lines()[:2]
    np.testing.assert_array_equal(mean.get_ydata(), info.history.mean)
    np.testing.assert_array_equal(minimum.get_ydata(), info.history.min)
    labels = [t.get_text() for t in ax.texts]
    assert labels == [
        f"simultaneous: {info.iterations} iterations",
        f"sequential: {info.sequential_steps} steps",
    ]


def test_histograms_share_bins_per_cell_type():
    mesh = hs.read(SAMPLE)
    cq = hs.cell_quality(mesh)
    fig = histogram_figure(cq, cq, bins=10)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(":")[0] for ax in axes] == list(cq)
    for ax, c in zip(axes, cq.values(), strict=True):
        filled = [p.get_height() for p in ax.patches[:10]]
        assert sum(filled) == len(c.quality)  # every cell counted once, in shared bins
        assert ax.get_xlim()[0] == pytest.approx(0.4)  # from the worst cell, 0.48, down


def test_smooth_info_plot(tmp_path, monkeypatch):
    H = hs.elements.regular_pyramid() + 0.2 * np.random.default_rng(0).standard_normal((50, 7, 3))
    _, info = hs.smooth(H, return_info=True)
    fig = info.plot(tmp_path / "history.png")
    assert len(fig.axes) == 5  # four panels and the count of elements still iterating
    change = fig.axes[2].get_lines()[0].get_ydata()
    np.testing.assert_allclose(change, np.maximum(info.history.energy_change[1:], 1e-18))
    with Image.open(tmp_path / "history.png") as im:
        assert im.size == (1000, 600)
        assert np.asarray(im.convert("L")).var() > 100
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(ImportError, match=r"hepsmooth\[plot\]"):
        info.plot()


def test_the_chart_stars_the_kept_mesh_not_the_last_cycle():
    """Combined GETMe keeps its best sequential cycle (issue 26, item 7): the history says
    which entry that is, it matches the result's table, and the chart marks it."""
    _, info = hs.smooth_mesh(hs.read(SAMPLE), return_info=True)
    h, after = info.history, info.after["all"]
    k = h.kept
    assert k is not None and h.phase[k] == "sequential" and k < len(h.min) - 1
    assert h.min[k] == pytest.approx(after.min, abs=1e-12) and h.min[-1] < after.min
    assert h.mean[k] == pytest.approx(after.mean, abs=1e-9)
    (ax,) = convergence_figure(h).axes
    (star,) = [line for line in ax.get_lines() if line.get_label().startswith("kept")]
    np.testing.assert_array_equal(star.get_xdata(), [k, k])
    np.testing.assert_array_equal(star.get_ydata(), [h.mean[k], h.min[k]])
    assert f"entry {k}, mean {h.mean[k]:.3f}, min {h.min[k]:.3f}" in star.get_label()
