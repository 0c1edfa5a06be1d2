"""Smoothing for a solver metric (docs/spec.md §9.5, issue 27): ``getme`` against ``getme``
with ``objective="non-orthogonality"`` and with ``objective="skewness"``.

Meshes: noisy median duals of gmsh tet spheres (interior nodes moved by up to 0.3 of their
shortest edge, ``distort_interior``) and gmsh's hybrid box (``hybrid_box``, hexahedra,
prisms, pyramids and tets, as gmsh makes it), boundary held. Columns: max and mean
non-orthogonality (degrees), max skewness, min scaled Jacobian (Verdict; "-" where no
cell has it: polyhedra), min normalized quality, invalid cells, seconds of the run.

::

    python benchmarks/objective.py            # the docs/benchmarks.md table
    python benchmarks/objective.py --quick    # the small dual only
    python benchmarks/objective.py --large    # also the ~2e4-cell dual
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time

import numpy as np

import hepsmooth as hs
from hepsmooth.mesh.dual import median_dual
from hepsmooth.mesh.generate import distort_interior
from hepsmooth.mesh.metrics import cell_metrics
from hepsmooth.testing import gmsh_meshes

COLUMNS = ("non-orthogonality", "skewness", "scaled-jacobian", "quality")


def noisy_dual(h: float):
    tets = gmsh_meshes.tet_sphere(h)
    dual = median_dual(tets.points, tets.cells("tetra"))
    return distort_interior(dual, 0.3, seed=1, edge=gmsh_meshes.shortest_edges(dual))


def hybrid(h: float):
    """gmsh's hybrid box as gmsh makes it (moving its nodes at random as above mirrors a
    cell, which smoothing refuses)."""
    return gmsh_meshes.hybrid_box(h)


def row(label: str, mesh, invalid: int, seconds: float | None) -> str:
    m = cell_metrics(mesh, COLUMNS)
    no, sk, sj, q = (m[c] for c in COLUMNS)
    sj_text = f"{np.nanmin(sj):.3f}" if np.isfinite(sj).any() else "-"
    secs = "-" if seconds is None else f"{seconds:.1f}"
    return (f"| {label} | {np.nanmax(no):.1f} | {np.nanmean(no):.1f} | {np.nanmax(sk):.2f} | "
            f"{sj_text} | {np.nanmin(q):.3f} | {invalid} | {secs} |")  # fmt: skip


def table(name: str, mesh, rounds: int) -> list[str]:
    out = [f"**{name}** ({mesh.num_cells} cells)", "",
           "| run | max non-orth. | mean non-orth. | max skewness | min scaled Jacobian | "
           "min quality | invalid | s |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    runs = [("getme", None), ("getme + objective non-orthogonality", "non-orthogonality"),
            ("getme + objective skewness", "skewness")]  # fmt: skip
    for label, objective in runs:
        t = time.perf_counter()
        smoothed, info = hs.smooth_mesh(mesh, "getme", objective=objective, return_info=True,
                                        objective_rounds=rounds)  # fmt: skip
        seconds = time.perf_counter() - t
        if objective is None:  # the input's invalid cells, as smoothing counts them
            out.append(row("input", mesh, info.before["all"].invalid, None))
        out.append(row(label, smoothed, info.after["all"].invalid, seconds))
        if info.objective is not None:
            o = info.objective
            out[-1] += f" <!-- {o['rounds']} rounds, {o['moves']} moves -->"
    return [*out, ""]


def cpu() -> str:
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    except OSError:
        return platform.processor() or "unknown CPU"
    info = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    return f"{info.get('Model name', '?').strip()}, {info.get('CPU(s)', '?').strip()} CPUs"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--large", action="store_true")
    p.add_argument("--rounds", type=int, default=20)
    args = p.parse_args()
    meshes = [("noisy median dual of a gmsh tet sphere, h = 0.15", lambda: noisy_dual(0.15))]
    if not args.quick:
        meshes.append(("gmsh hybrid box, h = 0.15", lambda: hybrid(0.15)))
    if args.large:
        meshes.append(("noisy median dual of a gmsh tet sphere, h = 0.07",
                       lambda: noisy_dual(0.07)))  # fmt: skip
    load = os.getloadavg()[0]
    print(f"{cpu()}; load average {load:.1f} at the start; objective_rounds={args.rounds}\n")
    for name, make in meshes:
        print("\n".join(table(name, make(), args.rounds)), flush=True)


if __name__ == "__main__":
    main()
