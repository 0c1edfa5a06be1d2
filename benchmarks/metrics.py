"""Verdict's element metrics: hepsmooth's kernels against VTK's ``vtkMeshQuality``.

    python benchmarks/metrics.py [--n 1000000] [--threads 2] [--k 3] [--types T ...]
                                 [--output FILE]

For each cell type, about ``n`` cells of a distorted structured mesh (points shared as
in a real mesh: a grid of hexahedra, each split into 2 wedges, 6 tets or, around a
centre node, 6 pyramids; nodes moved by Gaussian noise of 0.1 grid step; every cell
positively oriented), and each metric Verdict defines for the type, one at a time: VTK's
``vtkMeshQuality.Update()`` (its SMP backend set to ``threads`` threads; the wheel's
backend is named in the output) against ``kernels.metrics.verdict.element_metrics`` of
the same metric on ``threads`` numba threads, best of ``k`` interleaved repetitions. The
values are checked equal (1e-12) before timing. Prints a markdown table (the
``docs/benchmarks.md`` section "Verdict metrics against VTK").
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from hepsmooth.kernels.metrics.verdict import DEFINED, KERNELS, METRICS, element_metrics
from hepsmooth.testing.reference_verdict import tet_volume
from hepsmooth.testing.vtk_oracle import vtk_grid_quality

TYPES = ("tetra", "pyramid", "wedge", "hexahedron")
HEX = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                [0, 1, 1]])  # fmt: skip
#: Cells per hexahedron and their local nodes (8: the hexahedron's centre).
SPLIT = {
    "hexahedron": [list(range(8))],
    "wedge": [[0, 1, 2, 4, 5, 6], [0, 2, 3, 4, 6, 7]],
    "tetra": [[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6], [0, 5, 1, 6]],
    "pyramid": [[0, 3, 2, 1, 8], [4, 5, 6, 7, 8], [0, 1, 5, 4, 8], [1, 2, 6, 5, 8],
                [2, 3, 7, 6, 8], [3, 0, 4, 7, 8]],
}  # fmt: skip


def structured(cell_type: str, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(points, cells)``: about ``n`` cells of ``cell_type`` on a distorted grid."""
    per = len(SPLIT[cell_type])
    m = max(1, round((n / per) ** (1 / 3)))
    g = np.arange(m + 1)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    P = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1).astype(np.float64)
    ijk = np.stack(np.meshgrid(*(np.arange(m),) * 3, indexing="ij"), -1).reshape(-1, 3)
    corner = ((ijk[:, None] + HEX[None]) * [(m + 1) ** 2, m + 1, 1]).sum(-1)
    centre = len(P) + np.arange(len(ijk))
    P = np.vstack([P, ijk + 0.5])
    nodes = np.hstack([corner, centre[:, None]])
    P = P + 0.1 * np.random.default_rng(seed).normal(size=P.shape)
    cells = nodes[:, np.array(SPLIT[cell_type])].reshape(-1, len(SPLIT[cell_type][0]))
    if cell_type in ("tetra", "pyramid"):  # orient every cell positively
        first = cells[:, [0, 1, 2, -1]] if cell_type == "tetra" else cells[:, [0, 1, 2, 4]]
        flip = tet_volume(P[first]) < 0
        swap = [1, 2] if cell_type == "tetra" else [1, 3]
        cells[np.ix_(flip, swap)] = cells[np.ix_(flip, swap[::-1])]
    used, cells = np.unique(cells, return_inverse=True)
    return np.ascontiguousarray(P[used]), cells.reshape(-1, len(SPLIT[cell_type][0]))


def vtk_grid(cell_type: str, P: np.ndarray, cells: np.ndarray):
    import pyvista as pv

    from hepsmooth.io.vtk_types import vtk_id_of

    conn = np.hstack([np.full((len(cells), 1), cells.shape[1]), cells]).ravel()
    types = np.full(len(cells), vtk_id_of(cell_type), dtype=np.uint8)
    return pv.UnstructuredGrid(conn, types, P)


def best(f, k: int) -> float:
    t = np.inf
    for _ in range(k):
        t0 = time.perf_counter()
        f()
        t = min(t, time.perf_counter() - t0)
    return t


def cpu_name() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown CPU"


