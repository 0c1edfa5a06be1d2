"""matplotlib figures of a mesh's quality: histograms before/after, the convergence history.

Figures are drawn with matplotlib's object API on the Agg canvas (no pyplot, no global
state, no display) and returned as PNG bytes. matplotlib is the ``[plot]`` extra.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from ..mesh.results import CellQuality, MeshHistory
from .extras import require

BEFORE_COLOR = "#9aa9c9"
AFTER_COLOR = "#e8702a"
MIN_COLOR = "#c0392b"
MEAN_COLOR = "#1f4e9c"
KEPT_COLOR = "#111111"


def _figure(width: float, height: float) -> Any:
    require("matplotlib", "plotting")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig: Any) -> bytes:
    """A matplotlib figure as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=fig.dpi)
    return buffer.getvalue()


def histogram_figure(
    before: dict[str, CellQuality], after: dict[str, CellQuality] | None = None, bins: int = 20
) -> Any:
    """Per cell type, the normalised quality histogram before (filled) and after (outline)
    on the same axes (shared bins from the worst quality, rounded down, to 1; lower values
    counted in the first bin)."""
    types = list(before) or ["(none)"]
    cols = min(len(types), 3)
    rows = -(-len(types) // cols)
    fig = _figure(4.2 * cols, 3.0 * rows)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    edges = np.linspace(_low_end(before, after), 1.0, bins + 1)
    for ax, name in zip(axes, types, strict=False):
        if name not in before:
            continue
        b = before[name]
        ax.hist(np.clip(b.quality, edges[0], 1), bins=edges, color=BEFORE_COLOR, label="before")
        title = f"{name}: {len(b.quality)} cells"
        if after is not None and name in after:
            a = after[name]
            ax.hist(np.clip(a.quality, edges[0], 1), bins=edges, histtype="step", linewidth=2,
                    color=AFTER_COLOR, label="after")  # fmt: skip
            invalid = f"{int((~b.valid).sum())} -> {int((~a.valid).sum())}"
        else:
            invalid = f"{int((~b.valid).sum())}"
        ax.set_title(f"{title}, invalid {invalid}", fontsize=10)
        ax.set_xlim(edges[0], 1)
        ax.set_xlabel("normalised quality")
        ax.set_ylabel("cells")
        ax.legend(loc="upper left", fontsize=8)
    for ax in axes[len(types) :]:
        ax.set_visible(False)
    return fig


def _low_end(before: dict[str, CellQuality], after: dict[str, CellQuality] | None) -> float:
    """The histograms' lower end: the worst quality, rounded down to a tenth (0 with any
    invalid cell, at most 0.8 so that good meshes still show a spread)."""
    worst = 1.0
    for per_type in (before, after or {}):
        for c in per_type.values():
            if len(c.quality):
                worst = min(worst, float(c.quality.min()))
                if not c.valid.all():
                    worst = 0.0
    return float(np.clip(np.floor(worst * 10) / 10, 0.0, 0.8))


def histograms(
    before: dict[str, CellQuality], after: dict[str, CellQuality] | None = None, bins: int = 20
) -> bytes:
    """:func:`histogram_figure` as PNG bytes."""
    return figure_png(histogram_figure(before, after, bins))


def convergence_figure(history: MeshHistory) -> Any:
    """Mean and minimum normalised quality after every history entry: the start, each
    simultaneous (or Laplacian) iteration, each sequential cycle; phases are shaded, and
    the entry whose mesh was kept (``history.kept``, written out) is starred."""
    fig = _figure(8.0, 3.4)
    ax = fig.subplots()
    x = np.arange(len(history.mean))
    ax.plot(x, history.mean, color=MEAN_COLOR, marker=".", label="mean quality")
    ax.plot(x, history.min, color=MIN_COLOR, marker=".", label="minimum quality")
    _mark_kept(ax, history)
    phases = history.phase
    start = 0
    shade = ("#f2f2f2", "#e3ebf5")
    k = 0
    for i in range(1, len(phases) + 1):
        if i == len(phases) or phases[i] != phases[start]:
            if phases[start] != "start":
                ax.axvspan(start - 0.5, i - 0.5, color=shade[k % 2], zorder=0)
                last = history.step[i - 1]
                unit = "steps" if phases[start] == "sequential" else "iterations"
                ax.text(0.5 * (start + i - 1), 1.01, f"{phases[start]}: {last} {unit}",
                        transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                        fontsize=8)  # fmt: skip
                k += 1
            start = i
    ax.set_xlim(-0.5, max(len(x) - 0.5, 0.5))
    ax.set_xlabel("history entry (0: start; an iteration, or a sequential cycle of 100 steps)")
    ax.set_ylabel("normalised quality")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _mark_kept(ax: Any, history: MeshHistory) -> None:
    """Star the kept entry: a phase keeps its best state, not its last (combined GETMe
    returns its best sequential cycle), so the curves' ends need not be the result."""
    k = history.kept
    if k is None or not 0 <= k < len(history.mean):
        return
    mean, low = history.mean[k], history.min[k]
    ax.axvline(k, color=KEPT_COLOR, linestyle=":", linewidth=1.0, zorder=1)
    label = f"kept (the result): entry {k}, mean {mean:.3f}, min {low:.3f}"
    ax.plot([k, k], [mean, low], linestyle="none", marker="*", markersize=11, color=KEPT_COLOR,
            zorder=3, label=label)  # fmt: skip


def convergence(history: MeshHistory) -> bytes:
    """:func:`convergence_figure` as PNG bytes."""
    return figure_png(convergence_figure(history))
