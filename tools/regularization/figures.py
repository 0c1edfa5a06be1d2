"""The study's three figures (matplotlib, Agg backend), from the results of
:func:`.compute.compute`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .data import DECOMPOSITION, FACE_NORMAL, FIG_PREFIX, PAPER_RUNS, SET_LABELS, SETS, TOL
from .geometry import frame_coords
from .runs import Case, StressRow, present_runs


def pyplot():
    """matplotlib.pyplot with the Agg backend, or a clear error if matplotlib is missing."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SystemExit(
            "python -m tools.regularization needs matplotlib for its figures: "
            "pip install 'hepsmooth[plot]' (or pip install matplotlib)"
        ) from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(c: Case) -> str:
    """Legend entry of a run: method, equation, orientation of (1), σ."""
    eq = {m: f" {e}" for m, _, e in PAPER_RUNS}.get(c.method, "")
    o = f", {c.orientation}" if c.method == FACE_NORMAL else ""
    return f"{c.method}{eq}{o}, σ={c.sigma:g}"


def figure_history(cases: list[Case], best: dict, path: Path) -> None:
    """(a) largest regularity measure (batch max) and mean ratio vs iteration, noise set."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.6))
    runs = [(DECOMPOSITION, "consistent"), *[(m, o) for m, o, _ in present_runs(cases)]]
    for method, orientation in runs:
        s = best[(method, orientation)]
        c = next(c for c in cases if (c.set_name, c.method, c.orientation, c.sigma)
                 == ("noise", method, orientation, s))  # fmt: skip
        it = np.arange(c.history["regularity_max"].size)
        lw = 2.4 if method == DECOMPOSITION else 1.3
        ax1.semilogy(it, np.maximum(c.history["regularity_max"], 1e-17), lw=lw, label=_label(c))
        ax2.plot(it, c.history["mean_ratio_mean"], lw=lw, label=_label(c))
    ax1.axhline(TOL, color="k", ls=":", lw=1, label=f"tol = {TOL:g}")
    ax1.set(xlabel="iteration", ylabel="largest regularity measure, batch max",
            title="(a) convergence, noise set, each method at its best σ")  # fmt: skip
    ax2.set(xlabel="iteration", ylabel="mean ratio, batch mean", title="mean ratio")
    ax1.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plain_log_axes(axes) -> None:
    """Log axes labelled with plain numbers (0.1, 0.3, 1, ...) instead of powers of ten."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for ax in axes:
        ax.xaxis.set_major_locator(FixedLocator([0.1, 0.3, 0.5, 1, 2, 3, 5, 10, 20, 50]))
        ax.xaxis.set_major_formatter(plain)
        ax.xaxis.set_minor_formatter(NullFormatter())
    axes[1].yaxis.set_major_locator(FixedLocator([50, 70, 100, 150, 200, 300, 500, 700, 1000]))
    axes[1].yaxis.set_major_formatter(plain)
    axes[1].yaxis.set_minor_formatter(NullFormatter())


def _sigma_curves(axes, cases: list[Case], stress: list[StressRow]) -> None:
    """(b)'s curves: share converged, iterations (main sets) and failures (stress sets) vs σ."""
    for name in SETS:
        cs = sorted((c for c in cases if c.method == DECOMPOSITION and c.set_name == name),
                    key=lambda c: c.sigma)  # fmt: skip
        s = [c.sigma for c in cs]
        axes[0].semilogx(s, [100 * c.converged for c in cs], "o-", label=SET_LABELS[name])
        axes[1].loglog(s, [c.it_median for c in cs], "o-", label=f"{SET_LABELS[name]}, median")
        axes[1].loglog(s, [c.it_p99 for c in cs], "x--", label=f"{SET_LABELS[name]}, p99")
    for name in dict.fromkeys(r.set_name for r in stress):
        rs = [r for r in stress if r.set_name == name]
        axes[2].semilogx([r.sigma for r in rs], [1e4 * r.failed / r.n for r in rs], "o-",
                         label=f"{name} (N={rs[0].n})")  # fmt: skip