def measure(n: int, threads: int, k: int, types=TYPES) -> tuple[list[list[str]], list[str]]:
    from vtkmodules.vtkCommonCore import vtkSMPTools

    vtkSMPTools.Initialize(threads)
    numba.set_num_threads(threads)
    rows, ratios, floors = [], [], []
    for t in types:
        P, cells = structured(t, n)
        grid = vtk_grid(t, P, cells)
        kernel = KERNELS[t][0]
        none, out = np.full(len(METRICS), -1), np.empty((0, len(cells)))
        kernel(P, cells, none, out)
        floor = best(lambda: kernel(P, cells, none, out), 5 * k)  # noqa: B023
        floors.append(f"{t} {floor * 1e3:.1f} ms")
        vtk_sum = 0.0
        for m in METRICS:
            if m not in DEFINED[t]:
                continue
            ours = element_metrics(t, P, cells, [m])[0]  # compiles (or loads) first
            theirs = vtk_grid_quality(grid, t, m)
            err = np.abs(ours - theirs) / np.maximum(np.abs(theirs), 1.0)
            if not err.max() <= 1e-12:
                raise AssertionError(f"{t} {m}: differs from VTK by {err.max():.3g}")
            t_vtk = t_ours = t_one = np.inf
            for _ in range(k):  # interleaved
                t_vtk = min(t_vtk, best(lambda: vtk_grid_quality(grid, t, m), 1))  # noqa: B023
                t_ours = min(t_ours, best(lambda: element_metrics(t, P, cells, [m]), 5))  # noqa: B023
                numba.set_num_threads(1)
                t_one = min(t_one, best(lambda: element_metrics(t, P, cells, [m]), 3))  # noqa: B023
                numba.set_num_threads(threads)
            ratios.append(t_vtk / t_ours)
            vtk_sum += t_vtk
            rows.append([t, m, f"{len(cells):,}", f"{t_vtk * 1e3:.1f}", f"{t_ours * 1e3:.2f}",
                         f"{t_vtk / t_ours:.1f}", f"{t_one * 1e3:.2f}", f"{t_vtk / t_one:.1f}",
                         f"{err.max():.1e}"])  # fmt: skip
        names = sorted(DEFINED[t])
        t_all = best(lambda: element_metrics(t, P, cells, names), 5 * k)  # noqa: B023
        numba.set_num_threads(1)
        t_all1 = best(lambda: element_metrics(t, P, cells, names), 3 * k)  # noqa: B023
        numba.set_num_threads(threads)
        rows.append([t, f"all {len(names)}, one pass", f"{len(cells):,}",
                     f"{vtk_sum * 1e3:.1f} (sum)", f"{t_all * 1e3:.2f}",
                     f"{vtk_sum / t_all:.1f}", f"{t_all1 * 1e3:.2f}", f"{vtk_sum / t_all1:.1f}",
                     ""])  # fmt: skip
    backend = vtkSMPTools.GetBackend()
    notes = [
        f"CPU: {cpu_name()}; {threads} threads (numba {numba.__version__}, threading layer "
        f"`{numba.threading_layer()}`; VTK's SMP backend `{backend}` set to {threads} threads"
        f"{' (it runs on one)' if backend == 'Sequential' else ''}); best of {k} interleaved "
        "repetitions, float64; hepsmooth's time is the best of 5 calls per repetition (3 on one "
        "thread; on a "
        "shared machine a parallel call that loses its second core for a time slice takes up "
        "to 8 ms more).",
        f"VTK / hepsmooth, one metric at a time: median {np.median(ratios):.1f}, "
        f'min {min(ratios):.1f}, max {max(ratios):.1f}. "all, one pass": every metric of '
        "the type from one kernel call (the nodes gathered once), against the sum of VTK's "
        "times.",
        "The kernels' floor, gathering the cells' nodes into the blocks and nothing else "
        f"(best of {5 * k}): {', '.join(floors)}.",
    ]
    return rows, notes


def table(rows: list[list[str]]) -> list[str]:
    head = ["type", "metric", "cells", "VTK [ms]", "hepsmooth [ms]", "VTK / hepsmooth",
            "1 thread [ms]", "VTK / 1 thread", "max rel. diff"]  # fmt: skip
    out = ["| " + " | ".join(head) + " |", "| --- | --- |" + " ---: |" * 7]
    return out + ["| " + " | ".join(r) + " |" for r in rows]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=10**6, help="cells per type (about)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--k", type=int, default=7, help="repetitions (best of)")
    p.add_argument("--types", nargs="+", default=TYPES, choices=TYPES)
    p.add_argument("--output", type=Path, help="also write the table here")
    a = p.parse_args(argv)
    threads = min(a.threads, numba.config.NUMBA_NUM_THREADS)
    rows, notes = measure(a.n, threads, a.k, a.types)
    text = "\n".join([*table(rows), "", *[f"- {x}" for x in notes]]) + "\n"
    print(text)
    if a.output:
        a.output.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
