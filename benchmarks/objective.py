"""Smoothing for a solver metric (docs/spec.md §9.5, issue 27): ``getme`` against ``getme``
with ``objective="non-orthogonality"``, ``"skewness"``, both at once, and checkMesh's pair
``"internal-non-orthogonality,internal-skewness"``.

Meshes: noisy median duals of gmsh tet spheres (interior nodes moved by up to 0.3 of their
shortest edge, ``distort_interior``), in three forms: *merged, boundary merged*
(``merge_faces=True, merge_boundary=True``: one polygon face per pair of neighbouring
cells and one boundary polygon per boundary node, OpenFOAM's ``polyDualMesh`` layout
without feature edges, the "real tool" mesh), *merged* (``merge_faces=True`` alone: the
boundary faces are the quads ``(x_i, m_ij, f, m_ik)``, the cells fill the tets) and
*faceted* (every planar piece its own face, ``median_dual``'s default); and gmsh's hybrid
box (``hybrid_box``, hexahedra, prisms, pyramids and tets, as gmsh makes it), boundary
held. Columns: max and mean non-orthogonality (degrees; hepsmooth's rule, boundary faces
included), max internal non-orthogonality (internal faces only: OpenFOAM's checkMesh
rule), max skewness (all faces: checkMesh's "Max skewness"), max internal skewness, min
scaled Jacobian (Verdict; "-" where no cell has it: polyhedra), min normalized quality,
invalid cells, seconds of the run.

::

    python benchmarks/objective.py            # the docs/benchmarks.md table
    python benchmarks/objective.py --quick    # the small dual only
    python benchmarks/objective.py --large    # also the ~1e4-cell dual
    python benchmarks/objective.py --dual merged   # one form of the duals only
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

COLUMNS = ("non-orthogonality", "internal-non-orthogonality", "skewness", "internal-skewness",
           "scaled-jacobian", "quality")  # fmt: skip
#: The runs: a label and the objective (None: ``getme`` alone).
RUNS = (
    ("getme", None),
    ("getme + objective non-orthogonality", "non-orthogonality"),
    ("getme + objective skewness", "skewness"),
    ("getme + objective non-orthogonality,skewness", "non-orthogonality,skewness"),
    ("getme + objective internal-non-orthogonality,internal-skewness",
     "internal-non-orthogonality,internal-skewness"),
)  # fmt: skip


#: The forms of the duals: ``median_dual``'s keywords and the tables' label.
FORMS = {
    "merged": ({"merge_faces": True}, "merged faces, boundary quads"),
    "closed": ({"merge_faces": True, "merge_boundary": True},
               "merged faces, boundary merged too"),
    "faceted": ({}, "faceted"),
}  # fmt: skip


def noisy_dual(h: float, form: str):
    tets = gmsh_meshes.tet_sphere(h)
    dual = median_dual(tets.points, tets.cells("tetra"), **FORMS[form][0])
    return distort_interior(dual, 0.3, seed=1, edge=gmsh_meshes.shortest_edges(dual))


def hybrid(h: float):
    """gmsh's hybrid box as gmsh makes it (moving its nodes at random as above mirrors a
    cell, which smoothing refuses)."""
    return gmsh_meshes.hybrid_box(h)


def row(label: str, mesh, invalid: int, seconds: float | None) -> str:
    m = cell_metrics(mesh, COLUMNS)
    no, ino, sk, isk, sj, q = (m[c] for c in COLUMNS)
    sj_text = f"{np.nanmin(sj):.3f}" if np.isfinite(sj).any() else "-"
    secs = "-" if seconds is None else f"{seconds:.1f}"
    cols = [f"{np.nanmax(no):.1f}", f"{np.nanmean(no):.1f}", f"{np.nanmax(ino):.1f}",
            f"{np.nanmax(sk):.2f}", f"{np.nanmax(isk):.2f}", sj_text, f"{np.nanmin(q):.3f}",
            str(invalid), secs]  # fmt: skip
    return f"| {label} | {' | '.join(cols)} |"


def table(name: str, mesh, rounds: int) -> list[str]:
    out = [f"**{name}** ({mesh.num_cells} cells)", "",
           "| run | max non-orth. | mean non-orth. | max internal non-orth. | max skewness | "
           "max internal skewness | min scaled Jacobian | min quality | invalid | s |",
           "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for label, objective in RUNS:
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
    p.add_argument("--rounds", type=int, default=50)
    p.add_argument(
        "--dual",
        choices=("all", *FORMS),
        default="all",
        help="which form of the median duals to run (default: all)",
    )
    args = p.parse_args()
    forms = list(FORMS) if args.dual == "all" else [args.dual]

    def duals(h: float) -> list:
        name = "noisy median dual of a gmsh tet sphere, h = {}, {}"
        return [(name.format(h, FORMS[f][1]), lambda f=f: noisy_dual(h, f)) for f in forms]

    meshes = duals(0.15)
    if not args.quick:
        meshes.append(("gmsh hybrid box, h = 0.15", lambda: hybrid(0.15)))
    if args.large:
        meshes += duals(0.07)
    load = os.getloadavg()[0]
    print(f"{cpu()}; load average {load:.1f} at the start; objective_rounds={args.rounds}\n")
    for name, make in meshes:
        print("\n".join(table(name, make(), args.rounds)), flush=True)


if __name__ == "__main__":
    main()