def figure_sigma(cases: list[Case], stress: list[StressRow], recommended: float | None,
                 path: Path) -> None:  # fmt: skip
    """(b) decomposition: share converged, median (p99) iterations and stress failures vs σ."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    _sigma_curves(axes, cases, stress)
    if recommended is not None:
        for ax in axes:
            ax.axvline(recommended, color="gray", ls=":", lw=1.2,
                       label=f"recommended σ = {recommended:g}")  # fmt: skip
    _plain_log_axes(axes)
    axes[0].set(xlabel="σ", ylabel="% regular within 1000 steps",
                title="(b) decomposition: converged")  # fmt: skip
    axes[1].set(xlabel="σ", ylabel="iterations (converged elements)", title="iterations")
    axes[2].set(xlabel="σ", ylabel="failures per 10 000", title="stress sets: not regular")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _node_labels(Q: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """One label per base position; coincident nodes share one (``b0=b3``), close ones too."""
    labels: list[tuple[list[int], np.ndarray]] = []
    for i in range(6):
        for names, p in labels:
            if np.linalg.norm(Q[i, :2] - p) < 0.1:
                names.append(i)
                break
        else:
            labels.append(([i], Q[i, :2]))
    out = []
    for names, p in labels:
        same = all(np.linalg.norm(Q[i, :2] - Q[names[0], :2]) < 1e-6 for i in names)
        out.append((("=" if same else ",").join(f"b{i}" for i in names), p))
    return out


def _draw_top(ax, Q: np.ndarray) -> None:
    """Top view of one element in its base frame: base ring, lateral edges, labels, b0 → b1."""
    ring = np.r_[np.arange(6), 0]
    ax.plot(Q[ring, 0], Q[ring, 1], "-", color="C0", lw=1.5)
    for i in range(6):
        ax.plot([Q[i, 0], Q[6, 0]], [Q[i, 1], Q[6, 1]], color="C1", lw=0.7, alpha=0.6)
    for text, p in _node_labels(Q):
        r = np.linalg.norm(p)
        at = p + (0.12 * p / r if r > 1e-9 else 0.0)
        ax.annotate(text, at, fontsize=9, ha="center", va="center")
    ax.plot(*Q[6, :2], "r^", label="apex")
    ax.annotate("", xy=Q[1, :2] * 0.55, xytext=Q[0, :2] * 0.55,
                arrowprops=dict(arrowstyle="->", color="gray"))  # fmt: skip
    lim = np.abs(Q[:, :2]).max() + 0.35
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal")


def _draw_side(ax, Q: np.ndarray) -> None:
    """Side view (x, height) of one element in its base frame."""
    ring = np.r_[np.arange(6), 0]
    for i in range(6):
        ax.plot([Q[i, 0], Q[6, 0]], [Q[i, 2], Q[6, 2]], color="C1", lw=0.8)
    ax.plot(Q[ring, 0], Q[ring, 2], "-o", color="C0", ms=3)
    ax.plot(Q[6, 0], Q[6, 2], "r^")
    ax.set(title="side view (x, height)", aspect="equal", xlabel="x", ylabel="height")


def figure_limits(limits: list[tuple[str, np.ndarray]], path: Path) -> None:
    """(c) top and side views of limit shapes, each in its own base frame."""
    plt = pyplot()
    fig, axes = plt.subplots(2, len(limits), figsize=(4.3 * len(limits), 8.2))
    for j, (title, P) in enumerate(limits):
        Q = frame_coords(P)
        Q /= np.linalg.norm(Q[:6, :2], axis=1).mean()  # base circumradius 1
        top, side = axes[0, j], axes[1, j]
        _draw_top(top, Q)
        _draw_side(side, Q)
        top.set_title(f"{title}\ntop view (base frame; arrow b0 → b1)", fontsize=10)
        for ax in (top, side):
            ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_figures(r: dict, fig_dir: Path) -> dict[str, Path]:
    """Write the three figures into ``fig_dir``; returns their paths by key."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    rec = r["recommendation"]["best"]
    figs = {k: fig_dir / f"{FIG_PREFIX}{k}.png" for k in ("history", "sigma", "limits")}
    figure_history(r["cases"], r["figure_sigmas"], figs["history"])
    figure_sigma(r["cases"], r["stress"], rec[0] if rec else None, figs["sigma"])
    figure_limits(r["limit_elements"], figs["limits"])
    return figs
