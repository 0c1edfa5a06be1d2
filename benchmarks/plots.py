"""PNG figures of the comparison report (matplotlib, Agg backend: no screen needed).

Every function writes one file into ``directory`` and returns its path.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

DPI = 110


def _save(fig, directory: Path, name: str) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / name
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def kernel_ratios(directory: Path, rows) -> Path:
    """Bars: kernel / ``np.copyto`` and NumPy / kernel per kernel (``element_ratios.Row``)."""
    names = [r.kernel for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 0.32 * len(rows) + 1.6), sharey=True)
    left = [r.ratio("kernel / baseline") for r in rows]
    right = [r.ratio("numpy / kernel") or 0 for r in rows]
    a.barh(names, left, color="tab:blue")
    a.axvline(2.0, color="k", ls="--", lw=1, label="goal for transforms: 2")
    a.set_xscale("log")
    a.set_xlabel("kernel time / np.copyto time (lower is better)")
    a.legend(loc="lower right", fontsize=8)
    b.barh(names, right, color="tab:green")
    b.axvline(25.0, color="k", ls="--", lw=1, label="goal: 25 (transforms), 30 (measures)")
    b.axvline(30.0, color="k", ls=":", lw=1)
    b.set_xscale("log")
    b.set_xlabel("NumPy reference time / kernel time (higher is better)")
    b.legend(loc="lower right", fontsize=8)
    a.set_title("time against a plain copy of the array", fontsize=10)
    b.set_title("speed-up over the NumPy reference", fontsize=10)
    for ax, values in ((a, left), (b, right)):  # short labels, 1-2-5 steps on short axes
        shown = [v for v in values if v and v > 0] or [1.0]
        decades = math.log10(max(shown) / min(shown)) + 1.0
        steps = (1.0, 2.0, 5.0) if decades <= 3 else (1.0,)
        ax.xaxis.set_major_locator(LogLocator(base=10, subs=steps))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
        for i, v in enumerate(values):
            if v:
                ax.text(v, i, f" {v:.3g}", va="center", fontsize=7)
    a.invert_yaxis()
    return _save(fig, directory, "bench_kernels.png")


def scaling(directory: Path, times: dict[str, dict[int, list[float]]], threads: list[int]) -> Path:
    """Log-log time vs N per kernel and thread count, and the speed-up vs N."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, (name, by_n) in enumerate(times.items()):
        ns = sorted(by_n)
        color = f"C{i}"
        for j, th in enumerate(threads):
            a.loglog(
                ns,
                [by_n[n][j] for n in ns],
                "o-" if j else "s--",
                color=color,
                label=f"{name}, {th} thr.",
                ms=4,
            )
        if len(threads) > 1:
            b.semilogx(ns, [by_n[n][0] / by_n[n][-1] for n in ns], "o-", color=color, label=name)
    ns = sorted({n for by_n in times.values() for n in by_n})
    a.loglog(ns, [1e-7 * n for n in ns], "k:", lw=1, label="∝ N")
    a.set_xlabel("N (elements or cells)")
    a.set_ylabel("time [s]")
    a.legend(fontsize=7)
    b.axhline(threads[-1], color="k", ls=":", lw=1, label="ideal")
    b.set_xlabel("N")
    b.set_ylabel(f"speed-up {threads[0]} → {threads[-1]} threads")
    b.legend(fontsize=7)
    return _save(fig, directory, "bench_scaling.png")


def mesh_quality(directory: Path, name: str, title: str, results: list) -> Path:
    """Min and mean quality bars per tool, annotated with wall time (``MeshResult`` list)."""
    labels = [r.tool for r in results]
    fig, ax = plt.subplots(figsize=(9, 0.35 * len(results) + 1.4))
    y = range(len(results))
    ax.barh([i - 0.2 for i in y], [r.mean for r in results], 0.4, label="mean", color="tab:blue")
    ax.barh([i + 0.2 for i in y], [r.min for r in results], 0.4, label="min", color="tab:orange")
    for i, r in enumerate(results):
        ax.text(
            1.01,
            i,
            f"{r.seconds:.2g} s" if r.seconds == r.seconds else "",
            va="center",
            fontsize=8,
            transform=ax.get_yaxis_transform(),
        )
    ax.set_yticks(list(y), labels)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("normalized quality (mean ratio for tets; same code for every tool)")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16 - 0.5 / len(results)), ncol=2,
              fontsize=8, frameon=False)  # below the axes: it covers no bar  # fmt: skip
    return _save(fig, directory, name)
